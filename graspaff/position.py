"""The position part of an affordance component: a Gaussian over the grasp reference point.

docs/spec.md §3: for a posture ``(x_i, R_i)`` and component ``j`` with hand-frame offset ``s_j``,
the reference point is ``y_ij = R_i s_j + x_i`` and
``p_j(x_i, R_i) = N(R_i s_j + x_i - mu_j; 0, V_j)``.

Two representations live here:

* a direct one (:func:`offset_gaussian_log_pdf`), used to score a fitted model, and
* a *moment-feature* one used by the batched EM in :mod:`graspaff.mixture`. With
  ``z_i = (vec R_i, x_i, 1)`` (13 numbers) the residual is linear, ``delta_ij = C_j z_i``,
  so ``log p_j`` is a quadratic form in ``z_i``; so is the orientation log-density, because
  the entries of ``q q^T`` are linear in ``(vec R, 1)``. Every E-step is therefore one matrix
  product between per-component coefficients and a per-sample feature table computed once
  per fit, and every M-step needs only ``sum_i a_ij z_i z_i^T`` -- again one matrix product.
  The feature table is stored in a compact basis (:data:`N_FEATURES` = 71 columns: the 35
  quartic monomials of ``q``, ``q q^T`` times ``x`` and ``x x^T``) that spans the same
  functions as the entries of ``z z^T`` on rotations, with a fixed linear map
  (:func:`moment_map`) between the two. A model whose offset is fixed needs only the
  *offset-free* basis (:data:`N_OFFSET_FREE_FEATURES` = 19 columns: ``q q^T``, ``y`` and
  ``y y^T`` of the reference point ``y = x + R s``): with ``s = 0`` the ``R R`` and ``R x``
  entries of ``z z^T`` never enter a quadratic form or an M-step.

The offset/mean/covariance M-step is :func:`update_offset_gaussian`, with the paper's
parallel order and the joint ``(mu, s)`` solve (see its docstring for the unidentifiable
case).
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations_with_replacement
from typing import Literal

import numpy as np

from graspaff.rotations import quat_to_matrix

UpdateOrder = Literal["joint", "parallel"]
UPDATE_ORDERS: tuple[str, ...] = ("joint", "parallel")

#: Size of ``z = (vec R, x, 1)``.
Z_DIM = 13
_QUARTIC = list(combinations_with_replacement(range(4), 4))
_QQ = list(combinations_with_replacement(range(4), 2))
_XX = list(combinations_with_replacement(range(3), 2))
#: Columns of the compact per-sample feature table.
N_FEATURES = len(_QUARTIC) + 3 * len(_QQ) + len(_XX)
#: Columns of the offset-free feature table (``s = 0``).
N_OFFSET_FREE_FEATURES = len(_QQ) + 3 + len(_XX)

#: Relative size below which a direction of the offset is treated as unidentifiable: the
#: rotations of a component's samples spread by less than about 0.6 degrees about it.
IDENTIFIABILITY_RCOND = 1e-4


def offset_gaussian_log_pdf(
    obj_p_hand: np.ndarray,
    obj_R_hand: np.ndarray,
    mean: np.ndarray,
    covariance: np.ndarray,
    hand_s: np.ndarray,
) -> np.ndarray:
    """Log-density of the position part of one component, w.r.t. Lebesgue measure on R^3.

    Parameters
    ----------
    obj_p_hand : (N, 3) hand positions in the object frame.
    obj_R_hand : (N, 3, 3) hand rotations in the object frame.
    mean : (3,) reference-point mean ``mu_j`` (object frame).
    covariance : (3, 3) covariance ``V_j``.
    hand_s : (3,) offset from the hand to the reference point, in the hand frame.

    Returns
    -------
    (N,) array of ``log N(R_i s + x_i - mu; 0, V)``.
    """
    delta = obj_R_hand @ np.asarray(hand_s, float) + obj_p_hand - mean
    # Closed form rather than scipy.stats.multivariate_normal, whose constructor (a
    # docstring-formatting frozen distribution and an eigendecomposition) cost ~0.17 ms a call,
    # most of scoring the 440 components of a model selection four times.
    precision, log_det = precision_and_log_det(np.asarray(covariance, float))
    maha = np.einsum("ni,ij,nj->n", delta, precision, delta)
    return -0.5 * (maha + log_det + 3.0 * np.log(2.0 * np.pi))


def _z_vectors(obj_p_hand: np.ndarray, obj_R_hand: np.ndarray) -> np.ndarray:
    n = len(obj_p_hand)
    return np.concatenate([obj_R_hand.reshape(n, 9), obj_p_hand, np.ones((n, 1))], axis=1)


def _compact_features(obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, offset_free: bool = False) -> np.ndarray:
    q = obj_q_hand
    qq = np.stack([q[:, a] * q[:, b] for a, b in _QQ], 1)
    xx = np.stack([obj_p_hand[:, a] * obj_p_hand[:, b] for a, b in _XX], 1)
    if offset_free:
        return np.concatenate([qq, obj_p_hand, xx], axis=1)
    quartic = np.stack([q[:, a] * q[:, b] * q[:, c] * q[:, d] for a, b, c, d in _QUARTIC], 1)
    qqx = (qq[:, :, None] * obj_p_hand[:, None, :]).reshape(len(q), -1)
    return np.concatenate([quartic, qqx, xx], axis=1)


def _offset_free_entries() -> np.ndarray:
    """Mask of the ``vec(z z^T)`` entries that the offset-free basis spans: all but the
    ``R R`` and ``R x`` blocks."""
    is_r = np.arange(Z_DIM) < 9
    is_x = (np.arange(Z_DIM) >= 9) & (np.arange(Z_DIM) < 12)
    rr = is_r[:, None] & is_r[None, :]
    rx = (is_r[:, None] & is_x[None, :]) | (is_x[:, None] & is_r[None, :])
    return ~(rr | rx).reshape(-1)


@lru_cache(maxsize=1)
def _basis_maps() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fixed linear maps of the moment machinery, found numerically so they stay consistent
    with :func:`graspaff.rotations.quat_to_matrix` by construction.

    Least squares recovers them only to ~1e-14, and those last bits depend on how many BLAS
    threads the solve ran on; as the maps are cached for the process, a fit would then depend
    on what ran before it. Their exact values are integers (``to_moments``) and quarters
    (``qq_from_z``), so they are snapped to those.

    Returns ``(to_moments, qq_from_z, offset_free_to_moments)``: ``features @ to_moments``
    gives ``vec(z z^T)`` (169 columns, row-major); ``q q^T = qq_from_z @ z`` (shape
    (4, 4, 13)); offset-free features times ``offset_free_to_moments`` give ``vec(z z^T)``
    with the ``R R`` and ``R x`` blocks zero (integers too).
    """
    rng = np.random.default_rng(0)
    n = 400
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    x = rng.normal(size=(n, 3))
    z = _z_vectors(x, quat_to_matrix(q))
    moments = (z[:, :, None] * z[:, None, :]).reshape(n, Z_DIM * Z_DIM)
    feats = _compact_features(x, q)
    to_moments = np.round(np.linalg.lstsq(feats, moments, rcond=None)[0])
    zr = np.concatenate([z[:, :9], z[:, 12:]], axis=1)
    qq = (q[:, :, None] * q[:, None, :]).reshape(n, 16)
    coef = np.round(4.0 * np.linalg.lstsq(zr, qq, rcond=None)[0]) / 4.0
    spanned = _offset_free_entries()
    free_feats = _compact_features(x, q, offset_free=True)
    offset_free = np.zeros((N_OFFSET_FREE_FEATURES, Z_DIM * Z_DIM))
    offset_free[:, spanned] = np.round(np.linalg.lstsq(free_feats, moments[:, spanned], rcond=None)[0])
    if not (
        np.allclose(feats @ to_moments, moments, atol=1e-10)
        and np.allclose(zr @ coef, qq, atol=1e-12)
        and np.allclose(free_feats @ offset_free[:, spanned], moments[:, spanned], atol=1e-10)
    ):
        raise RuntimeError("moment basis is not exact; quat_to_matrix convention changed?")
    qq_from_z = np.zeros((4, 4, Z_DIM))
    qq_from_z[:, :, :9] = coef[:9].T.reshape(4, 4, 9)
    qq_from_z[:, :, 12] = coef[9].reshape(4, 4)
    return to_moments, qq_from_z, offset_free


