"""The experiment's results store: one JSON line per finished (object, run, algorithm).

Atomicity: every append rewrites the whole file into a temporary file in the same directory,
flushes and fsyncs it, and renames it over the old one with ``os.replace`` — a reader (or a
killed writer) only ever sees the old complete file or the new complete file, never half a line.
The file is small (one line per task, a few hundred at most), so rewriting it costs nothing.
The reader is still tolerant: a last line that does not parse (a file appended to by another
tool, a copy cut short) is dropped with a warning; a broken line *before* the last is corruption
and raises ``ValueError``.

Resume: :meth:`ResultsStore.finished` gives the keys already done; the experiment runner skips
them. One process (the runner's parent) writes; workers only return records.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import tempfile
import warnings
from pathlib import Path
from typing import Any, Iterable

import numpy as np

#: Fields every results line holds (the issue's minimum).
REQUIRED_FIELDS = (
    "object",
    "run",
    "algorithm",
    "tpr",
    "prc",
    "test_cll",
    "n_watson",
    "n_girdle",
    "sim_success",
    "sim_success_ci",
    "model_path",
    "seed",
    "code_version",
    "params",
)


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples, paths and non-finite floats into strict-JSON values.

    ``nan`` and infinities become ``None`` so every file is standard JSON.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, fsynced, then
    ``os.replace`` — a reader (or a crash) sees the old file or the new one, never a torn one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would make results private to their writer
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    try:  # make the rename itself durable; not every platform lets a folder be opened
        dfd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, obj: Any) -> None:
    """Write ``obj`` as indented strict JSON, atomically."""
    atomic_write_text(path, json.dumps(to_jsonable(obj), indent=1, allow_nan=False) + "\n")


def read_json(path: str | os.PathLike) -> Any:
    """Read one JSON file."""
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def read_jsonl(path: str | os.PathLike) -> list[dict]:
    """Read a JSON-lines file; a torn (unparsable) last line is dropped with a warning.

    Raises
    ------
    ValueError
        When a line other than the last does not parse (the file is corrupt).
    """
    path = Path(path)
    if not path.exists():
        return []
    lines = path.read_text(encoding="utf-8").splitlines()
    records = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as exc:
            if i == len(lines) - 1:
                warnings.warn(f"{path}: dropped a torn last line ({exc})", RuntimeWarning, stacklevel=2)
            else:
                raise ValueError(f"{path}: line {i + 1} is not valid JSON ({exc})") from None
    return records


def record_key(record: dict) -> tuple[str, int, str]:
    """The identity of a results line: ``(object, run, algorithm)``."""
    return (str(record["object"]), int(record["run"]), str(record["algorithm"]))


class ResultsStore:
    """JSON-lines results file with atomic appends and resume support.

    Parameters
    ----------
    path : path-like
        The ``.jsonl`` file (created on first append).
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._records = read_jsonl(self.path)

    def records(self) -> list[dict]:
        """All finished records, in the order they finished."""
        return list(self._records)

    def finished(self) -> set[tuple[str, int, str]]:
        """Keys ``(object, run, algorithm)`` already in the store."""
        return {record_key(r) for r in self._records}

    def append(self, record: dict) -> None:
        """Add one finished record and rewrite the file atomically.

        Raises
        ------
        ValueError
            When a required field is missing or the key is already stored.
        """
        missing = [f for f in REQUIRED_FIELDS if f not in record]
        if missing:
            raise ValueError(f"record: missing required fields {missing}")
        key = record_key(record)
        if key in self.finished():
            raise ValueError(f"record: {key} is already in {self.path}")
        line = json.dumps(to_jsonable(record), allow_nan=False, sort_keys=True)
        new = self._records + [json.loads(line)]
        atomic_write_text(
            self.path, "".join(json.dumps(r, allow_nan=False, sort_keys=True) + "\n" for r in new)
        )
        self._records = new

    def extend(self, records: Iterable[dict]) -> None:
        """Append several records (one atomic rewrite each)."""
        for r in records:
            self.append(r)


def code_version() -> str:
    """``git describe --always --dirty`` of the source tree, else ``graspaff <package version>``."""
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
        )
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"graspaff {version('graspaff')}"
    except PackageNotFoundError:  # a source checkout that is neither installed nor a git repo
        import graspaff

        return f"graspaff {getattr(graspaff, '__version__', 'unknown')}"
