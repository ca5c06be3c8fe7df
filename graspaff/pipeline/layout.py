"""The layout of an experiment folder ``DIR``::

    config.json                    the configuration (everything that changes numbers)
    results.jsonl                  one line per finished (object, run, algorithm)
    invocations.jsonl              wall time of every invocation, kept up to date as it runs (for the report)
    demonstrations/<object>.npz    the teacher's demonstrations (cached)
    baselines/<object>.json        ceiling and floor of the object (a copy of the baseline cache's entry
                                   or computed here; its ``source`` says which)
    models/<object>/run<NNN>_<algorithm>.json   the chosen model
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from graspaff.exceptions import InputError
from graspaff.results import atomic_write_text, read_jsonl, to_jsonable


def demonstrations_path(out_dir: Path, object_name: str) -> Path:
    """The cached demonstrations of ``object_name``."""
    return Path(out_dir) / "demonstrations" / f"{object_name}.npz"


def baseline_path(out_dir: Path, object_name: str) -> Path:
    """The cached ceiling and floor of ``object_name``."""
    return Path(out_dir) / "baselines" / f"{object_name}.json"


def model_relpath(object_name: str, run: int, algorithm: str) -> str:
    """The chosen model of one (object, run, algorithm), relative to the folder (as records store it)."""
    return f"models/{object_name}/run{run:03d}_{algorithm}.json"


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