def moment_features(obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, offset_free: bool = False) -> np.ndarray:
    """Per-sample feature table ``(N, N_FEATURES)`` of the batched EM.

    ``features @ moment_map()`` equals ``vec(z_i z_i^T)`` with ``z_i = (vec R_i, x_i, 1)``;
    positions should be centred and scaled to O(1) first so that the quadratic forms built
    on it do not cancel catastrophically. With ``offset_free`` the table has
    ``N_OFFSET_FREE_FEATURES`` columns and ``obj_p_hand`` should be the reference points
    ``x + R s`` of a fixed offset ``s``, which then enters as zero (see :func:`moment_map`).
    """
    return _compact_features(np.asarray(obj_p_hand, float), np.asarray(obj_q_hand, float), offset_free)


def moment_map(offset_free: bool = False) -> np.ndarray:
    """``(N_FEATURES, 169)`` map from :func:`moment_features` to row-major ``vec(z z^T)``.

    So ``sum_i a_i z_i z_i^T = (a @ features @ moment_map()).reshape(13, 13)``, and a
    quadratic form ``z^T G z`` equals ``features @ (moment_map() @ vec(G))``. The
    ``offset_free`` map (``(N_OFFSET_FREE_FEATURES, 169)``) leaves the ``R R`` and ``R x``
    blocks zero; both identities hold for every ``G`` that is zero there, as the quadratic
    forms of components with offset zero are.
    """
    return _basis_maps()[2 if offset_free else 0]


