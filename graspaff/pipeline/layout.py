"""The layout of an experiment folder ``DIR``, and the one reader of each of its files::

    config.json                    the configuration (everything that changes numbers)
    results.jsonl                  one line per finished (object, run, algorithm)
    invocations.jsonl              wall time of every invocation, kept up to date as it runs (for the report)
    demonstrations/<object>.npz    the teacher's demonstrations (cached)
    bounds/<object>.json           ceiling and floor of the object (a copy of the bounds cache's entry
                                   or computed here; its ``source`` says which)
    models/<object>/run<NNN>_<algorithm>.json   the chosen model

The runner (before it resumes a folder) and the report read the folder through the readers
here, so both accept and refuse the same files: :func:`read_config`, :func:`read_results`,
:func:`read_bounds`, :func:`read_invocations`. Each validates what it reads and raises
:class:`~graspaff.exceptions.InputError` naming the file, the field and the fault. A folder
written before the bounds were called so keeps them in ``baselines/``; the readers accept it.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from graspaff.exceptions import InputError
from graspaff.files import atomic_write_text, read_json, read_jsonl, to_jsonable
from graspaff.pipeline.records import ResultsRecord, ResultsStore, renamed_summary

#: The parts of a bounds file: the ceiling (teacher postures closed with "auto", and with
#: their type's own synergy beside it) and the floor (random postures).
BOUNDS_PARTS = ("ceiling_auto", "ceiling_own", "floor")
#: The folder of the bounds files in folders written before they were called bounds.
OLD_BOUNDS_FOLDER = "baselines"


def demonstrations_path(out_dir: str | os.PathLike, object_name: str) -> Path:
    """The cached demonstrations of ``object_name``."""
    return Path(out_dir) / "demonstrations" / f"{object_name}.npz"


def bounds_path(out_dir: str | os.PathLike, object_name: str) -> Path:
    """The ceiling and floor of ``object_name``."""
    return Path(out_dir) / "bounds" / f"{object_name}.json"


def model_relpath(object_name: str, run: int, algorithm: str) -> str:
    """The chosen model of one (object, run, algorithm), relative to the folder (as records store it)."""
    return f"models/{object_name}/run{run:03d}_{algorithm}.json"


def read_config(out_dir: str | os.PathLike) -> dict[str, Any] | None:
    """The folder's ``config.json`` (``None`` when there is none).

    Raises
    ------
    InputError
        When it is not strict JSON or not a dictionary holding a ``fingerprint`` dictionary.
    """
    path = Path(out_dir) / "config.json"
    if not path.exists():
        return None
    config = read_json(path)
    if not isinstance(config, dict) or not isinstance(config.get("fingerprint"), dict):
        raise InputError("must be a dictionary with a 'fingerprint' dictionary", path=path, field="fingerprint")
    return config


def _check_summary(s: Any, part: str, path: Path, group: bool = False) -> None:
    """One success summary of a bounds file: ``success``, ``ci``, ``reasons`` (not in a group),
    ``trials`` (required in a group), ``per_group`` (each a summary of its own). ``success`` is
    ``null`` exactly when there are no trials."""
    trials = s.get("trials") if isinstance(s, dict) else None
    counted = isinstance(trials, int) and not isinstance(trials, bool) and trials >= 0
    if group and not counted:
        raise InputError("must be a summary of 'trials' postures with 'success' and 'ci'", path=path, field=part)
    if not isinstance(s, dict) or not (group or isinstance(s.get("reasons"), dict)) or not (
            counted or "trials" not in s):
        raise InputError("must be a summary with 'success', 'ci' and 'reasons'", path=path, field=part)
    success = s.get("success")
    if not (success is None or (isinstance(success, (int, float)) and not isinstance(success, bool)
                                and 0 <= success <= 1)):
        raise InputError(f"success must be in [0, 1] or null, got {success!r}", path=path, field=part)
    if counted and (success is None) != (trials == 0):
        raise InputError(f"success must be null exactly when there are no trials, got {success!r} of "
                         f"{trials} trials", path=path, field=part)
    if not isinstance(s.get("ci"), list) or len(s["ci"]) != 2:
        raise InputError(f"ci must be [low, high], got {s.get('ci')!r}", path=path, field=part)
    if "per_group" in s:
        if not isinstance(s["per_group"], list):
            raise InputError("per_group must be a list", path=path, field=part)
        for i, g in enumerate(s["per_group"]):
            _check_summary(g, f"{part}.per_group[{i}]", path, group=True)


def check_bounds(bounds: Any, path: str | os.PathLike) -> dict[str, Any]:
    """Validate the ceiling and floor of one object, as read from ``path``; returns them with
    former field names replaced (:data:`graspaff.pipeline.records.OLD_SUMMARY_NAMES`).

    Raises
    ------
    InputError
        When they do not name their object, or a part is not a success summary, naming the
        file and the part.
    """
    path = Path(path)
    if not isinstance(bounds, dict) or not isinstance(bounds.get("object"), str):
        raise InputError("must be a dictionary naming its object", path=path, field="object")
    bounds = {**bounds, **{part: renamed_summary(bounds.get(part)) for part in BOUNDS_PARTS}}
    for part in BOUNDS_PARTS:
        _check_summary(bounds[part], part, path)
    if "per_group" in bounds["ceiling_auto"] and not isinstance(bounds.get("grasp_names"), list):
        raise InputError("must list the grasp types of ceiling_auto.per_group", path=path, field="grasp_names")
    unjudged = bounds.get("not_judgeable", {})
    if not (isinstance(unjudged, dict) and all(isinstance(why, str) and why for why in unjudged.values())
            and set(unjudged) <= set(bounds.get("grasp_names") or ())):
        raise InputError(f"must map grasp types of grasp_names to the reason they cannot be judged, got {unjudged!r}",
                         path=path, field="not_judgeable")
    return bounds


def read_bounds_file(path: str | os.PathLike) -> dict[str, Any]:
    """One object's bounds file, validated (:func:`check_bounds`)."""
    return check_bounds(read_json(path), path)


