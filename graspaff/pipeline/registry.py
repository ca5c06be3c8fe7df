"""The testbed's registry as the pipeline reads it: demonstrations of a known object."""

from __future__ import annotations

import os

from graspaff.demonstrations import Demonstrations
from graspaff.exceptions import InputError


def load_demonstrations(path: str | os.PathLike) -> Demonstrations:
    """Load a demonstrations NPZ of an object the testbed knows.

    Raises
    ------
    InputError
        For a bad file (:meth:`graspaff.demonstrations.Demonstrations.load`) or an object name
        that is not in the testbed's registry (naming the file).
    """
    from sim.objects import get_object

    demos = Demonstrations.load(path)
    try:
        get_object(demos.object_name)
    except InputError as exc:
        raise InputError(exc.reason, path=path, field=exc.field) from None
    return demos
