"""Reading and writing the project's files: strict JSON, atomic writes, output checks.

Atomicity: every writer here writes a temporary file in the destination's folder, flushes and
fsyncs it, and renames it over the old one with ``os.replace``: a reader (or a killed writer)
only ever sees the old complete file or the new complete file, never half of one.

Reading: every reader here validates what it reads and raises
:class:`~graspaff.exceptions.InputError` naming the file, the line or field, and the fault.
:func:`read_jsonl` is tolerant of one fault only: a last line that does not parse (a file
appended to by another tool, a copy cut short) is dropped with a warning; a broken line
*before* the last is corruption and raises.

Writing: :func:`check_output_file` and :func:`check_output_dir` check, before any work, that an
output can be written, so that a long computation does not end in a refused write.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any, Callable

import numpy as np

from graspaff.exceptions import InputError

#: A file whose hand positions, offsets or spreads exceed this (in metres) is refused: grasps
#: live within an arm's reach of the object, so such a value is corruption or a unit error.
MAX_FILE_EXTENT_M = 10.0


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
