"""The estimator's defaults, read from its signature: the one place EM's defaults are written."""

from __future__ import annotations

import inspect
from typing import Any

from graspaff.mixture import AffordanceMixture


def estimator_default(name: str) -> Any:
    """The default of :class:`graspaff.mixture.AffordanceMixture`'s parameter ``name``.

    Attempts (``n_init``), steps (``max_iter``) and the ICL penalty (``zeta``) of the
    configuration and of every command come from here.
    """
    return inspect.signature(AffordanceMixture).parameters[name].default
