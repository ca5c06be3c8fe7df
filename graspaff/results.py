"""The experiment's results store: one JSON line per finished (object, run, algorithm).

Atomicity: every append rewrites the whole file into a temporary file in the same directory,
flushes and fsyncs it, and renames it over the old one with ``os.replace`` — a reader (or a
killed writer) only ever sees the old complete file or the new complete file, never half a line.
The file is small (one line per task, a few hundred at most), so rewriting it costs nothing.
The reader is still tolerant: a last line that does not parse (a file appended to by another
tool, a copy cut short) is dropped with a warning; a broken line *before* the last is corruption
and raises ``InputError``.

Reading: every reader here validates what it reads and raises
:class:`~graspaff.exceptions.InputError` naming the file, the line or field, and the fault;
:func:`check_output_file` and :func:`check_output_dir` check, before any work, that an output
can be written.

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
from typing import Any, Callable, Iterable

import numpy as np

from graspaff.algorithms import ALGORITHMS
from graspaff.exceptions import InputError

#: A file whose hand positions, offsets or spreads exceed this (in metres) is refused: grasps
#: live within an arm's reach of the object, so such a value is corruption or a unit error.
MAX_FILE_EXTENT_M = 10.0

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


def _existing_ancestor(path: Path) -> Path:
    """The nearest of ``path``'s ancestors (or ``path`` itself) that exists."""
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_creatable(path: Path, folder: Path, flag: str) -> None:
    """``folder`` (where ``path`` goes) exists writable, or can be created: its nearest existing
    ancestor is a writable folder."""
    base = _existing_ancestor(folder)
    if not base.is_dir():
        raise InputError(f"{path} cannot be created: {base} is a file, not a folder", field=flag)
    try:  # a probe, not os.access: it also answers for root and read-only mounts
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as exc:
        raise InputError(f"{path} cannot be written: {base} is not writable ({exc.strerror})",
                         field=flag) from None


def check_output_file(path: str | os.PathLike, flag: str) -> Path:
    """Check, before any work, that the file ``path`` can be written (or overwritten).

    Parameters
    ----------
    path : path-like
        The file to write.
    flag : str
        The argument named in the message (e.g. ``"out"``).

    Raises
    ------
    InputError
        When ``path`` is a folder, lies under a regular file, or its folder is not writable.
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path} is a folder, expected a file name", field=flag)
    _check_creatable(path, path.parent, flag)
    return path


def check_output_dir(path: str | os.PathLike, flag: str) -> Path:
    """Check, before any work, that the folder ``path`` exists writable or can be created.

    Raises
    ------
    InputError
        When ``path`` is a regular file, lies under one, or is (or would be) in a place
        without write permission.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{path} exists and is not a folder", field=flag)
    _check_creatable(path, path, flag)
    return path


def _no_constants(name: str) -> None:
    raise ValueError(f"{name} is not strict JSON")


