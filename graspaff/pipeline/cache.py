"""Content-addressed caches: a computation's result stored under the hash of its inputs.

A :class:`ContentCache` keeps one JSON file per entry, ``<folder>/<name>-<key>.json``, holding
``format``, ``key``, ``inputs``, ``value`` and ``sha256`` (of the value's canonical JSON). The
key is the SHA-256 of the inputs' canonical JSON, so the inputs must name everything the value
depends on (the code included: :func:`code_hash`); two computations with the same inputs, in any
folder, then find one entry instead of computing twice. Every entry is checked when it is read;
an entry that does not verify is refused, never recomputed over, because it means the cache was
edited or damaged and the user should know (the error names the file: delete it to recompute).
Entries are written with :func:`graspaff.files.atomic_write_json`, so two writers of one key at
once leave one whole file either way.

Two caches use it:

- the bounds cache (:func:`bounds_cache`): the ceiling and floor of one object
  (:func:`graspaff.pipeline.tasks.bounds_task`), kept outside the experiment's folder, in
  ``<cache dir>/bounds/``, so a second experiment with the same settings simulates nothing;
  its inputs are :func:`bounds_inputs`. The cache dir is ``$GRASPAFF_CACHE``, else
  ``$XDG_CACHE_HOME/graspaff``, else ``~/.cache/graspaff`` (``graspaff experiment --cache-dir``
  / ``--no-cache`` override it);
- the grasp-test results of the verdict agreement (:mod:`graspaff.pipeline.verdict_agreement`),
  kept in its output folder so that an interrupted run resumes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from graspaff.exceptions import InputError
from graspaff.files import atomic_write_json, read_json, to_jsonable
from graspaff.provenance import library_versions

if TYPE_CHECKING:  # the grasp protocol is sim's; the cache only hashes it
    from graspaff.demonstrations import Demonstrations
    from sim.grasp_protocol import GraspProtocol

BOUNDS_FORMAT = "graspaff-bounds-cache/1"
#: Pipeline modules that compute the bounds (the rest of the pipeline never changes their numbers).
BOUNDS_PIPELINE_MODULES = ("tasks.py", "seeds.py", "registry.py")


def default_cache_dir() -> Path:
    """``$GRASPAFF_CACHE``, else ``$XDG_CACHE_HOME/graspaff``, else ``~/.cache/graspaff``."""
    if os.environ.get("GRASPAFF_CACHE"):
        return Path(os.environ["GRASPAFF_CACHE"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "graspaff"
    return Path.home() / ".cache" / "graspaff"


def _code_files() -> list[tuple[str, Path]]:
    """The files whose bytes decide a simulated number: the ``sim`` package (sources and
    models), the learning library and the pipeline modules that compute the bounds."""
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
    files += [(f"graspaff/pipeline/{m}", lib_dir / "pipeline" / m) for m in BOUNDS_PIPELINE_MODULES]
    return sorted(files)


def code_hash() -> str:
    """SHA-256 over the names and bytes of every file a simulated number comes from."""
    h = hashlib.sha256()
    for name, path in _code_files():
        h.update(name.encode("utf-8") + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def arrays_hash(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 of named arrays: each name, dtype, shape and bytes, in the order of the names.

    A saved ``.npz`` file's bytes would not do: its zip members carry the time they were written.
    """
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode() + f"{a.dtype.str}{a.shape}".encode() + a.tobytes())
    return h.hexdigest()


def demonstrations_hash(demos: Demonstrations) -> str:
    """SHA-256 of the demonstration arrays the ceiling draws its teacher postures from."""
    return arrays_hash({"obj_p_hand": demos.obj_p_hand, "obj_q_hand": demos.obj_q_hand, "labels": demos.labels,
                        "synergies": np.asarray(demos.synergies), "grasp_names": np.asarray(demos.grasp_names)})


