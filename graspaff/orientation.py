"""Antipodally symmetric orientation densities on unit quaternions (docs/spec.md §3).

Two kinds (:data:`KINDS`), both densities with respect to the *uniform probability measure*
on S^3 (so a uniform orientation has log-density 0 everywhere):

* Dimroth-Watson ``f(q) = exp(k (u·q)^2) / c_W(k)``, ``c_W(k) = M(1/2, 2, k)``;
* girdle ``f(q) = exp(k ((u1·q)^2 + (u2·q)^2)) / c_G(k)``, ``c_G(k) = (e^k - 1) / k``.

The module has a vectorised numeric core (normalisers, mean dispersions and their inverses,
exact samplers, batched scatter-matrix fits) that the batched EM calls on arrays, and two
small immutable classes :class:`DimrothWatson` and :class:`Girdle` built on it.

Numerical branches (each chosen where the closed form loses digits; see
``docs/orientation.md``):

* ``log c_W``: power series of Kummer's function for ``k < 1``; ``k + log(i0e(k/2) - i1e(k/2))``
  for ``1 <= k < 100``; the large-argument expansion
  ``k - log(pi)/2 - 3/2 log k + log sum_s c_s k^-s`` (``c_s = (3/2)_s (1/2)_s / s!``,
  14 terms) for ``k >= 100``, where ``i0e - i1e`` cancels.
* ``log c_G``: ``log1p`` of the power series of ``expm1(k)/k - 1`` for ``k < 1``, the closed
  form above.
* mean dispersions ``1 - A(k)`` (same three branches) and ``1 - L(k)`` (Bernoulli series
  below ``k = 0.1``); their inverses by vectorised safeguarded Newton inside proven brackets.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import special

from graspaff.rotations import as_unit_quaternions, canonicalize, quat_conjugate, quat_multiply

__all__ = [
    "GIRDLE_UNIFORM_DISPERSION",
    "KAPPA_MAX",
    "KINDS",
    "WATSON_UNIFORM_DISPERSION",
    "DimrothWatson",
    "Girdle",
    "OrientationDensity",
    "girdle_fit_from_scatter",
    "girdle_kappa_from_dispersion",
    "girdle_mean_dispersion",
    "log_c_girdle",
    "log_c_girdle_scaled",
    "log_c_watson",
    "log_c_watson_scaled",
    "orientation_from_dict",
    "orthonormal_complement",
    "sample_girdle",
    "sample_watson",
    "scatter_eigh",
    "watson_acceptance_probability",
    "watson_fit_from_scatter",
    "watson_kappa_from_dispersion",
    "watson_mean_dispersion",
    "weighted_scatter",
]

KINDS: tuple[str, ...] = ("watson", "girdle")
"""The orientation kinds of a mixture component, Watson first (the order in which the mixture
stacks its components): the one list of them, which every other module imports."""

KAPPA_MAX = 1e7
"""Largest concentration supported (and the value a zero dispersion maps to)."""

WATSON_UNIFORM_DISPERSION = 0.75
"""``E[1 - (u·q)^2]`` under the uniform distribution (``k = 0``)."""
GIRDLE_UNIFORM_DISPERSION = 0.5
"""``E[1 - t]`` under the uniform distribution (``k = 0``)."""

# Branch points (see docs/orientation.md). Below _SERIES_K the Taylor series of the
# normalisers converge to full precision (last Watson term < 1e-17, last girdle term
# 1/21! < 1e-19 at k = 1). At and above _ASYM_K the 14-term large-k expansion of
# M(1/2, 2, k) is accurate to ~1e-17 relative (its terms shrink like s!/k^s) while the
# Bessel difference i0e - i1e would lose log10(k) digits. Below _GIRDLE_DISP_SERIES_K the
# two terms of 1/k - 1/expm1(k) cancel, so its Bernoulli series is used there.
_SERIES_K = 1.0
_ASYM_K = 100.0
_GIRDLE_DISP_SERIES_K = 0.1


def _watson_asym_coefficients(n: int) -> np.ndarray:
    """``c_s = (b-a)_s (1-a)_s / s!`` of ``M(a=1/2, b=2, k)``'s large-k expansion, ``s < n``."""
    c = np.ones(n)
    for s in range(1, n):
        c[s] = c[s - 1] * (s + 0.5) * (s - 0.5) / s
    return c


def _watson_series_coefficients(n: int) -> np.ndarray:
    """Taylor coefficients ``m_j = (1/2)_j / ((2)_j j!)`` of ``M(1/2, 2, k)``, ``j < n``."""
    m = np.ones(n)
    for j in range(1, n):
        m[j] = m[j - 1] * (j - 0.5) / ((j + 1.0) * j)
    return m


def _derivative_columns(coef: np.ndarray, orders: int) -> np.ndarray:
    """Coefficient columns of a power series and of its first ``orders - 1`` derivatives."""
    j = np.arange(coef.size, dtype=np.float64)
    cols = [coef]
    for r in range(1, orders):
        falling = np.prod([j[r:] - i for i in range(r)], axis=0)
        cols.append(np.concatenate([falling * coef[r:], np.zeros(r)]))
    return np.stack(cols, axis=1)