def read_json(path: str | os.PathLike) -> Any:
    """Read one strict-JSON file.

    Raises
    ------
    InputError
        When the file is missing, unreadable, not UTF-8 or not strict JSON (``NaN`` and
        ``Infinity`` are refused: every writer here stores non-finite numbers as ``null``).
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", path=path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot be read ({exc})", path=path) from None
    try:
        return json.loads(text, parse_constant=_no_constants)
    except ValueError as exc:
        raise InputError(f"not valid JSON ({exc})", path=path) from None


def read_jsonl(path: str | os.PathLike, check: Callable[[dict], None] | None = None) -> list[dict]:
    """Read a JSON-lines file of objects; a torn (unparsable) last line is dropped with a warning.

    ``check``, when given, validates every record and raises :class:`~graspaff.exceptions.InputError`;
    its message gets the file and the line number.

    Raises
    ------
    InputError
        When the file cannot be read, or a line other than the last does not parse, or a line
        is not a JSON object (the file is corrupt); the message names the line.
    """
    path = Path(path)
    if not path.exists():
        return []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot be read ({exc})", path=path) from None
    records = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line, parse_constant=_no_constants)
        except ValueError as exc:
            if i == len(lines) - 1:
                warnings.warn(f"{path}: dropped a torn last line ({exc})", RuntimeWarning, stacklevel=2)
                continue
            raise InputError(f"not valid JSON ({exc})", path=path, field=f"line {i + 1}") from None
        if not isinstance(rec, dict):
            raise InputError(f"must be a JSON object, got {type(rec).__name__}", path=path, field=f"line {i + 1}")
        if check is not None:
            try:
                check(rec)
            except InputError as exc:
                raise InputError(exc.reason, path=path, field=f"line {i + 1}: {exc.field}") from None
        records.append(rec)
    return records


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _fraction_or_none(v: Any) -> bool:
    return v is None or (_is_number(v) and 0.0 <= v <= 1.0)


#: What each required field of a results line must hold.
_FIELD_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "object": (lambda v: isinstance(v, str) and bool(v), "an object name"),
    "run": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "algorithm": (lambda v: v in ALGORITHMS, " or ".join(repr(a) for a in ALGORITHMS)),
    "tpr": (_fraction_or_none, "a fraction in [0, 1] or null"),
    "prc": (_fraction_or_none, "a fraction in [0, 1] or null"),
    "test_cll": (lambda v: v is None or _is_number(v), "a number or null"),
    "n_watson": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "n_girdle": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "sim_success": (_fraction_or_none, "a fraction in [0, 1] or null"),
    "sim_success_ci": (lambda v: v is None or (isinstance(v, list) and len(v) == 2
                                                and all(_fraction_or_none(x) for x in v)),
                       "null or [low, high] in [0, 1]"),
    "model_path": (lambda v: isinstance(v, str) and bool(v) and not os.path.isabs(v)
                   and ".." not in Path(v).parts, "a path inside the results folder"),
    "seed": (lambda v: _is_int(v) and v >= 0, "an integer >= 0"),
    "code_version": (lambda v: isinstance(v, str), "a string"),
    "params": (lambda v: isinstance(v, dict), "a dictionary"),
}
assert set(_FIELD_CHECKS) == set(REQUIRED_FIELDS)


def check_record(record: dict) -> None:
    """Validate the required fields of one results line.

    Raises
    ------
    InputError
        Naming the first missing or malformed field.
    """
    missing = [f for f in REQUIRED_FIELDS if f not in record]
    if missing:
        raise InputError(f"missing required fields {missing}", field="record")
    for name, (ok, what) in _FIELD_CHECKS.items():
        if not ok(record[name]):
            raise InputError(f"must be {what}, got {record[name]!r}", field=name)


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
        self._records = read_jsonl(self.path, check=check_record)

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
        check_record(to_jsonable(record))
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


#: Libraries whose versions every results, model and demonstrations file records.
VERSIONED_LIBRARIES = ("mujoco", "numpy", "scipy")


def library_versions() -> dict[str, str | None]:
    """Installed versions of :data:`VERSIONED_LIBRARIES` (``None``: not installed).

    Read from the package metadata, so MuJoCo is never imported here (the library layer does
    not need it and must not load it).
    """
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str | None] = {}
    for name in VERSIONED_LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def format_versions(versions: dict[str, str | None] | None) -> str:
    """``"mujoco 4.0.1, numpy 2.4.6, scipy 1.17.1"`` (``unrecorded`` when there are none)."""
    if not versions:
        return "unrecorded"
    return ", ".join(f"{k} {v if v is not None else 'absent'}" for k, v in sorted(versions.items()))


def check_versions(recorded: Any, path: str | os.PathLike, field: str = "versions") -> None:
    """Refuse to reuse a file made under other library versions than the ones installed now.

    Raises
    ------
    InputError
        When ``recorded`` is not a versions mapping or differs from :func:`library_versions`;
        the message names both sets.
    """
    current = library_versions()
    if not isinstance(recorded, dict):
        raise InputError(f"no library versions recorded (this run has {format_versions(current)})",
                         path=path, field=field)
    if {k: recorded.get(k) for k in current} != current:
        raise InputError(f"made with {format_versions(recorded)}, this run has {format_versions(current)}; "
                         "use the versions it was made with, or another --out folder", path=path, field=field)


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
