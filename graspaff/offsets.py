"""The strongest fixed offset (docs/spec.md §4 ``fixed-best``): one hand-frame offset per
object that puts every grasp type's reference points as close together as one offset can.

For postures ``(x_i, R_i)`` of grasp type ``k(i)`` and one offset ``s`` the reference points are
``y_i = R_i s + x_i``; their within-type spread is

    J(s) = sum_i || y_i - ybar_k(i) ||^2 = || (R_i - Rbar_k) s + (x_i - xbar_k) ||^2 summed,

``Rbar_k``, ``xbar_k`` the type's mean rotation matrix and position. ``J`` is quadratic in ``s``:
``J = s^T H s + 2 g^T s + c`` with ``H = sum_i (R_i - Rbar_k)^T (R_i - Rbar_k)`` and
``g = sum_i (R_i - Rbar_k)^T (x_i - xbar_k)``, minimised by ``H s = -g`` in closed form. Every
sample counts once: a type with more samples in the draw weighs more, as in the pooled
within-type scatter.

``H`` is singular along directions about which no type's rotations vary (a girdle's axis, seen
in the hand frame, when every type of the object is a girdle about the same hand axis): a shift
of ``s`` there moves all of a type's reference points together and leaves ``J`` unchanged. As in
the EM (:func:`graspaff.position.update_offset_gaussian`), ``s`` keeps the given starting offset
(the calibrated one) in those directions and is solved in the others (eigenvalues of ``H`` below
``IDENTIFIABILITY_RCOND * N``: rotations spread by less than about 0.6 degrees).

The labels are used: this is an upper bound on what any fixed offset can do, not a method that
could run without ground truth.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from graspaff.position import IDENTIFIABILITY_RCOND
from graspaff.rotations import as_positions, as_unit_quaternions, check_finite_array, quat_to_matrix


def _check(obj_p_hand: ArrayLike, obj_q_hand: ArrayLike, labels: ArrayLike,
           hand_s: ArrayLike, s_name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    p = as_positions(obj_p_hand)
    R = quat_to_matrix(as_unit_quaternions(obj_q_hand))
    if R.shape[0] != p.shape[0]:
        raise ValueError(f"obj_q_hand: expected {p.shape[0]} orientations like obj_p_hand, got {R.shape[0]}")
    lab = np.asarray(labels)
    if lab.shape != (p.shape[0],):
        raise ValueError(f"labels: expected shape ({p.shape[0]},) like obj_p_hand, got {lab.shape}")
    if lab.size and not np.issubdtype(lab.dtype, np.integer):
        raise ValueError(f"labels: expected integer grasp types, got dtype {lab.dtype}")
    s = check_finite_array(hand_s, s_name, (3,))
    if s.shape[0] != 1:
        raise ValueError(f"{s_name}: expected one 3-vector, got shape {np.shape(hand_s)}")
    _, inverse = np.unique(lab, return_inverse=True)
    return p, R, inverse.ravel(), s[0]


def _centred(p: np.ndarray, R: np.ndarray, groups: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``R_i - Rbar_k`` and ``x_i - xbar_k`` of every sample."""
    n_groups = int(groups.max()) + 1
    counts = np.bincount(groups, minlength=n_groups).astype(float)
    sum_R = np.zeros((n_groups, 3, 3))
    np.add.at(sum_R, groups, R)
    sum_p = np.zeros((n_groups, 3))
    np.add.at(sum_p, groups, p)
    return R - (sum_R / counts[:, None, None])[groups], p - (sum_p / counts[:, None])[groups]


