"""Quaternion helpers in the project's convention: scalar-first ``(w, x, y, z)``, unit norm.

Everything that SciPy's :class:`scipy.spatial.transform.Rotation` already does (products,
inverses, matrix conversion, rotation angle) goes through it, with ``scalar_first=True`` at
every call. Inputs are validated here once so that the densities and the EM can trust their
arrays: wrong shapes, NaN/inf and far-from-unit quaternions raise a ``ValueError`` that names
the argument and the offending rows. The exceptions are :func:`hamilton_product` and
:func:`quat_rotate`, the formulas themselves on unvalidated arrays, for the simulator's states
(which may hold NaN); see :func:`hamilton_product` for why they are not SciPy's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

__all__ = [
    "UNIT_ATOL",
    "as_positions",
    "as_rotation_matrices",
    "as_unit_quaternions",
    "canonicalize",
    "check_finite_array",
    "geodesic_angle",
    "hamilton_product",
    "matrix_to_quat",
    "quat_conjugate",
    "quat_multiply",
    "quat_rotate",
    "quat_to_matrix",
    "random_quaternions",
]

UNIT_ATOL = 1e-3
"""Default tolerance on ``|‖q‖ - 1|`` within which a quaternion is silently normalised."""

# Rows already unit to this precision are returned bit-for-bit unchanged: dividing by a norm
# of 1 +- 1 ulp is not idempotent in floating point, and exact to_dict/from_dict round trips
# of the densities rely on validated parameters passing through validation unchanged.
_EXACT_UNIT_RTOL = 1e-12

_MAX_LISTED = 5


def _row_list(rows: np.ndarray) -> str:
    """Format offending row indices as ``'3 rows (first: 0, 4, 9)'``."""
    shown = ", ".join(str(int(i)) for i in rows[:_MAX_LISTED])
    more = ", ..." if rows.size > _MAX_LISTED else ""
    noun = "row" if rows.size == 1 else "rows"
    return f"{rows.size} {noun} (first: {shown}{more})"


def check_finite_array(x: ArrayLike, name: str, shape_tail: Sequence[int]) -> np.ndarray:
    """Validate an array of row vectors and return it as float64 with a leading sample axis.

    Parameters
    ----------
    x : array_like
        Either one item of shape ``shape_tail`` or a stack of shape ``(N, *shape_tail)``.
    name : str
        Argument name used in error messages (e.g. ``"obj_p_hand"``).
    shape_tail : sequence of int
        Required trailing shape, e.g. ``(3,)`` for positions, ``(3, 3)`` for matrices.

    Returns
    -------
    numpy.ndarray
        Float64 array of shape ``(N, *shape_tail)`` (a single item becomes ``N = 1``).

    Raises
    ------
    ValueError
        If the shape does not match, the array is empty, it is not numeric, or any row holds
        NaN or inf (the message lists the first offending row indices).
    """
    tail = tuple(int(s) for s in shape_tail)
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(x).__name__}: {exc}") from None
    if arr.shape == tail:
        arr = arr[np.newaxis]
    if arr.ndim != len(tail) + 1 or arr.shape[1:] != tail:
        want = "(N, " + ", ".join(map(str, tail)) + ")"
        raise ValueError(f"{name} must have shape {tail} or {want}, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one row, got shape {arr.shape}")
    finite = np.isfinite(arr).reshape(arr.shape[0], -1).all(axis=1)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        raise ValueError(f"{name} contains NaN or inf in {_row_list(bad)}")
    return arr


def as_positions(p: ArrayLike, name: str = "obj_p_hand") -> np.ndarray:
    """Validate positions: ``(3,)`` or ``(N, 3)`` finite values -> float64 ``(N, 3)``.

    Raises
    ------
    ValueError
        Wrong shape, empty, or NaN/inf rows (message names ``name``).
    """
    return check_finite_array(p, name, (3,))


def as_unit_quaternions(q: ArrayLike, name: str = "obj_q_hand", atol: float = UNIT_ATOL) -> np.ndarray:
    """Validate scalar-first quaternions and return them normalised as float64 ``(N, 4)``.

    Parameters
    ----------
    q : array_like
        Shape ``(4,)`` or ``(N, 4)``, order ``(w, x, y, z)``.
    name : str
        Argument name used in error messages.
    atol : float
        Rows with ``|‖q‖ - 1| <= atol`` are divided by their norm (rows already unit to
        1e-12 relative are returned unchanged); anything further from unit is an error.

    Returns
    -------
    numpy.ndarray
        Unit quaternions, shape ``(N, 4)``; the sign of each row is kept.

    Raises
    ------
    ValueError
        Wrong shape, NaN/inf rows, zero-norm rows, or rows whose norm differs from 1 by more
        than ``atol`` (the message names ``name`` and the first offending rows).
    """
    arr = check_finite_array(q, name, (4,))
    norm = np.linalg.norm(arr, axis=1)
    zero = norm == 0.0
    if zero.any():
        raise ValueError(f"{name} has zero norm in {_row_list(np.flatnonzero(zero))}")
    off = np.abs(norm - 1.0)
    far = off > atol
    if far.any():
        bad = np.flatnonzero(far)
        raise ValueError(
            f"{name} must hold unit quaternions (|norm - 1| <= {atol:g}); "
            f"{_row_list(bad)} are off, worst norm {norm[bad[np.argmax(off[bad])]]:.6g}"
        )
    fix = off > _EXACT_UNIT_RTOL
    if fix.any():
        arr = arr.copy()
        arr[fix] /= norm[fix, np.newaxis]
    return arr


def as_rotation_matrices(R: ArrayLike, name: str = "obj_R_hand", atol: float = UNIT_ATOL) -> np.ndarray:
    """Validate rotation matrices: ``(3, 3)`` or ``(N, 3, 3)`` -> float64 ``(N, 3, 3)``.

    Raises
    ------
    ValueError
        Wrong shape, NaN/inf, or a matrix with ``max|R^T R - I| > atol`` or ``det R < 0``.
    """
    arr = check_finite_array(R, name, (3, 3))
    err = np.abs(np.swapaxes(arr, 1, 2) @ arr - np.eye(3)).max(axis=(1, 2))
    bad = (err > atol) | (np.linalg.det(arr) < 0.0)
    if bad.any():
        raise ValueError(
            f"{name} must hold proper rotation matrices (orthonormal to {atol:g}, det +1); "
            f"{_row_list(np.flatnonzero(bad))} are not"
        )
    return arr


def _rot(q: ArrayLike) -> Rotation:
    return Rotation.from_quat(np.asarray(q, dtype=np.float64), scalar_first=True)


def quat_to_matrix(q: ArrayLike) -> np.ndarray:
    """Rotation matrices of unit quaternions: ``(N, 4)`` or ``(4,)`` -> ``(N, 3, 3)``.

    ``q`` is validated with :func:`as_unit_quaternions` (argument name ``"q"``).
    """
    return _rot(as_unit_quaternions(q, name="q")).as_matrix()


def matrix_to_quat(R: ArrayLike) -> np.ndarray:
    """Unit quaternions (canonical sign, see :func:`canonicalize`) of rotation matrices.

    ``R`` of shape ``(3, 3)`` or ``(N, 3, 3)`` is validated with
    :func:`as_rotation_matrices` (argument name ``"R"``); the result has shape ``(N, 4)``.
    """
    mats = as_rotation_matrices(R, name="R")
    return canonicalize(Rotation.from_matrix(mats).as_quat(scalar_first=True))


def quat_multiply(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of unit quaternions, broadcasting over leading axes.

    The rotation of the product is "first ``b``, then ``a``" (``R(a ⊗ b) = R(a) R(b)``).
    The sign is not canonicalised: ``(-a) ⊗ b = -(a ⊗ b)``. Inputs must be unit norm
    (SciPy normalises them); the output has the broadcast shape of the inputs.
    """
    return (_rot(a) * _rot(b)).as_quat(scalar_first=True)