_M_SERIES = _watson_series_coefficients(17)
# Columns (M - 1)/k, M', M'' of Kummer's M(1/2, 2, k), as power series in k.
_WATSON_SERIES = np.concatenate(
    [np.append(_M_SERIES[1:], 0.0)[:, np.newaxis], _derivative_columns(_M_SERIES, 3)[:, 1:]], axis=1
)
_C_ASYM = _watson_asym_coefficients(14)
_S_ASYM = np.arange(_C_ASYM.size, dtype=np.float64)
# Columns S, x S', x (x S')' of S(x) = sum_s c_s x^s, x = 1/k.
_WATSON_ASYM = np.stack([_C_ASYM, _S_ASYM * _C_ASYM, _S_ASYM**2 * _C_ASYM], axis=1)
# (expm1(k) - k)/k^2 = sum_{j>=0} k^j / (j+2)!, so that expm1(k)/k - 1 = k * (that).
_GIRDLE_SERIES = (1.0 / special.factorial(np.arange(2, 22), exact=False))[:, np.newaxis]
# 1/k - 1/expm1(k) = 1/2 - k/12 + k^3/720 - k^5/30240 + k^7/1209600 - k^9/47900160 (Bernoulli)
_GIRDLE_DISP = _derivative_columns(
    np.array([0.5, -1 / 12, 0.0, 1 / 720, 0.0, -1 / 30240, 0.0, 1 / 1209600, 0.0, -1 / 47900160]), 2
)


