"""The one exception type for bad input, and the checks of output locations.

Every file the project reads and every command-line argument is checked before it is used;
what is wrong raises :class:`InputError`, whose message is one line naming the file (when
there is one), the field (or flag) and what is wrong. The command line catches this type, and
only this type, and turns it into ``graspaff <command>: error: <message>`` with exit status 2;
anything else that goes wrong is a bug and keeps its traceback.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["InputError", "check_output_dir", "check_output_file"]


class InputError(ValueError):
    """A bad argument or a bad input file.

    A subclass of ``ValueError``, so code that catches ``ValueError`` for bad arguments keeps
    working.

    Parameters
    ----------
    message : str
        What is wrong (one line).
    path : path-like, optional
        The file (or folder) the bad value came from.
    field : str, optional
        The field of the file, or the argument, that holds the bad value.
    """

    def __init__(self, message: str, *, path: str | os.PathLike | None = None, field: str | None = None):
        self.path = None if path is None else str(path)
        self.field = field
        self.reason = " ".join(str(message).split())
        parts = [p for p in (self.path, field) if p]
        super().__init__(": ".join(parts + [self.reason]))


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
