"""The baseline cache: ceilings and floors kept outside the results folder, by content.

A baseline (ceiling and floor of one object, :func:`graspaff.pipeline.tasks.baseline_task`)
depends only on the object, the postures it is given (the demonstrations' arrays and the sample
size and seed), the grasp test's protocol, the code that computes it and the library versions.
All of these are the entry's *inputs*; its key is the SHA-256 of their canonical JSON, so a
second experiment with the same settings, in any folder, finds the entry instead of simulating.

Layout: ``<cache dir>/baselines/<object>-<key>.json`` holding ``format``, ``key``, ``inputs``,
``baseline`` and ``sha256`` (of the baseline's canonical JSON). Every entry is checked when it
is read; an entry that does not verify is refused, never recomputed over, because it means the
cache was edited or damaged and the user should know (the error names the file: delete it to
recompute). Entries are written with :func:`graspaff.results.atomic_write_json`, so two
experiments that compute the same key at once leave one whole file either way.

Where the cache lives: ``$GRASPAFF_CACHE``, else ``$XDG_CACHE_HOME/graspaff``, else
``~/.cache/graspaff`` (``graspaff experiment --cache-dir`` / ``--no-cache`` override it).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from graspaff.exceptions import InputError
from graspaff.results import atomic_write_json, library_versions, read_json, to_jsonable

FORMAT = "graspaff-baseline-cache/1"
#: Pipeline modules that compute a baseline (the rest of the pipeline never changes its numbers).
BASELINE_PIPELINE_MODULES = ("tasks.py", "seeds.py", "registry.py")


def default_cache_dir() -> Path:
    """``$GRASPAFF_CACHE``, else ``$XDG_CACHE_HOME/graspaff``, else ``~/.cache/graspaff``."""
    if os.environ.get("GRASPAFF_CACHE"):
        return Path(os.environ["GRASPAFF_CACHE"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "graspaff"
    return Path.home() / ".cache" / "graspaff"


def _code_files() -> list[tuple[str, Path]]:
    """The files a baseline's numbers come from: the ``sim`` package (sources and models), the
    learning library and the pipeline modules that compute a baseline."""
    from importlib import resources

    import sim.objects

    lib_dir = Path(__file__).resolve().parents[1]
    files = []
    # sim.models is installed from the checkout's models/ folder, so it is not under sim/; the
    # package is found through a module of it, as a folder named sim on sys.path (tests/sim)
    # can shadow the package itself
    for prefix, folder in (("sim", Path(sim.objects.__file__).resolve().parent),
                           ("sim/models", Path(str(resources.files("sim.models"))))):
        files += [(f"{prefix}/{p.relative_to(folder)}", p) for p in folder.rglob("*")
                  if p.is_file() and "__pycache__" not in p.parts]
    files += [(f"graspaff/{p.relative_to(lib_dir)}", p) for p in lib_dir.rglob("*.py")
              if "pipeline" not in p.relative_to(lib_dir).parts]
    files += [(f"graspaff/pipeline/{m}", lib_dir / "pipeline" / m) for m in BASELINE_PIPELINE_MODULES]
    return sorted(files)


def code_hash() -> str:
    """SHA-256 over the names and bytes of every file a baseline's numbers come from."""
    h = hashlib.sha256()
    for name, path in _code_files():
        h.update(name.encode("utf-8") + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def demonstrations_hash(demos) -> str:
    """SHA-256 of the demonstration arrays a baseline draws its teacher postures from.

    The ``.npz`` file's bytes would not do: its zip members carry the time they were written.
    """
    h = hashlib.sha256()
    for arr in (demos.obj_p_hand, demos.obj_q_hand, demos.labels, np.asarray(demos.synergies)):
        a = np.ascontiguousarray(arr)
        h.update(f"{a.dtype.str}{a.shape}".encode() + a.tobytes())
    h.update(json.dumps(list(demos.grasp_names)).encode())
    return h.hexdigest()


def baseline_inputs(object_name: str, samples: int, seed: int, demos, *, protocol=None,
                    code: str | None = None, versions: dict | None = None) -> dict[str, Any]:
    """Everything one object's baseline depends on (what its cache key hashes).

    Parameters
    ----------
    object_name, samples, seed
        The baseline task's object, sample size and master seed.
    demos : graspaff.demonstrations.Demonstrations
        The object's demonstrations (the ceiling's postures are drawn from them).
    protocol : sim.grasp_test.GraspProtocol, optional
        The grasp test's protocol (default ``sim.DEFAULT_PROTOCOL``, the one the task runs).
    code, versions : optional
        :func:`code_hash` and :func:`graspaff.results.library_versions` (default: this install).
    """
    from sim.baseline import MARGIN
    from sim.grasp_test import DEFAULT_PROTOCOL

    protocol = DEFAULT_PROTOCOL if protocol is None else protocol
    return to_jsonable({
        "object": object_name, "samples": int(samples), "seed": int(seed), "floor_margin": MARGIN,
        "demonstrations": demonstrations_hash(demos), "protocol": dataclasses.asdict(protocol),
        "code": code_hash() if code is None else code,
        "versions": library_versions() if versions is None else versions,
    })


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(to_jsonable(obj), sort_keys=True, allow_nan=False).encode()).hexdigest()


def cache_key(inputs: dict[str, Any]) -> str:
    """The entry key of ``inputs``: SHA-256 of their canonical JSON."""
    return _digest(inputs)


def entry_path(cache_dir: str | os.PathLike, object_name: str, key: str) -> Path:
    """Where the entry of ``key`` lives."""
    return Path(cache_dir) / "baselines" / f"{object_name}-{key}.json"


def store(path: str | os.PathLike, inputs: dict[str, Any], baseline: dict[str, Any]) -> None:
    """Write the entry of ``inputs`` holding ``baseline``, atomically."""
    atomic_write_json(path, {"format": FORMAT, "key": cache_key(inputs), "inputs": inputs,
                             "baseline": baseline, "sha256": _digest(baseline)})


def load(path: str | os.PathLike, inputs: dict[str, Any]) -> dict[str, Any]:
    """The baseline of a verified entry made from exactly ``inputs``.

    Raises
    ------
    InputError
        When the entry is not valid JSON, not this format, holds another key or other inputs
        (other library versions included), or its baseline does not match its checksum; the
        message names the file and field.
    """
    e = read_json(path)
    hint = "; delete the file to recompute it"
    if not isinstance(e, dict) or e.get("format") != FORMAT:
        got = e.get("format") if isinstance(e, dict) else type(e).__name__
        raise InputError(f"is {got!r}, not a {FORMAT} entry{hint}", path=path, field="format")
    key = cache_key(inputs)
    if e.get("key") != key:
        raise InputError(f"is {e.get('key')!r}, this run looks up {key!r}{hint}", path=path, field="key")
    got = e.get("inputs") if isinstance(e.get("inputs"), dict) else {}
    diff = sorted(k for k in set(got) | set(inputs) if got.get(k) != inputs.get(k))
    if diff:
        raise InputError(f"differ in {diff}: {[got.get(k) for k in diff]} here, this run has "
                         f"{[inputs.get(k) for k in diff]}{hint}", path=path, field="inputs")
    if not isinstance(e.get("baseline"), dict) or e.get("sha256") != _digest(e["baseline"]):
        raise InputError(f"the baseline does not match its checksum (edited or damaged){hint}",
                         path=path, field="sha256")
    return e["baseline"]