def best_fixed_offset(obj_p_hand: ArrayLike, obj_q_hand: ArrayLike, labels: ArrayLike,
                      hand_s_start: ArrayLike) -> np.ndarray:
    """The one hand-frame offset minimising the within-type spread of the reference points.

    Parameters
    ----------
    obj_p_hand : (N, 3) array_like
        Hand positions in the object frame (m), e.g. a training draw.
    obj_q_hand : (N, 4) array_like
        Hand orientations, scalar-first unit quaternions.
    labels : (N,) array_like of int
        Ground-truth grasp type of every posture.
    hand_s_start : (3,) array_like
        Offset kept along the directions the spread does not determine (the calibrated fixed
        offset); see the module docstring.

    Returns
    -------
    ndarray, shape (3,)
        ``hand_s``, the offset in the hand frame (m).

    Raises
    ------
    ValueError
        Wrong shapes, non-finite values, non-unit quaternions or non-integer labels (the message
        names the argument).
    """
    p, R, groups, s0 = _check(obj_p_hand, obj_q_hand, labels, hand_s_start, "hand_s_start")
    dR, dp = _centred(p, R, groups)
    H = np.einsum("nji,njk->ik", dR, dR)
    g = np.einsum("nji,nj->i", dR, dp)
    lam, U = np.linalg.eigh(0.5 * (H + H.T))
    keep = lam > IDENTIFIABILITY_RCOND * p.shape[0]
    inv_lam = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
    return s0 - U @ (inv_lam * (U.T @ (H @ s0 + g)))


def reference_spread(obj_p_hand: ArrayLike, obj_q_hand: ArrayLike, labels: ArrayLike,
                     hand_s: ArrayLike) -> np.ndarray:
    """Root-mean-square distance of each type's reference points ``R_i s + x_i`` from their mean.

    Parameters
    ----------
    obj_p_hand, obj_q_hand, labels
        As in :func:`best_fixed_offset`.
    hand_s : (3,) array_like
        The one offset of every posture (m).

    Returns
    -------
    ndarray, shape (K,)
        One value per distinct label, in increasing label order (m).
    """
    p, R, groups, s = _check(obj_p_hand, obj_q_hand, labels, hand_s, "hand_s")
    dR, dp = _centred(p, R, groups)
    sq = np.sum((dR @ s + dp) ** 2, axis=1)
    n_groups = int(groups.max()) + 1
    return np.sqrt(np.bincount(groups, weights=sq, minlength=n_groups)
                   / np.bincount(groups, minlength=n_groups))


def offset_widening(obj_q_hand: ArrayLike, labels: ArrayLike, hand_s: ArrayLike, true_hand_s: ArrayLike) -> np.ndarray:
    """How much an offset's error scatters each type's reference points, m (RMS).

    With the true offset ``t_k`` of type ``k`` the reference points are ``x_i + R_i t_k``; with
    ``s_k`` they move by ``R_i (s_k - t_k)``, and the part of that move which differs between
    the type's postures, ``(R_i - Rbar_k)(s_k - t_k)``, widens its cloud. This is its RMS over
    the type's postures: the error in the directions the postures' rotations turn, which is all
    an offset can be judged by (along a girdle's axis in the hand frame no likelihood sees it).

    Parameters
    ----------
    obj_q_hand : (N, 4) array_like
        Hand orientations, scalar-first unit quaternions (e.g. the training draw).
    labels : (N,) array_like of int
        Grasp type of every posture, 0 .. K-1.
    hand_s, true_hand_s : (K, 3) array_like
        The offset given to each type and its true offset (m); a row of NaN gives NaN.

    Returns
    -------
    ndarray, shape (K,)
    """
    R = quat_to_matrix(as_unit_quaternions(obj_q_hand))
    lab = np.asarray(labels)
    if lab.shape != (R.shape[0],) or (lab.size and not np.issubdtype(lab.dtype, np.integer)):
        raise ValueError(f"labels: expected {R.shape[0]} integer grasp types like obj_q_hand, got {lab.shape} {lab.dtype}")
    s = np.asarray(hand_s, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(true_hand_s, dtype=np.float64).reshape(-1, 3)
    if s.shape != t.shape:
        raise ValueError(f"hand_s: expected the shape of true_hand_s {t.shape}, got {s.shape}")
    k = s.shape[0]
    with np.errstate(invalid="ignore", divide="ignore"):  # a type with no posture: NaN
        dR, _ = _centred(np.zeros((R.shape[0], 3)), R, lab)
        moved = np.einsum("nij,nj->ni", dR, (s - t)[lab])
        return np.sqrt(np.bincount(lab, weights=np.sum(moved**2, axis=1), minlength=k)[:k]
                       / np.bincount(lab, minlength=k)[:k])