def _powers_dot(x: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Evaluate the polynomials in the columns of ``table`` at 1-D ``x``: ``(len(x), ncols)``.

    One matrix product against a power table instead of a Horner loop: at the EM's array
    sizes (~300) the per-call overhead of a Python loop of ufuncs dominates. Every caller
    keeps ``|x| <= 1`` with rapidly shrinking terms, so summing monomials loses nothing.
    """
    pw = np.empty((x.size, table.shape[0]))
    pw[:, 0] = 1.0
    pw[:, 1:] = x[:, np.newaxis]
    np.cumprod(pw, axis=1, out=pw)
    return pw @ table


def _piecewise(k: np.ndarray, bounds: tuple[float, ...], branches, n_out: int) -> tuple[np.ndarray, ...]:
    """Evaluate ``branches[i]`` only on the elements with ``bounds[i-1] <= k < bounds[i]``."""
    flat = k.ravel()
    outs = [np.empty_like(flat) for _ in range(n_out)]
    which = np.searchsorted(np.asarray(bounds), flat, side="right")
    for i, branch in enumerate(branches):
        sel = which == i
        if sel.any():
            for out, value in zip(outs, branch(flat[sel])):
                out[sel] = value
    return tuple(out.reshape(k.shape) for out in outs)


def _as_kappa(kappa: ArrayLike, name: str = "kappa") -> np.ndarray:
    k = np.asarray(kappa, dtype=np.float64)
    ok = np.isfinite(k) & (k >= 0.0)
    if not np.all(ok):
        raise ValueError(f"{name} must be finite and >= 0, got {k[~ok].ravel()[:3].tolist()}")
    return k


# --------------------------------------------------------------------------------------
# Normalisers and mean dispersions (elementwise, any shape)
# --------------------------------------------------------------------------------------


def _watson_log_c_series(x):
    log_c = np.log1p(x * _powers_dot(x, _WATSON_SERIES[:, :1])[:, 0])
    return log_c, log_c - x


def _watson_log_c_bessel(x):
    scaled = np.log(special.i0e(0.5 * x) - special.i1e(0.5 * x))
    return x + scaled, scaled


def _watson_log_c_asym(x):
    scaled = -0.5 * np.log(np.pi) - 1.5 * np.log(x) + np.log(_powers_dot(1.0 / x, _WATSON_ASYM[:, :1])[:, 0])
    return x + scaled, scaled


_WATSON_LOG_C = (_watson_log_c_series, _watson_log_c_bessel, _watson_log_c_asym)


def log_c_watson(kappa: ArrayLike) -> np.ndarray:
    """Log-normaliser ``log c_W(k) = log M(1/2, 2, k)`` of the Dimroth-Watson density.

    With respect to the uniform probability measure on S^3,
    ``c_W(k) = E_uniform[exp(k (u·q)^2)] = e^{k/2} (I0(k/2) - I1(k/2))``. Elementwise on any
    shape; ~1e-15 relative accuracy on ``c_W`` for ``k`` in ``[0, 1e7]``, and full relative
    precision of the small value ``log c_W ≈ k/4`` near 0.
    """
    return _piecewise(_as_kappa(kappa), (_SERIES_K, _ASYM_K), _WATSON_LOG_C, 2)[0]


def log_c_watson_scaled(kappa: ArrayLike) -> np.ndarray:
    """``log c_W(k) - k = log(i0e(k/2) - i1e(k/2))``: the log-normaliser without its leading ``k``.

    The log-density at a point with ``s = 1 - (u·q)^2`` is ``-k s - log_c_watson_scaled(k)``;
    this form keeps full precision at large ``k``, where ``k`` and ``log c_W`` nearly cancel.
    """
    return _piecewise(_as_kappa(kappa), (_SERIES_K, _ASYM_K), _WATSON_LOG_C, 2)[1]


def _watson_dispersion_series(x):
    m1, dm, d2m = _powers_dot(x, _WATSON_SERIES).T
    m = 1.0 + x * m1
    a = dm / m
    return 1.0 - a, a * a - d2m / m


def _watson_dispersion_bessel(x):
    i0, i1 = special.i0e(0.5 * x), special.i1e(0.5 * x)
    a = i1 / (x * (i0 - i1))
    disp = 1.0 - a
    # Riccati equation from Kummer's ODE: A' = (1/2 - 2A)/k + A (1 - A).
    return disp, -((0.5 - 2.0 * a) / x + a * disp)


def _watson_dispersion_asym(x):
    inv = 1.0 / x
    s, t, t2 = _powers_dot(inv, _WATSON_ASYM).T
    disp = inv * (1.5 + t / s)
    return disp, -inv * inv * (1.5 + t / s + (t2 * s - t * t) / (s * s))


_WATSON_DISP = (_watson_dispersion_series, _watson_dispersion_bessel, _watson_dispersion_asym)


def _watson_dispersion_and_slope(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(1 - A(k), -A'(k))``; ``A' = Var(c^2) > 0`` is needed only by the Newton inversion."""
    return _piecewise(k, (_SERIES_K, _ASYM_K), _WATSON_DISP, 2)


def watson_mean_dispersion(kappa: ArrayLike) -> np.ndarray:
    """``1 - A(k) = E[1 - (u·q)^2]`` under the Dimroth-Watson density, ``A = d log c_W / dk``.

    Decreases from 3/4 (uniform) at ``k = 0`` to ``~3/(2k)``. Taylor series of ``M'/M``
    below ``k = 1``, the Bessel ratio ``A = I1(k/2) / (k (I0(k/2) - I1(k/2)))`` up to 100,
    the large-k expansion ``3/(2k) + sum s c_s k^-(s+1) / sum c_s k^-s`` above (where the
    Bessel ratio loses digits). Elementwise on any shape.
    """
    return _watson_dispersion_and_slope(_as_kappa(kappa))[0]


def _girdle_log_c_series(x):
    log_c = np.log1p(x * _powers_dot(x, _GIRDLE_SERIES)[:, 0])
    return log_c, log_c - x


def _girdle_log_c_closed(x):
    scaled = np.log(-np.expm1(-x)) - np.log(x)
    return x + scaled, scaled


_GIRDLE_LOG_C = (_girdle_log_c_series, _girdle_log_c_closed)


def log_c_girdle(kappa: ArrayLike) -> np.ndarray:
    """Log-normaliser ``log c_G(k) = log((e^k - 1)/k)`` of the girdle density (0 at ``k = 0``).

    With respect to the uniform probability measure on S^3, ``c_G(k) = E_uniform[exp(k t)]``
    with ``t = (u1·q)^2 + (u2·q)^2`` uniform on [0, 1]. ``k + log(-expm1(-k)) - log k`` for
    ``k >= 1``; below, ``log1p`` of the Taylor series of ``expm1(k)/k - 1``, which keeps full
    relative precision of ``log c_G ≈ k/2`` near 0. Elementwise on any shape.
    """
    return _piecewise(_as_kappa(kappa), (_SERIES_K,), _GIRDLE_LOG_C, 2)[0]


def log_c_girdle_scaled(kappa: ArrayLike) -> np.ndarray:
    """``log c_G(k) - k = log(-expm1(-k)) - log k`` (0 at ``k = 0``), any shape."""
    return _piecewise(_as_kappa(kappa), (_SERIES_K,), _GIRDLE_LOG_C, 2)[1]


def _girdle_dispersion_series(x):
    disp, slope = _powers_dot(x, _GIRDLE_DISP).T
    return disp, slope


def _girdle_dispersion_closed(x):
    e, m = np.exp(-x), -np.expm1(-x)  # 1/expm1(k) = e/m, without overflow
    inv = 1.0 / x
    return inv - e / m, e / (m * m) - inv * inv


def _girdle_dispersion_and_slope(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(1 - L(k), -L'(k))``; ``L' = Var(t) > 0``."""
    return _piecewise(
        k, (_GIRDLE_DISP_SERIES_K,), (_girdle_dispersion_series, _girdle_dispersion_closed), 2
    )


def girdle_mean_dispersion(kappa: ArrayLike) -> np.ndarray:
    """``1 - L(k) = 1/k - 1/expm1(k) = E[1 - t]`` under the girdle density, any shape.

    Decreases from 1/2 at ``k = 0`` to ``~1/k``. Bernoulli series below ``k = 0.1`` (the two
    terms of the closed form cancel there); ``1/k - e^-k / (-expm1(-k))`` above, which cannot
    overflow.
    """
    return _girdle_dispersion_and_slope(_as_kappa(kappa))[0]


# --------------------------------------------------------------------------------------
# Inverting the mean dispersion (the kappa M-step)
# --------------------------------------------------------------------------------------

_NEWTON_RTOL = 1e-10
_NEWTON_MAX_ITER = 60


def _solve_decreasing(func, d: np.ndarray, lo: np.ndarray, hi: np.ndarray, k0: np.ndarray) -> np.ndarray:
    """Vectorised safeguarded Newton for ``D(k) = d`` with ``D`` decreasing on ``[lo, hi]``.

    ``func(k)`` returns ``(D(k), D'(k))`` and ``D(lo) >= d >= D(hi)``. Every evaluation
    shrinks the bracket; a Newton step that would leave it is replaced by bisection, so the
    iteration cannot diverge. All elements advance in lockstep and the loop ends once every
    relative step is below ``_NEWTON_RTOL`` (quadratic convergence: the error left is then
    far below the ~1e-13 relative accuracy of ``D`` itself).
    """
    k = np.clip(k0, lo, hi)
    for _ in range(_NEWTON_MAX_ITER):
        value, slope = func(k)
        f = value - d
        lo = np.where(f > 0.0, k, lo)
        hi = np.where(f < 0.0, k, hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            new = k - f / slope
        inside = (new > lo) & (new < hi)
        new = np.where(inside, new, 0.5 * (lo + hi))
        new = np.where(f == 0.0, k, new)
        step = np.abs(new - k)
        k = new
        if np.all(step <= _NEWTON_RTOL * k):
            break
    return k


def _kappa_from_dispersion(d: ArrayLike, func, uniform: float, d_min: float, bracket, guess) -> np.ndarray:
    arr = np.asarray(d, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"d must be finite, got {arr[~np.isfinite(arr)].ravel()[:3].tolist()}")
    flat = np.maximum(arr.ravel(), 0.0)
    out = np.zeros_like(flat)
    out[flat <= d_min] = KAPPA_MAX
    solve = (flat > d_min) & (flat < uniform)
    if solve.any():
        ds = flat[solve]
        lo, hi = (np.clip(b, 0.0, KAPPA_MAX) for b in bracket(ds))
        out[solve] = _solve_decreasing(func, ds, lo, hi, guess(ds))
    return out.reshape(arr.shape)


def _watson_bracket(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return 1.5 / d - 2.0, 1.5 / d + 1.5


def _watson_guess(d: np.ndarray) -> np.ndarray:
    # Sra & Karp (2013), "The multivariate Watson distribution", approximation B(r) with
    # r = 1 - d, a = 1/2, c = 2; accurate to a few per cent everywhere.
    return (1.5 - 2.0 * d) / (2.0 * (1.0 - d) * d) * (1.0 + np.sqrt(1.0 + 16.0 * (1.0 - d) * d))


def watson_kappa_from_dispersion(d: ArrayLike) -> np.ndarray:
    """Solve ``1 - A(k) = d`` for the Watson concentration, elementwise on any shape.

    ``d = l2 + l3 + l4`` (the three smallest eigenvalues of the weighted scatter). ``d >= 3/4``
    (no more concentrated than uniform) gives ``k = 0``; ``d`` at or below the dispersion of
    ``KAPPA_MAX`` (including ``d <= 0``; negative ``d`` from round-off counts as 0) gives
    ``KAPPA_MAX``; NaN/inf raise ``ValueError`` naming ``d``.

    The root lies in ``[3/(2d) - 2, 3/(2d) + 3/2]`` (from ``3/(2(k+2)) <= 1 - A(k)`` for all
    ``k`` and ``1 - A(k) <= 3/(2(k - 3/2))`` for ``k >= 7/2``, both checked in the tests);
    safeguarded Newton from the Sra-Karp approximation refines it to ~1e-15 relative.
    """
    return _kappa_from_dispersion(
        d, _watson_dispersion_and_slope, WATSON_UNIFORM_DISPERSION, _WATSON_D_MIN, _watson_bracket,
        _watson_guess,
    )


def _girdle_bracket(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return 1.0 / d - 2.0, 1.0 / d


def _girdle_guess(d: np.ndarray) -> np.ndarray:
    # Exact up to e^-k at large k (1 - L = 1/k - 1/expm1(k)); linear 12 (1/2 - d) near 0.
    return np.where(d < 0.25, 1.0 / d, 12.0 * (0.5 - d))


def girdle_kappa_from_dispersion(d: ArrayLike) -> np.ndarray:
    """Solve ``1 - L(k) = d`` for the girdle concentration, elementwise on any shape.

    ``d = l3 + l4``. ``d >= 1/2`` gives ``k = 0``; ``d`` at or below the dispersion of
    ``KAPPA_MAX`` gives ``KAPPA_MAX``. The root lies in ``[1/d - 2, 1/d]`` (from
    ``1/(k+2) <= 1 - L(k) <= 1/k``); safeguarded Newton refines it.
    """
    return _kappa_from_dispersion(
        d, _girdle_dispersion_and_slope, GIRDLE_UNIFORM_DISPERSION, _GIRDLE_D_MIN, _girdle_bracket,
        _girdle_guess,
    )


# Dispersions of KAPPA_MAX (every smaller one maps to KAPPA_MAX), evaluated once instead of
# on every call of the M-step.
_WATSON_D_MIN = float(_watson_dispersion_and_slope(np.array([KAPPA_MAX]))[0][0])
_GIRDLE_D_MIN = float(_girdle_dispersion_and_slope(np.array([KAPPA_MAX]))[0][0])


# --------------------------------------------------------------------------------------
# Scatter matrices and fits (shared by the classes and the batched EM)
# --------------------------------------------------------------------------------------


def weighted_scatter(q: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Weighted scatter ``T = sum_i a_i q_i q_i^T / sum_i a_i``.

    Parameters
    ----------
    q : numpy.ndarray
        Unit quaternions ``(N, 4)`` (already validated).
    weights : numpy.ndarray, optional
        ``(N,)`` or batched ``(..., N)`` non-negative weights; ``None`` means equal weights.

    Returns
    -------
    numpy.ndarray
        ``(4, 4)`` or ``(..., 4, 4)``. A weight vector summing to 0 gives NaN (the caller
        guards empty components).
    """
    if weights is None:
        return q.T @ q / q.shape[0]
    w = np.asarray(weights, dtype=np.float64)
    T = np.einsum("...n,ni,nj->...ij", w, q, q, optimize=True)
    return T / w.sum(axis=-1)[..., np.newaxis, np.newaxis]


def scatter_eigh(T: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Batched symmetric eigendecomposition of ``(..., 4, 4)`` scatter matrices.

    Returns
    -------
    eigenvalues : numpy.ndarray
        ``(..., 4)``, descending (``l1 >= l2 >= l3 >= l4``).
    eigenvectors : numpy.ndarray
        ``(..., 4, 4)``, column ``i`` belongs to ``eigenvalues[..., i]``.
    """
    mat = np.asarray(T, dtype=np.float64)
    vals, vecs = np.linalg.eigh(0.5 * (mat + np.swapaxes(mat, -1, -2)))
    return vals[..., ::-1], vecs[..., ::-1]


def watson_fit_from_scatter(T: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Watson MLE from scatter matrices: axis = top eigenvector, ``k`` from ``l2 + l3 + l4``.

    Returns ``(axis, kappa)`` with shapes ``(..., 4)`` (canonical sign) and ``(...)``.
    """
    vals, vecs = scatter_eigh(T)
    disp = np.clip(vals[..., 1:], 0.0, None).sum(axis=-1)
    return canonicalize(vecs[..., :, 0]), watson_kappa_from_dispersion(disp)


def girdle_fit_from_scatter(T: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Girdle MLE from scatter matrices: plane = top two eigenvectors, ``k`` from ``l3 + l4``.

    Returns ``(plane, kappa)`` with shapes ``(..., 2, 4)`` (rows are the basis quaternions)
    and ``(...)``.
    """
    vals, vecs = scatter_eigh(T)
    disp = np.clip(vals[..., 2:], 0.0, None).sum(axis=-1)
    plane = np.swapaxes(vecs[..., :, :2], -1, -2)
    return plane, girdle_kappa_from_dispersion(disp)


def orthonormal_complement(basis: ArrayLike) -> np.ndarray:
    """Orthonormal basis of the complement in R^4 of the span of ``basis`` rows.

    ``basis`` is ``(m, 4)`` with orthonormal rows; the result is ``(4 - m, 4)``.
    """
    b = np.atleast_2d(np.asarray(basis, dtype=np.float64))
    q_full, _ = np.linalg.qr(b.T, mode="complete")
    return q_full[:, b.shape[0] :].T


# --------------------------------------------------------------------------------------
# Exact samplers
# --------------------------------------------------------------------------------------


def _acg_envelope(kappa: float) -> tuple[float, float]:
    """``(b, log M)`` of the ACG envelope for the Watson density (Kent, Ganeiber & Mardia 2013).

    ``b`` is the positive root of ``1/b + 3/(b + 2k) = 1`` (q = 4, Bingham eigenvalues
    ``0, k, k, k``), i.e. of ``b^2 + (2k - 4) b - 2k = 0``, written without cancellation;
    ``M = exp(-(4 - b)/2) (4/b)^2`` bounds ``f*/g*``.
    """
    p = 2.0 * kappa - 4.0
    disc = np.sqrt(p * p + 8.0 * kappa)
    b = 4.0 * kappa / (p + disc) if p > 0.0 else 0.5 * (disc - p)
    return b, -0.5 * (4.0 - b) + 2.0 * np.log(4.0 / b)


def watson_acceptance_probability(kappa: ArrayLike) -> np.ndarray:
    """Exact acceptance probability of :func:`sample_watson`'s ACG rejection step.

    ``P = e^{-k} c_W(k) |Omega|^{1/2} / M`` with ``|Omega| = (1 + 2k/b)^3`` (the ACG
    normaliser w.r.t. the uniform measure is ``|Omega|^{-1/2}``). It is 1 at ``k = 0`` and
    decreases to ``2^{3/2} e^{3/2} / (16 sqrt(pi)) = 0.4470`` as ``k -> inf``.
    """
    k = _as_kappa(kappa)
    b, log_m = np.vectorize(_acg_envelope, otypes=[np.float64, np.float64])(k)
    return np.exp(log_c_watson_scaled(k) + 1.5 * np.log1p(2.0 * k / b) - log_m)


def _rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    return np.random.default_rng(rng)


def _count(n: int) -> int:
    if int(n) != n or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    return int(n)


def sample_watson(
    axis: ArrayLike, kappa: float, n: int, rng: np.random.Generator | int | None
) -> tuple[np.ndarray, float]:
    """Exact samples of the Dimroth-Watson density by rejection from an ACG envelope.

    The Watson density is the Bingham density ``exp(-q^T A q)`` with ``A = k (I - u u^T)``.
    Following Kent, Ganeiber & Mardia (2013), the envelope is the angular central Gaussian
    with ``Omega = I + 2A/b``, ``b`` solving ``sum_i 1/(b + 2 lambda_i) = 1``, and a proposal
    ``x`` is accepted with probability ``exp(-x^T A x) (x^T Omega x)^2 / M``,
    ``M = exp(-(4 - b)/2) (4/b)^2``. Proposals are drawn in vectorised batches.

    Parameters
    ----------
    axis : array_like
        Unit 4-vector ``u`` (validated, argument name ``"axis"``).
    kappa : float
        Concentration in ``[0, KAPPA_MAX]``.
    n : int
        Number of samples.
    rng : numpy.random.Generator or int or None
        Random source.

    Returns
    -------
    samples : numpy.ndarray
        ``(n, 4)`` unit quaternions (sign as drawn; the density is antipodally symmetric).
    acceptance : float
        Fraction of proposals accepted (1.0 when ``n == 0``).
    """
    u = as_unit_quaternions(axis, name="axis")[0]
    k = float(_as_kappa(kappa))
    n = _count(n)
    gen = _rng(rng)
    frame = np.vstack([u, orthonormal_complement(u)])  # rows: u, v1, v2, v3
    b, log_m = _acg_envelope(k)
    perp_sd = np.sqrt(b / (b + 2.0 * k))  # envelope std. dev. orthogonal to u (1 along u)
    accept_p = float(watson_acceptance_probability(k))
    out = np.empty((n, 4))
    filled = proposed = 0
    while filled < n:
        m = 64 + int(1.1 * (n - filled) / accept_p)
        y = gen.standard_normal((m, 4))
        y[:, 1:] *= perp_sd
        r2 = np.einsum("ij,ij->i", y, y)
        s = np.einsum("ij,ij->i", y[:, 1:], y[:, 1:]) / r2  # 1 - (u.x)^2, without cancellation
        log_ratio = -k * s + 2.0 * np.log1p((2.0 * k / b) * s) - log_m
        accept = np.log(gen.uniform(size=m)) < log_ratio
        x = y[accept] / np.sqrt(r2[accept])[:, np.newaxis]
        take = min(x.shape[0], n - filled)
        out[filled : filled + take] = x[:take] @ frame
        proposed += m if take == x.shape[0] else int(np.flatnonzero(accept)[take - 1]) + 1
        filled += take
    return out, (filled / proposed if proposed else 1.0)


def sample_girdle(plane: ArrayLike, kappa: float, n: int, rng: np.random.Generator | int | None) -> np.ndarray:
    """Exact samples of the girdle density (no rejection).

    ``t = (u1·q)^2 + (u2·q)^2`` has density ``∝ e^{kt}`` on [0, 1]; ``w = 1 - t`` is drawn by
    inverse CDF ``w = -log1p(V expm1(-k)) / k`` (``w = V`` at ``k = 0``), then
    ``q = sqrt(t)(cos a u1 + sin a u2) + sqrt(w)(cos b v1 + sin b v2)`` with independent
    uniform angles ``a, b`` (uniform measure on S^3 is ``dt da db`` in these coordinates).

    Parameters
    ----------
    plane : array_like
        ``(2, 4)`` orthonormal quaternions ``u1, u2`` (validated as in :class:`Girdle`).
    kappa : float
        Concentration in ``[0, KAPPA_MAX]``.
    n : int
        Number of samples.
    rng : numpy.random.Generator or int or None
        Random source.

    Returns
    -------
    numpy.ndarray
        ``(n, 4)`` unit quaternions.
    """
    basis = _orthonormal_plane(plane)
    k = float(_as_kappa(kappa))
    n = _count(n)
    gen = _rng(rng)
    comp = orthonormal_complement(basis)
    v = gen.uniform(size=n)
    w = -np.log1p(v * np.expm1(-k)) / k if k > 0.0 else v
    w = np.clip(w, 0.0, 1.0)
    ang = gen.uniform(0.0, 2.0 * np.pi, size=(n, 2))
    in_plane = np.sqrt(1.0 - w)[:, np.newaxis] * (
        np.cos(ang[:, :1]) * basis[0] + np.sin(ang[:, :1]) * basis[1]
    )
    off_plane = np.sqrt(w)[:, np.newaxis] * (np.cos(ang[:, 1:]) * comp[0] + np.sin(ang[:, 1:]) * comp[1])
    return in_plane + off_plane


# --------------------------------------------------------------------------------------
# Density classes
# --------------------------------------------------------------------------------------


def _validate_kappa_scalar(kappa: Any) -> float:
    try:
        k = float(kappa)
    except (TypeError, ValueError):
        raise ValueError(f"kappa must be a real number, got {kappa!r}") from None
    if not np.isfinite(k):
        raise ValueError(f"kappa must be finite, got {k}")
    if k < 0.0:
        raise ValueError(f"kappa must be >= 0, got {k}")
    if k > KAPPA_MAX:
        raise ValueError(f"kappa must be <= KAPPA_MAX = {KAPPA_MAX:g}, got {k:g}")
    return k


def _weights(weights: ArrayLike | None, n: int) -> np.ndarray | None:
    if weights is None:
        return None
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (n,):
        raise ValueError(f"weights must have shape ({n},) to match q, got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise ValueError("weights must be finite and >= 0")
    if not w.sum() > 0.0:
        raise ValueError("weights must not all be zero")
    return w


def _frozen_setattr(self, name, value):
    raise AttributeError(f"{type(self).__name__} is immutable")


class OrientationDensity(ABC):
    """Common interface of :class:`DimrothWatson` and :class:`Girdle` (immutable)."""

    kind: str
    n_parameters: int
    kappa: float

    __setattr__ = _frozen_setattr

    # Set by each subclass: rows spanning the orthogonal complement of the axis (Watson) or
    # plane (girdle), and log c(k) - k.
    _complement: np.ndarray
    _log_c_scaled: float

    def log_pdf(self, q: ArrayLike) -> np.ndarray:
        """Log-density w.r.t. the uniform probability measure on S^3 of each row of ``q``.

        ``q`` is ``(4,)`` or ``(N, 4)`` (validated); returns ``(N,)``. Evaluated as
        ``-k s - (log c(k) - k)`` where ``s = 1 - (u·q)^2`` (Watson) or ``1 - t`` (girdle) is
        summed from the components of ``q`` orthogonal to the axis or plane, so it keeps full
        precision at ``k = 1e7``.
        """
        x = as_unit_quaternions(q, name="q")
        perp = x @ self._complement.T
        s = np.einsum("ij,ij->i", perp, perp)
        return -self.kappa * s - self._log_c_scaled

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """JSON-safe parameters, with ``"kind"``."""

    def pdf(self, q: ArrayLike) -> np.ndarray:
        """Density w.r.t. the uniform probability measure on S^3, shape ``(N,)``."""
        return np.exp(self.log_pdf(q))

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))


class DimrothWatson(OrientationDensity):
    """Dimroth-Watson density ``f(q) = exp(k (u·q)^2) / c_W(k)`` on unit quaternions.

    Density w.r.t. the uniform probability measure on S^3; ``f(q) = f(-q)``.

    Parameters
    ----------
    axis : array_like
        Mean orientation ``u``, a unit 4-vector ``(w, x, y, z)``; normalised if within 1e-3
        of unit norm and stored with canonical sign (``w > 0``).
    kappa : float
        Concentration, ``0 <= kappa <= KAPPA_MAX`` (larger values are rejected rather than
        silently clipped: the normaliser is only validated up to ``KAPPA_MAX``).

    Attributes
    ----------
    axis : numpy.ndarray
        ``(4,)`` read-only.
    kappa : float
    kind : str
        ``"watson"``.
    n_parameters : int
        4 (axis 3 + kappa).
    """

    kind = "watson"
    n_parameters = 4

    def __init__(self, axis: ArrayLike, kappa: float) -> None:
        u = as_unit_quaternions(axis, name="axis")
        if u.shape[0] != 1:
            raise ValueError(f"axis must be a single quaternion of shape (4,), got shape {np.shape(axis)}")
        u = canonicalize(u[0])
        u.flags.writeable = False
        comp = orthonormal_complement(u)
        comp.flags.writeable = False
        object.__setattr__(self, "axis", u)
        object.__setattr__(self, "kappa", _validate_kappa_scalar(kappa))
        object.__setattr__(self, "_complement", comp)
        object.__setattr__(self, "_log_c_scaled", float(log_c_watson_scaled(self.kappa)))

    def __repr__(self) -> str:
        return f"DimrothWatson(axis={self.axis.tolist()}, kappa={self.kappa!r})"

    def mean_dispersion(self) -> float:
        """``E[1 - (u·q)^2]`` under this density."""
        return float(watson_mean_dispersion(self.kappa))

    def sample(self, n: int, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """Draw ``n`` exact samples, shape ``(n, 4)`` (see :func:`sample_watson`)."""
        return sample_watson(self.axis, self.kappa, n, rng)[0]

    @classmethod
    def fit(cls, q: ArrayLike, weights: ArrayLike | None = None) -> DimrothWatson:
        """Weighted maximum-likelihood fit (docs/spec.md §3) of unit quaternions ``q`` ``(N, 4)``.

        ``weights`` (``(N,)``, non-negative, not all zero) default to equal weights.
        """
        x = as_unit_quaternions(q, name="q")
        axis, kappa = watson_fit_from_scatter(weighted_scatter(x, _weights(weights, x.shape[0])))
        return cls(axis, float(kappa))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe ``{"kind": "watson", "axis": [4 floats], "kappa": float}``."""
        return {"kind": self.kind, "axis": [float(v) for v in self.axis], "kappa": float(self.kappa)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> DimrothWatson:
        """Inverse of :meth:`to_dict` (exact)."""
        _check_kind(d, cls.kind)
        return cls(d["axis"], d["kappa"])


class Girdle(OrientationDensity):
    """Girdle density ``f(q) = exp(k ((u1·q)^2 + (u2·q)^2)) / c_G(k)`` on unit quaternions.

    The mode set is the great circle of S^3 spanned by ``u1, u2``: all rotations about one
    fixed axis. Density w.r.t. the uniform probability measure on S^3.

    Parameters
    ----------
    plane : array_like
        ``(2, 4)`` rows ``u1, u2``: orthonormal quaternions. Within 1e-3 of orthonormal
        they are re-orthonormalised (Gram-Schmidt); rows already orthonormal to 1e-12 are
        kept bit-for-bit.
    kappa : float
        Concentration, ``0 <= kappa <= KAPPA_MAX``.

    Attributes
    ----------
    plane : numpy.ndarray
        ``(2, 4)`` read-only.
    kappa : float
    kind : str
        ``"girdle"``.
    n_parameters : int
        5 (a 2-plane in R^4 has 4, + kappa).
    """

    kind = "girdle"
    n_parameters = 5

    def __init__(self, plane: ArrayLike, kappa: float) -> None:
        basis = _orthonormal_plane(plane)
        basis.flags.writeable = False
        comp = orthonormal_complement(basis)
        comp.flags.writeable = False
        object.__setattr__(self, "plane", basis)
        object.__setattr__(self, "kappa", _validate_kappa_scalar(kappa))
        object.__setattr__(self, "_complement", comp)
        object.__setattr__(self, "_log_c_scaled", float(log_c_girdle_scaled(self.kappa)))

    @classmethod
    def about_axis(cls, q0: ArrayLike, axis: ArrayLike, kappa: float = 0.0) -> Girdle:
        """Girdle on the great circle ``{q0 ⊗ (cos t/2, sin t/2 a)}``: rotations of ``q0`` about ``a``.

        ``a`` is a 3-vector in the body frame of ``q0`` (right multiplication), normalised;
        the plane is ``(q0, q0 ⊗ (0, a))``.
        """
        u1 = as_unit_quaternions(q0, name="q0")
        if u1.shape[0] != 1:
            raise ValueError(f"q0 must be a single quaternion of shape (4,), got shape {np.shape(q0)}")
        a = np.asarray(axis, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"axis must be a finite 3-vector, got {a.tolist() if a.size < 10 else a.shape}")
        norm = np.linalg.norm(a)
        if norm == 0.0:
            raise ValueError("axis must be non-zero")
        pure = np.concatenate([[0.0], a / norm])
        u2 = quat_multiply(u1[0], pure)
        return cls(np.vstack([u1[0], u2]), kappa)

    @property
    def axis(self) -> np.ndarray:
        """Rotation axis of the circle in the body frame: ``vec(conj(u1) ⊗ u2)``, unit 3-vector.

        The same for every orthonormal basis of the plane up to sign; the sign is fixed so
        that the component of largest magnitude is positive.
        """
        return _axis_sign(quat_multiply(quat_conjugate(self.plane[0]), self.plane[1])[1:])

    @property
    def obj_axis(self) -> np.ndarray:
        """Rotation axis in the reference (object) frame: ``vec(u2 ⊗ conj(u1))`` (left multiplication)."""
        return _axis_sign(quat_multiply(self.plane[1], quat_conjugate(self.plane[0]))[1:])

    def __repr__(self) -> str:
        return f"Girdle(plane={self.plane.tolist()}, kappa={self.kappa!r})"

    def mean_dispersion(self) -> float:
        """``E[1 - t]``, ``t = (u1·q)^2 + (u2·q)^2``, under this density."""
        return float(girdle_mean_dispersion(self.kappa))

    def sample(self, n: int, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """Draw ``n`` exact samples, shape ``(n, 4)`` (see :func:`sample_girdle`)."""
        return sample_girdle(self.plane, self.kappa, n, rng)

    @classmethod
    def fit(cls, q: ArrayLike, weights: ArrayLike | None = None) -> Girdle:
        """Weighted maximum-likelihood fit (docs/spec.md §3) of unit quaternions ``q`` ``(N, 4)``."""
        x = as_unit_quaternions(q, name="q")
        plane, kappa = girdle_fit_from_scatter(weighted_scatter(x, _weights(weights, x.shape[0])))
        return cls(plane, float(kappa))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe ``{"kind": "girdle", "plane": [[4 floats], [4 floats]], "kappa": float}``."""
        return {
            "kind": self.kind,
            "plane": [[float(v) for v in row] for row in self.plane],
            "kappa": float(self.kappa),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Girdle:
        """Inverse of :meth:`to_dict` (exact)."""
        _check_kind(d, cls.kind)
        return cls(d["plane"], d["kappa"])


def _axis_sign(v: np.ndarray) -> np.ndarray:
    v = v / np.linalg.norm(v)
    return -v if v[np.argmax(np.abs(v))] < 0.0 else v


def _orthonormal_plane(plane: ArrayLike, atol: float = 1e-3) -> np.ndarray:
    try:
        p = np.array(plane, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"plane must be a numeric (2, 4) array, got {type(plane).__name__}") from None
    if p.shape != (2, 4):
        raise ValueError(f"plane must have shape (2, 4) (two quaternions), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("plane contains NaN or inf")
    err = np.abs(p @ p.T - np.eye(2)).max()
    if err > atol:
        raise ValueError(
            f"plane rows must be orthonormal to {atol:g} (max |P P^T - I| = {err:.3g})"
        )
    if err > 1e-12:
        p[0] /= np.linalg.norm(p[0])
        p[1] -= (p[1] @ p[0]) * p[0]
        p[1] /= np.linalg.norm(p[1])
    return p


def _check_kind(d: Mapping[str, Any], kind: str) -> None:
    if not isinstance(d, Mapping) or d.get("kind") != kind:
        got = d.get("kind") if isinstance(d, Mapping) else type(d).__name__
        raise ValueError(f"d must be a mapping with kind {kind!r}, got {got!r}")


#: The density class of each of :data:`KINDS`.
_DENSITY_OF_KIND: dict[str, type[OrientationDensity]] = {
    density.kind: density for density in (DimrothWatson, Girdle)
}
assert tuple(_DENSITY_OF_KIND) == KINDS


def orientation_from_dict(d: Mapping[str, Any]) -> DimrothWatson | Girdle:
    """Rebuild a density from :meth:`DimrothWatson.to_dict` / :meth:`Girdle.to_dict` output."""
    kind = d.get("kind") if isinstance(d, Mapping) else None
    if kind not in _DENSITY_OF_KIND:
        raise ValueError(f"d['kind'] must be one of {sorted(_DENSITY_OF_KIND)}, got {kind!r}")
    return _DENSITY_OF_KIND[kind].from_dict(d)