def qq_from_z() -> np.ndarray:
    """``(4, 4, 13)`` linear map with ``q q^T = qq_from_z() @ z`` for ``z = (vec R, x, 1)``."""
    return _basis_maps()[1]


def residual_map(means: np.ndarray, hand_s: np.ndarray) -> np.ndarray:
    """``C`` with ``R s + x - mu = C z`` for ``z = (vec R, x, 1)``; shape ``(..., 3, 13)``."""
    shape = means.shape[:-1]
    C = np.zeros(shape + (3, Z_DIM))
    for a in range(3):
        C[..., a, 3 * a : 3 * a + 3] = hand_s
        C[..., a, 9 + a] = 1.0
    C[..., :, 12] = -means
    return C


def precision_and_log_det(covariances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse and log-determinant of symmetric positive definite ``(..., 3, 3)`` matrices.

    Closed form (cofactors), because on a few hundred 3x3 matrices the batched LAPACK calls
    cost more in per-matrix overhead than the arithmetic; accurate to ~cond * eps, like LU.
    Raises ``numpy.linalg.LinAlgError`` (as a Cholesky factorisation would) if a
    determinant is not positive.
    """
    V = covariances
    nxt, prv = np.array([1, 2, 0]), np.array([2, 0, 1])
    r1, r2, c1, c2 = nxt[:, None], prv[:, None], nxt[None, :], prv[None, :]
    cof = V[..., r1, c1] * V[..., r2, c2] - V[..., r1, c2] * V[..., r2, c1]
    det = (V[..., 0, :] * cof[..., 0, :]).sum(-1)
    if not np.all(det > 0.0):
        raise np.linalg.LinAlgError("covariance matrix is not positive definite")
    # Symmetric input: the adjugate (transposed cofactor matrix) equals the cofactor matrix.
    return cof / det[..., None, None], np.log(det)


def gaussian_quadratic(
    means: np.ndarray, precisions: np.ndarray, log_dets: np.ndarray, hand_s: np.ndarray
) -> np.ndarray:
    """Batched ``G`` with ``log p_j(x, R) = z^T G z`` (normaliser folded into ``G[12, 12]``).

    ``precisions`` and ``log_dets`` are ``V^-1`` and ``log det V`` of the covariances (see
    :func:`precision_and_log_det`).
    """
    C = residual_map(means, hand_s)
    G = -0.5 * (np.swapaxes(C, -1, -2) @ (precisions @ C))
    G[..., 12, 12] -= 0.5 * log_dets + 1.5 * np.log(2.0 * np.pi)
    return G


def _blocks(S: np.ndarray) -> tuple[np.ndarray, ...]:
    """Sufficient statistics out of ``S = sum_i a_i z_i z_i^T`` (shape (..., 13, 13))."""
    n = S[..., 12, 12]
    sum_R = S[..., :9, 12].reshape(S.shape[:-2] + (3, 3))
    sum_x = S[..., 9:12, 12]
    sum_RR = S[..., :9, :9].reshape(S.shape[:-2] + (3, 3, 3, 3))  # [a,b,c,d]: R_ab R_cd
    sum_Rx = S[..., :9, 9:12].reshape(S.shape[:-2] + (3, 3, 3))  # [a,b,c]: R_ab x_c
    return n, sum_R, sum_x, sum_RR, sum_Rx


def _matvec(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    return (M @ v[..., None])[..., 0]


def update_offset_gaussian(
    S: np.ndarray,
    means: np.ndarray,
    covariances: np.ndarray,
    hand_s: np.ndarray,
    *,
    learn_offset: bool,
    update: UpdateOrder = "joint",
    reg_covar: float = 0.0,
    precisions: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One M-step of the position part of every component, batched over leading axes.

    Parameters
    ----------
    S : (..., 13, 13) ``sum_i a_ij z_i z_i^T`` per component (see :func:`moment_features`);
        must have ``S[..., 12, 12] > 0`` (the caller handles empty components).
    means, covariances, hand_s : (..., 3), (..., 3, 3), (..., 3) current parameters.
    learn_offset : update ``hand_s``; if False it is kept (fixed-offset variant).
    update : ``"joint"``: ``(mu, s)`` maximise the expected log-likelihood jointly given the
        current ``V`` (an ECM step, cannot lower it), then ``V`` given the new ``(mu, s)``.
        ``"parallel"``: the paper's order, ``s`` from the old ``mu`` and ``V``, ``mu`` from
        the old ``s``, ``V`` from the old ``(mu, s)``.
    reg_covar : added to the diagonal of every new covariance.
    precisions : (..., 3, 3) inverses of ``covariances`` if the caller has them already.

    Returns
    -------
    (means, covariances, hand_s) : the updated parameters.

    Notes
    -----
    Eliminating ``mu`` leaves ``H s = -g`` with ``H = sum a (R - Rbar)^T A (R - Rbar)``.
    Directions of ``s`` along which the component's rotations hardly vary (eigenvalues of
    ``H`` below ``IDENTIFIABILITY_RCOND * n * tr(A)/3``) are not identifiable: a shift of
    ``s`` there is undone by a shift of ``mu``. Both orders update ``s`` only inside the
    identifiable subspace and keep its current value (initially the fixed offset) in the
    others; for the joint order this is an exact conditional maximisation over a subspace
    containing the current point, so the step still cannot lower the expected
    log-likelihood. With all orientations equal the offset stays put and the position part
    is an ordinary Gaussian mixture of ``x + R s``.
    """
    n, sum_R, sum_x, sum_RR, sum_Rx = _blocks(S)
    if learn_offset:
        A = precision_and_log_det(covariances)[0] if precisions is None else precisions
        nn = n[..., None, None]
        R_bar = sum_R / nn
        x_bar = sum_x / n[..., None]
        # sum_i a R^T A R, [b, d] = sum_ac A_ac sum_RR[a, b, c, d], and sum_i a R^T A x,
        # [b] = sum_ac A_ac sum_Rx[a, b, c], as batched matrix-vector products.
        lead = sum_RR.shape[:-4]
        A_vec = A.reshape(lead + (9, 1))
        RtAR = (np.moveaxis(sum_RR, (-4, -2), (-2, -1)).reshape(lead + (9, 9)) @ A_vec).reshape(
            lead + (3, 3)
        )
        RtAx = (np.swapaxes(sum_Rx, -3, -2).reshape(lead + (3, 9)) @ A_vec)[..., 0]
        RbtA = np.swapaxes(R_bar, -1, -2) @ A
        H = RtAR - nn * (RbtA @ R_bar)
        g = RtAx - n[..., None] * _matvec(RbtA, x_bar)
        lam, U = np.linalg.eigh(0.5 * (H + np.swapaxes(H, -1, -2)))
        scale = IDENTIFIABILITY_RCOND * n * np.trace(A, axis1=-2, axis2=-1) / 3.0
        keep = lam > scale[..., None]
        inv_lam = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
        if update == "joint":
            grad = _matvec(H, hand_s) + g
            step = -_matvec(U, inv_lam * _matvec(np.swapaxes(U, -1, -2), grad))
        else:
            # Paper: s = (sum a R^T A R)^-1 sum a R^T A (mu - x), projected on the
            # identifiable subspace.
            rhs = _matvec(np.swapaxes(sum_R, -1, -2), _matvec(A, means)) - RtAx
            s_par = np.linalg.solve(RtAR, rhs[..., None])[..., 0]
            step = _matvec(U, keep * _matvec(np.swapaxes(U, -1, -2), s_par - hand_s))
        new_s = hand_s + step
    else:
        new_s = hand_s
    # The parallel order takes the mean from the previous offset and V from the previous
    # (mu, s); the joint order (and the fixed offset) from the new ones.
    parallel = learn_offset and update == "parallel"
    new_means = (_matvec(sum_R, hand_s if parallel else new_s) + sum_x) / n[..., None]
    C = residual_map(means, hand_s) if parallel else residual_map(new_means, new_s)
    new_cov = C @ S @ np.swapaxes(C, -1, -2) / n[..., None, None]
    new_cov = 0.5 * (new_cov + np.swapaxes(new_cov, -1, -2)) + reg_covar * np.eye(3)
    return new_means, new_cov, new_s
