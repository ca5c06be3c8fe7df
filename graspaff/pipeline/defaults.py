"""The estimator's defaults, read from its signature: the one place EM's defaults are written;
and the experiment's default race of model selection (here, not in the configuration, so that
``graspaff report`` reads it without the testbed)."""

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


#: Model selection's race ``(steps, keep)`` by default: after 4 EM steps only the 5 attempts with the
#: highest training log-likelihood go on, 2.6x cheaper than the exact selection, with its combination in
#: 100 of 100 of the experiment's selections and its optimum to within the 20 steps' own convergence
#: (docs/mixture.md, "Racing"); ``None`` (``--race off``) is the exact selection.
DEFAULT_RACE: tuple[int, int] | None = (4, 5)
