"""Exceptions of graspaff.

:class:`InputError` is the one type for bad input: every file the project reads and every
command-line argument is checked before it is used, and what is wrong raises it with one line
naming the file (when there is one), the field (or flag) and the fault. The command line
catches this type, and only this type, and turns it into ``graspaff <command>: error:
<message>`` with exit status 2; anything else that goes wrong is a bug and keeps its traceback.
"""

from __future__ import annotations

import os


class NotFittedError(ValueError, AttributeError):
    """An estimator was used before ``fit``.

    Subclasses both ``ValueError`` and ``AttributeError``, as scikit-learn's does, so code
    written against either convention catches it.
    """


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