def read_bounds(out_dir: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """Every object's ceiling and floor in an experiment folder (``bounds/<object>.json``, or
    ``baselines/<object>.json`` in a folder written before they were called bounds), by object.

    Raises
    ------
    InputError
        When a bounds file is malformed, naming the file and the field.
    """
    folder = Path(out_dir) / "bounds"
    if not folder.is_dir():
        folder = Path(out_dir) / OLD_BOUNDS_FOLDER
    out = {}
    if folder.is_dir():
        for p in sorted(folder.glob("*.json")):
            b = read_bounds_file(p)
            out[b["object"]] = b
    return out


def type_ceilings(bounds: dict[str, Any] | None) -> list[float | None] | None:
    """Success of each grasp type's teacher postures closed with "auto" (``None``: no bounds, or
    bounds not split by grasp type)."""
    if not bounds or "per_group" not in bounds["ceiling_auto"]:
        return None
    return [g["success"] for g in bounds["ceiling_auto"]["per_group"]]


def judged_ceilings(bounds: dict[str, Any] | None) -> list[float | None] | None:
    """:func:`type_ceilings` with ``None`` for every type the bounds name ``not_judgeable`` (the
    bounds task writes ``sim.objects.GraspType.not_judgeable``; bounds written before have none),
    so that the physical judgement leaves that type's true positives as the matching found them
    (docs/spec.md section 6)."""
    ceilings = type_ceilings(bounds)
    if ceilings is None:
        return None
    unjudged = bounds.get("not_judgeable", {})
    return [None if name in unjudged else c for name, c in zip(bounds["grasp_names"], ceilings)]


def read_results(out_dir: str | os.PathLike, bounds: dict[str, dict[str, Any]]) -> list[ResultsRecord]:
    """The folder's results records (``results.jsonl``, every line validated).

    A line written before the run task made the physical judgement is judged here, against
    its object's per-type ceilings in ``bounds`` (:func:`read_bounds` of the same folder), so
    every record comes back judged however old its folder.
    """
    return [r.judged(judged_ceilings(bounds.get(r.object))) if r.needs_judgement else r
            for r in ResultsStore(Path(out_dir) / "results.jsonl").records()]


def machine() -> str:
    """This machine in one line: CPU model, logical CPUs this process may use, memory, OS."""
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    memory = ""
    if hasattr(os, "sysconf") and "SC_PHYS_PAGES" in os.sysconf_names:
        memory = f", {os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.0f} GiB"
    return f"{cpu}, {cores} CPUs{memory}, {platform.system()} {platform.release()}, Python {platform.python_version()}"


class InvocationLog:
    """One invocation's line of ``invocations.jsonl``: its start, wall time, finished tasks,
    executor, code version, machine (:func:`machine`) and ``status``.

    The line is written when the invocation starts and rewritten after every finished task, so
    an invocation killed without warning (SIGKILL, a machine taken back, the out-of-memory
    killer) keeps ``status: "running"`` with its wall time up to its last finished task;
    :meth:`end` sets ``"finished"`` (every task done) or ``"interrupted"`` (Ctrl-C, SIGTERM, an
    error, ``stop_after``). Invocations of one folder run one at a
    time (they append to the same results file), so the lines before this one stay as read.
    """

    def __init__(self, out: Path, executor: str, workers: int | None, version: str) -> None:
        self.path = out / "invocations.jsonl"
        self.before = self.path.read_text(encoding="utf-8") if self.path.exists() else ""
        self.t_start = time.time()
        self.fields = {"started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(self.t_start)),
                       "executor": executor, "workers": workers, "code_version": version, "machine": machine()}
        self.update(0)

    def update(self, n_done: int, status: str = "running") -> None:
        line = json.dumps(to_jsonable({**self.fields, "wall_s": time.time() - self.t_start, "tasks": n_done,
                                       "status": status}))
        atomic_write_text(self.path, self.before + line + "\n")

    def end(self, n_done: int, finished: bool) -> None:
        self.update(n_done, "finished" if finished else "interrupted")


def _check_invocation(rec: dict) -> None:
    if not isinstance(rec.get("wall_s"), (int, float)) or isinstance(rec.get("wall_s"), bool):
        raise InputError(f"must be seconds, got {rec.get('wall_s')!r}", field="wall_s")


def read_invocations(out_dir: str | os.PathLike) -> list[dict]:
    """Wall times of the invocations that produced ``out_dir`` (each line validated)."""
    return read_jsonl(Path(out_dir) / "invocations.jsonl", check=_check_invocation)