def quat_conjugate(q: ArrayLike) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)`` (the inverse rotation for unit quaternions), any shape ``(..., 4)``."""
    arr = np.array(q, dtype=np.float64)
    if arr.shape[-1:] != (4,):
        raise ValueError(f"q must have a trailing axis of length 4, got shape {arr.shape}")
    arr[..., 1:] *= -1.0
    return arr


def hamilton_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` by its defining formula, broadcasting over leading axes.

    For raw arrays that are not validated: nothing is normalised and NaN propagates (a
    simulator's diverged state gives NaN, not an error). :func:`quat_multiply` is the product
    of validated quaternions; the two agree to about 1e-16 but not bitwise, because SciPy
    divides its inputs by their norms (which changes the last bit of a third of unit
    quaternions), sums the terms in another order and refuses NaN rows. The grasp test's
    verdicts are pinned to this expression's rounding.
    """
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v`` rotated by unit quaternions ``q`` (``q v q*``), broadcasting; like
    :func:`hamilton_product`, unvalidated and NaN-propagating."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def canonicalize(q: ArrayLike) -> np.ndarray:
    """Pick the representative of ``±q`` whose first non-zero component is positive.

    This is ``w > 0`` whenever ``w != 0``; for ``w == 0`` exactly the tie is broken on ``x``,
    then ``y``, then ``z``. Works on any shape ``(..., 4)`` and returns a new array.
    """
    arr = np.array(q, dtype=np.float64)
    if arr.shape[-1:] != (4,):
        raise ValueError(f"q must have a trailing axis of length 4, got shape {arr.shape}")
    nonzero = arr != 0.0
    first = np.argmax(nonzero, axis=-1)[..., np.newaxis]
    lead = np.take_along_axis(arr, first, axis=-1)
    return np.where(lead < 0.0, -arr, arr)


def geodesic_angle(q1: ArrayLike, q2: ArrayLike) -> np.ndarray:
    """Rotation angle between two orientations, in radians, in ``[0, pi]``.

    Equal to ``2 arccos(min(1, |q1 · q2|))`` (so ``q`` and ``-q`` agree), evaluated by SciPy
    as the magnitude of the relative rotation ``q1^-1 ⊗ q2`` (an ``atan2`` form that keeps
    full precision for small angles, where ``arccos`` loses half the digits). Broadcasts over
    leading axes.
    """
    return (_rot(q1).inv() * _rot(q2)).magnitude()


def random_quaternions(n: int, rng: np.random.Generator | int | None) -> np.ndarray:
    """Draw ``n`` quaternions uniformly on S^3 (both signs, i.e. Haar-uniform rotations).

    Parameters
    ----------
    n : int
        Number of samples (>= 0).
    rng : numpy.random.Generator or int or None
        Random source; an int is a seed for :func:`numpy.random.default_rng`.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, 4)``.
    """
    if int(n) != n or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    gen = np.random.default_rng(rng)
    if n == 0:
        return np.empty((0, 4))
    return Rotation.random(int(n), rng=gen).as_quat(scalar_first=True)
