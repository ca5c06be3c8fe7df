"""graspaff: learned grasp affordances with per-component hand offsets.

The learning library (numpy/scipy only). Main entry points:

* :class:`AffordanceMixture` -- the mixture of offset Gaussians x orientation densities,
  fitted by batched-restart EM;
* :func:`select_model` -- the paper's choice of the number and kinds of components by ICL;
* :class:`DimrothWatson`, :class:`Girdle` -- the orientation densities;
* :func:`two_rings` -- the synthetic two-ring data set with known offsets.
"""

from graspaff.exceptions import InputError, NotFittedError
from graspaff.mixture import AffordanceMixture
from graspaff.orientation import DimrothWatson, Girdle, orientation_from_dict
from graspaff.selection import SelectionRow, combinations, select_model
from graspaff.synthetic import TwoRings, two_rings

__all__ = [
    "AffordanceMixture",
    "DimrothWatson",
    "Girdle",
    "InputError",
    "NotFittedError",
    "SelectionRow",
    "TwoRings",
    "combinations",
    "orientation_from_dict",
    "select_model",
    "two_rings",
]

__version__ = "0.1.0"
