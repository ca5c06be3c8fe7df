"""The three offset algorithms the experiments compare (docs/spec.md §4).

``"learned"``
    Every component learns its own hand-to-reference offset inside EM (the method this project
    implements), starting from the calibrated offset.
``"fixed"``
    One offset for every component, measured as the original study measured it: the mean of a
    mixed calibration session's offsets (``Demonstrations.fixed_offset``).
``"fixed-best"``
    One offset for every component, the best any single offset can be: the one that minimises
    the within-type spread of reference points on the training draw
    (:func:`graspaff.offsets.best_fixed_offset`). It uses the ground-truth labels, so it is an
    upper bound on what a fixed offset can do, not a method that could run without them.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from graspaff.offsets import best_fixed_offset, offset_widening

ALGORITHMS: tuple[str, ...] = ("learned", "fixed", "fixed-best")
"""Algorithm names, in the order the records and the report list them."""

COMPARISONS: tuple[str, ...] = ("fixed", "fixed-best")
"""The algorithms ``"learned"`` is compared with (one t-test each)."""


def check_algorithm(algorithm: str) -> str:
    """``algorithm`` if it is one of :data:`ALGORITHMS`, else ``ValueError`` naming the choices."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm: unknown {algorithm!r}; choose from {list(ALGORITHMS)}")
    return algorithm


def offset_mode(algorithm: str) -> str:
    """The :class:`graspaff.mixture.AffordanceMixture` ``offset`` mode of ``algorithm``."""
    return "learned" if check_algorithm(algorithm) == "learned" else "fixed"


def algorithm_offset(
    algorithm: str,
    calibrated_offset: ArrayLike,
    obj_p_hand: ArrayLike,
    obj_q_hand: ArrayLike,
    labels: ArrayLike,
) -> np.ndarray:
    """The offset ``algorithm`` gives the mixture: its fixed offset, or the learned one's start.

    Parameters
    ----------
    algorithm : str
        One of :data:`ALGORITHMS`.
    calibrated_offset : (3,) array_like
        The calibration session's offset (m, hand frame).
    obj_p_hand, obj_q_hand, labels : array_like
        The training draw and its ground-truth grasp types (used by ``"fixed-best"`` only).

    Returns
    -------
    numpy.ndarray
        Shape ``(3,)``, m.
    """
    calibrated = np.asarray(calibrated_offset, dtype=np.float64)
    if check_algorithm(algorithm) != "fixed-best":
        return calibrated.copy()
    return best_fixed_offset(obj_p_hand, obj_q_hand, labels, calibrated)


def offset_errors(
    algorithm: str,
    offsets: ArrayLike,
    type_to_component: Mapping[int, int],
    true_offsets: ArrayLike,
    obj_q_hand: ArrayLike,
    labels: ArrayLike,
) -> list[float | None]:
    """How far each grasp type's offset in a fitted model is from the type's true offset, as
    the widening of the type's reference-point cloud it causes (m, RMS:
    :func:`graspaff.offsets.offset_widening` on the given postures).

    Parameters
    ----------
    algorithm : str
        One of :data:`ALGORITHMS`.
    offsets : (M, 3) array_like
        The model's per-component offsets (all equal for the fixed algorithms).
    type_to_component : mapping int -> int
        The true-positive component of each matched grasp type (``MatchResult``).
    true_offsets : (K, 3) array_like
        Each type's mean true offset (:func:`type_offsets`).
    obj_q_hand, labels : array_like
        The postures (e.g. the training draw) and their grasp types.

    Returns
    -------
    list of float or None
        One per type. For ``"learned"`` the offset of the type's true-positive component (None
        when the type has none); for the fixed algorithms their one offset, matched or not.
    """
    s = np.asarray(offsets, dtype=np.float64).reshape(-1, 3)
    truth = np.asarray(true_offsets, dtype=np.float64).reshape(-1, 3)
    if check_algorithm(algorithm) != "learned":
        given = np.tile(s[0], (truth.shape[0], 1))
    else:
        given = np.array([s[type_to_component[k]] if k in type_to_component else np.full(3, np.nan)
                          for k in range(truth.shape[0])])  # fmt: skip
    widening = offset_widening(obj_q_hand, labels, given, truth)
    return [None if np.isnan(w) else float(w) for w in widening]


def type_offsets(hand_s_true: ArrayLike, labels: ArrayLike, n_types: int) -> np.ndarray:
    """Each grasp type's mean true offset (``(n_types, 3)``, m; NaN for a type with no sample)."""
    s = np.asarray(hand_s_true, dtype=np.float64).reshape(-1, 3)
    lab = np.asarray(labels, dtype=np.int64)
    if lab.shape != (s.shape[0],):
        raise ValueError(f"labels: expected shape ({s.shape[0]},) like hand_s_true, got {lab.shape}")
    counts = np.bincount(lab, minlength=n_types)[:n_types].astype(np.float64)
    sums = np.zeros((n_types, 3))
    np.add.at(sums, lab, s)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums / counts[:, None]