def bounds_inputs(object_name: str, samples: int, seed: int, demos: Demonstrations, *,
                  grasp_protocol: GraspProtocol | None = None, code: str | None = None,
                  versions: dict | None = None) -> dict[str, Any]:
    """Everything one object's bounds depend on (what their cache key hashes).

    Parameters
    ----------
    object_name, samples, seed
        The bounds task's object, sample size and master seed.
    demos : graspaff.demonstrations.Demonstrations
        The object's demonstrations (the ceiling's postures are drawn from them).
    grasp_protocol : sim.grasp_protocol.GraspProtocol, optional
        The grasp test's settings (default ``sim.grasp_protocol.DEFAULT_PROTOCOL``, the one the
        task runs).
    code, versions : optional
        :func:`code_hash` and :func:`graspaff.provenance.library_versions` (default: this install).
    """
    from sim.floor import MARGIN
    from sim.grasp_protocol import DEFAULT_PROTOCOL

    grasp_protocol = DEFAULT_PROTOCOL if grasp_protocol is None else grasp_protocol
    return to_jsonable({
        "object": object_name, "samples": int(samples), "seed": int(seed), "floor_margin": MARGIN,
        "demonstrations": demonstrations_hash(demos), "grasp_protocol": dataclasses.asdict(grasp_protocol),
        "code": code_hash() if code is None else code,
        "versions": library_versions() if versions is None else versions,
    })


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(to_jsonable(obj), sort_keys=True, allow_nan=False).encode()).hexdigest()


def cache_key(inputs: Mapping[str, Any]) -> str:
    """The entry key of ``inputs``: SHA-256 of their canonical JSON."""
    return _digest(inputs)


@dataclasses.dataclass(frozen=True)
class ContentCache:
    """The entries of one kind of computation, in one folder.

    Parameters
    ----------
    folder : pathlib.Path
        Where the entries live (created on the first write).
    format : str
        The entries' format tag: an entry of another format is refused, so two kinds of entries
        never pass for each other.
    """

    folder: Path
    format: str

    def entry_path(self, name: str, inputs: Mapping[str, Any]) -> Path:
        """Where the entry of ``inputs`` lives: ``<folder>/<name>-<key>.json``."""
        return Path(self.folder) / f"{name}-{cache_key(inputs)}.json"

    def get(self, name: str, inputs: Mapping[str, Any]) -> Any | None:
        """The value stored for exactly ``inputs``, or ``None`` when there is no entry.

        Raises
        ------
        InputError
            When the entry is not valid JSON, not of this format, holds another key or other
            inputs (other library versions included), or its value does not match its
            checksum; the message names the file and field.
        """
        path = self.entry_path(name, inputs)
        if not path.exists():
            return None
        e = read_json(path)
        hint = "; delete the file to recompute it"
        if not isinstance(e, dict) or e.get("format") != self.format:
            got = e.get("format") if isinstance(e, dict) else type(e).__name__
            raise InputError(f"is {got!r}, not a {self.format} entry{hint}", path=path, field="format")
        key = cache_key(inputs)
        if e.get("key") != key:
            raise InputError(f"is {e.get('key')!r}, this run looks up {key!r}{hint}", path=path, field="key")
        got = e.get("inputs") if isinstance(e.get("inputs"), dict) else {}
        want = to_jsonable(dict(inputs))
        diff = sorted(k for k in set(got) | set(want) if got.get(k) != want.get(k))
        if diff:
            raise InputError(f"differ in {diff}: {[got.get(k) for k in diff]} here, this run has "
                             f"{[want.get(k) for k in diff]}{hint}", path=path, field="inputs")
        if "value" not in e or e.get("sha256") != _digest(e["value"]):
            raise InputError(f"the value does not match its checksum (edited or damaged){hint}",
                             path=path, field="sha256")
        return e["value"]

    def put(self, name: str, inputs: Mapping[str, Any], value: Any) -> Path:
        """Store ``value`` as the entry of ``inputs``, atomically; returns the entry's path."""
        path = self.entry_path(name, inputs)
        atomic_write_json(path, {"format": self.format, "key": cache_key(inputs), "inputs": to_jsonable(dict(inputs)),
                                 "value": value, "sha256": _digest(value)})
        return path


def bounds_cache(cache_dir: str | os.PathLike) -> ContentCache:
    """The bounds entries under ``cache_dir``: ``<cache_dir>/bounds/<object>-<key>.json``."""
    return ContentCache(Path(cache_dir) / "bounds", BOUNDS_FORMAT)
