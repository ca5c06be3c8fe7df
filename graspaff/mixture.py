"""The affordance mixture: offset-aware Gaussian x orientation density, fitted by batched EM.

docs/spec.md §3. ``h(x, R) = sum_j w_j p_j(x, R) f_j(q)`` with the position part of
:mod:`graspaff.position` and a Dimroth-Watson or girdle orientation part from
:mod:`graspaff.orientation`. Densities are with respect to Lebesgue measure on R^3 (metres)
times the uniform *probability* measure on S^3, so ``score_samples`` is in log(1/m^3).

All ``n_init`` restarts are advanced together: the state of every attempt is an array with
leading axes (attempt, component), and each E and M step is one dense matrix product between
the responsibilities and a per-sample feature table computed once per fit (see
:func:`graspaff.position.moment_features`).
"""

from __future__ import annotations

import inspect
import json
import os
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, Sequence

import numpy as np
from scipy.special import logsumexp

from graspaff.exceptions import InputError, NotFittedError
from graspaff.files import MAX_FILE_EXTENT_M, atomic_write_text, read_json, to_jsonable
from graspaff.orientation import (
    DimrothWatson,
    Girdle,
    girdle_kappa_from_dispersion,
    log_c_girdle,
    log_c_watson,
    orientation_from_dict,
    scatter_eigh,
    watson_kappa_from_dispersion,
)
from graspaff.position import (
    UPDATE_ORDERS,
    Z_DIM,
    gaussian_quadratic,
    moment_features,
    moment_map,
    offset_gaussian_log_pdf,
    precision_and_log_det,
    qq_from_z,
    update_offset_gaussian,
)
from graspaff.provenance import library_versions
from graspaff.rotations import as_positions, as_unit_quaternions, quat_to_matrix

#: The estimator's own offset modes (``offset=``). The experiment's algorithms
#: (:mod:`graspaff.algorithms`) map onto them; the estimator never sees those names.
OFFSET_MODES: tuple[str, ...] = ("learned", "fixed")
#: Concentration every orientation part starts from.
INITIAL_KAPPA = 5.0
#: A component whose responsibilities sum to less than this many samples keeps its previous
#: parameters (weight floored at ``WEIGHT_FLOOR``) instead of being re-estimated.
MIN_COMPONENT_COUNT = 1.0
WEIGHT_FLOOR = 1e-12
#: Log-responsibilities are clipped here before ``exp``: far-underflowing arguments make
#: ``exp`` an order of magnitude slower and contribute nothing.
_LOG_CLIP = -100.0
_EXP_CLIP = float(np.exp(np.full(1, _LOG_CLIP))[0])
#: Below this fraction of entries above ``_LOG_CLIP`` the E-step exponentiates only those
#: (gathered) and fills the rest with ``exp(_LOG_CLIP)``: bit for bit what clipping and a
#: full ``exp`` give, and ``exp`` (~5 ns an entry without AVX-512) dominates the E-step.
#: Measured break-even of the gather on the development machine: about half the entries.
SPARSE_EXP_FRACTION = 0.5
_FORMAT = "graspaff.AffordanceMixture"
#: Version 2 added ``converged``, ``center`` and ``scale``; version 3 the object the model was
#: learned for and the writer's library versions. Files of versions 1 and 2 load without them.
_VERSION = 3


def _as_seed_sequence(random_state: Any) -> np.random.SeedSequence:
    if isinstance(random_state, np.random.SeedSequence):
        return random_state
    if isinstance(random_state, np.random.Generator):
        return np.random.SeedSequence(int(random_state.integers(2**63)))
    if random_state is None or (isinstance(random_state, Integral) and random_state >= 0):
        return np.random.SeedSequence(random_state)
    raise ValueError(
        f"random_state must be None, a non-negative int, a SeedSequence or a Generator, "
        f"got {random_state!r}"
    )


def _check_pair(obj_p_hand: Any, obj_q_hand: Any, name: str = "") -> tuple[np.ndarray, ...]:
    pre = f"{name}: " if name else ""
    p = as_positions(obj_p_hand, f"{pre}obj_p_hand")
    q = as_unit_quaternions(obj_q_hand, f"{pre}obj_q_hand")
    if len(p) != len(q):
        raise ValueError(
            f"{pre}obj_p_hand and obj_q_hand must have the same length, got {len(p)} and {len(q)}"
        )
    if len(p) == 0:
        raise ValueError(f"{pre}obj_p_hand is empty")
    return p, q


@dataclass
class _Attempts:
    """State of all attempts in scaled coordinates; leading axes (attempt, component)."""

    log_weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    precisions: np.ndarray  # inverses of the covariances
    log_dets: np.ndarray  # log det of the covariances
    offsets: np.ndarray
    projectors: np.ndarray  # u u^T (Watson) or u1 u1^T + u2 u2^T (girdle), (K, M, 4, 4)
    eigvecs: np.ndarray  # (K, M, 4, 4) columns = scatter eigenvectors, descending
    kappas: np.ndarray
    log_norms: np.ndarray


@dataclass
class _AttemptResults:
    state: _Attempts
    ell: np.ndarray  # (K,) final training ELL (scaled coordinates)
    ell_history: np.ndarray  # (K, T) ELL after each M-step
    ell_before_mstep: np.ndarray  # (K, T) ELL of the same responsibilities, old parameters
    log_likelihood_history: np.ndarray  # (K, T) observed log-likelihood at each E-step
    n_iter: np.ndarray  # (K,)
    converged: np.ndarray  # (K,) stopped by ``tol`` before ``max_iter``
    val_icl: np.ndarray | None  # (K,) ICL on the validation set (original units)


class AffordanceMixture:
    """Mixture of grasp affordances over hand poses in the object frame.

    Each component ``j`` is ``w_j N(R s_j + x - mu_j; 0, V_j) f_j(q)`` with ``f_j`` a
    Dimroth-Watson (first ``n_watson`` components) or girdle density (the next ``n_girdle``).

    Parameters
    ----------
    n_watson, n_girdle : number of components of each orientation kind (total >= 1).
    offset : ``"learned"`` (per-component offset ``s_j``) or ``"fixed"`` (one given offset).
    fixed_offset : (3,) hand-frame offset of the fixed variant, and the starting offset of the
        learned one; None means zero.
    n_init : number of EM attempts from random initial conditions, advanced together.
    max_iter : EM steps per attempt (0 leaves the initial conditions).
    tol : an attempt stops once its mean log-likelihood changes by less than ``tol``
        (0: always run ``max_iter`` steps, as the paper's schedule does).
    reg_covar : added to the diagonal of every covariance (m^2), as in scikit-learn.
    zeta : ICL penalty factor.
    random_state : None, int, ``numpy.random.SeedSequence`` or ``Generator``. Attempt ``k``
        draws its initial conditions from the ``k``-th spawned child, so its result does not
        depend on how many other attempts run beside it.
    weights_init : (M,) initial weights for every attempt (default uniform).
    means_init : (M, 3) initial reference-point means for every attempt (default: random
        samples' reference points under the starting offset).
    update : order of the offset/mean/covariance updates, ``"joint"`` (default: better
        held-out CLL in ``benchmarks/compare_update_orders.py``, and monotone) or the paper's
        ``"parallel"`` (see :func:`graspaff.position.update_offset_gaussian`).

    Notes
    -----
    Initial conditions of one attempt: ``M`` distinct random training samples seed the
    components; component ``j``'s mean is seed ``j``'s reference point ``x + R s0``, its
    covariance isotropic with variance ``var(y) M^(-2/3)`` (``var(y)`` the mean per-axis
    variance of all reference points), its offset ``s0 = fixed_offset``, its Watson axis the
    seed's quaternion, or its girdle plane spanned by the seed's quaternion and a random
    orthogonal one, with concentration ``INITIAL_KAPPA``.

    Attributes
    ----------
    weights_ : (M,) ndarray
        Mixing weights, summing to 1.
    kinds_ : list of str, length M
        ``"watson"`` or ``"girdle"``: the orientation density of each component.
    means_ : (M, 3) ndarray, m, object frame
        Means of the grasp reference points ``y = x + R s``.
    covariances_ : (M, 3, 3) ndarray, m^2, object frame
        Covariances of the reference points (``reg_covar`` included).
    offsets_ : (M, 3) ndarray, m, hand frame
        Hand-to-reference-point offsets ``s_j``; every row equals ``fixed_offset`` when
        ``offset="fixed"``.
    orientations_ : list of DimrothWatson or Girdle, length M
        Orientation densities on unit quaternions ``obj_q_hand`` (w, x, y, z).
    center_ : (3,) ndarray, m, object frame
        Mean training hand position; EM runs in coordinates centred on it.
    scale_ : float, m
        Root mean per-axis variance of the training hand positions; EM runs in coordinates
        divided by it, so that the moment products stay O(1).
    n_iter_ : int
        EM steps the kept attempt ran.
    converged_ : bool
        Whether the kept attempt stopped by ``tol`` before ``max_iter`` steps. Always False
        with ``tol=0``, the paper's schedule of a fixed number of steps.
    ell_history_ : (n_iter_,) ndarray
        Training expected log-likelihood after each M-step (base measure as for
        :meth:`score_samples`).
    log_likelihood_history_ : (n_iter_,) ndarray
        Training log-likelihood at each E-step.
    """

    def __init__(
        self,
        n_watson: int = 1,
        n_girdle: int = 1,
        *,
        offset: str = "learned",
        fixed_offset: Sequence[float] | np.ndarray | None = None,
        n_init: int = 60,
        max_iter: int = 20,
        tol: float = 0.0,
        reg_covar: float = 1e-6,
        zeta: float = 4.0,
        random_state: Any = None,
        weights_init: Sequence[float] | np.ndarray | None = None,
        means_init: Sequence[Sequence[float]] | np.ndarray | None = None,
        update: str = "joint",
    ) -> None:
        self.n_watson = n_watson
        self.n_girdle = n_girdle
        self.offset = offset
        self.fixed_offset = fixed_offset
        self.n_init = n_init
        self.max_iter = max_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.zeta = zeta
        self.random_state = random_state
        self.weights_init = weights_init
        self.means_init = means_init
        self.update = update

    # ------------------------------------------------------------------ estimator contract
    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """Constructor parameters (scikit-learn convention)."""
        return {name: getattr(self, name) for name in _param_names()}

    def set_params(self, **params: Any) -> "AffordanceMixture":
        """Set constructor parameters (scikit-learn convention)."""
        for name, value in params.items():
            if name not in _param_names():
                raise ValueError(f"unknown parameter {name!r} for AffordanceMixture")
            setattr(self, name, value)
        return self

    @property
    def n_components(self) -> int:
        """Total number of components."""
        return int(self.n_watson) + int(self.n_girdle)

    def _check_params(self) -> None:
        for name in ("n_watson", "n_girdle"):
            v = getattr(self, name)
            if not isinstance(v, Integral) or isinstance(v, bool) or v < 0:
                raise ValueError(f"{name} must be a non-negative int, got {v!r}")
        if self.n_components < 1:
            raise ValueError(
                f"n_watson + n_girdle must be at least 1, got {self.n_watson} + {self.n_girdle}"
            )
        if self.offset not in OFFSET_MODES:
            raise ValueError(f"offset must be one of {OFFSET_MODES}, got {self.offset!r}")
        if self.update not in UPDATE_ORDERS:
            raise ValueError(f"update must be one of {UPDATE_ORDERS}, got {self.update!r}")
        if not isinstance(self.n_init, Integral) or self.n_init < 1:
            raise ValueError(f"n_init must be a positive int, got {self.n_init!r}")
        if not isinstance(self.max_iter, Integral) or self.max_iter < 0:
            raise ValueError(f"max_iter must be a non-negative int, got {self.max_iter!r}")
        for name in ("tol", "reg_covar", "zeta"):
            v = getattr(self, name)
            if not isinstance(v, Real) or not np.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        self._fixed_offset()
        self._weights_init()
        self._means_init()

    def _fixed_offset(self) -> np.ndarray:
        if self.fixed_offset is None:
            return np.zeros(3)
        s = np.asarray(self.fixed_offset, dtype=float)
        if s.shape != (3,) or not np.all(np.isfinite(s)):
            raise ValueError(
                f"fixed_offset must be None or a finite 3-vector (metres, hand frame), "
                f"got shape {s.shape}"
            )
        return s

    def _weights_init(self) -> np.ndarray | None:
        if self.weights_init is None:
            return None
        w = np.asarray(self.weights_init, dtype=float)
        if w.shape != (self.n_components,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(
                f"weights_init must be {self.n_components} positive finite numbers, got {w!r}"
            )
        if abs(w.sum() - 1.0) > 1e-6:
            raise ValueError(f"weights_init must sum to 1, got sum {w.sum()}")
        return w / w.sum()

    def _means_init(self) -> np.ndarray | None:
        if self.means_init is None:
            return None
        m = np.asarray(self.means_init, dtype=float)
        if m.shape != (self.n_components, 3) or not np.all(np.isfinite(m)):
            raise ValueError(
                f"means_init must be a finite ({self.n_components}, 3) array, got shape {m.shape}"
            )
        return m

    # ------------------------------------------------------------------ fitting
    def fit(
        self,
        obj_p_hand: Any,
        obj_q_hand: Any,
        validation: tuple[Any, Any] | None = None,
        *,
        race: tuple[int, int] | None = None,
    ) -> "AffordanceMixture":
        """Fit by EM from ``n_init`` random starts, advanced together.

        Parameters
        ----------
        obj_p_hand : (N, 3) hand positions in the object frame (m).
        obj_q_hand : (N, 4) hand orientations, unit quaternions (w, x, y, z).
        validation : optional ``(obj_p_hand, obj_q_hand)``; if given the attempt with the
            best (lowest) ICL on it is kept, otherwise the one with the best training ELL.
        race : optional ``(steps, keep)``, an approximate shortcut, off by default: after
            ``steps`` EM steps only the ``keep`` attempts with the highest training
            log-likelihood go on; the others are dropped. Not the paper's schedule (see
            docs/mixture.md for how often it changes the selected model).

        Returns
        -------
        self
        """
        self._check_params()
        p, q = _check_pair(obj_p_hand, obj_q_hand)
        if len(p) < self.n_components:
            raise ValueError(
                f"obj_p_hand has {len(p)} samples, fewer than the {self.n_components} components"
            )
        val = None
        if validation is not None:
            if not isinstance(validation, (tuple, list)) or len(validation) != 2:
                raise ValueError("validation must be a pair (obj_p_hand, obj_q_hand)")
            val = _check_pair(*validation, name="validation")
        check_race(race, self.n_init)
        seeds = _as_seed_sequence(self.random_state).spawn(self.n_init)
        res = self._fit_attempts(p, q, seeds, val, race)
        score = res.val_icl if res.val_icl is not None else -res.ell
        best = int(np.argmin(score))
        self._set_fitted(res, best)
        return self

    def _scaled_reg_covar(self) -> float:
        """``reg_covar`` in the fit's scaled coordinates."""
        return self.reg_covar / self.scale_**2

    def _frame(self, p: np.ndarray) -> tuple[np.ndarray, float]:
        center = p.mean(axis=0)
        scale = float(np.sqrt(p.var(axis=0).mean()))
        return center, scale if scale > 0 else 1.0

    def _initial_state(
        self, p: np.ndarray, q: np.ndarray, R: np.ndarray, seeds: Sequence[np.random.SeedSequence]
    ) -> _Attempts:
        M, nw, K = self.n_components, int(self.n_watson), len(seeds)
        s0 = self._fixed_offset() / self.scale_
        y = p + R @ s0
        var_y = float(y.var(axis=0).mean())
        idx = np.empty((K, M), dtype=int)
        extra = np.empty((K, M, 4))
        for k, seed in enumerate(seeds):
            rng = np.random.default_rng(seed)
            idx[k] = rng.choice(len(p), size=M, replace=False)
            extra[k] = rng.normal(size=(M, 4))
        means = y[idx]
        means_init = self._means_init()
        if means_init is not None:
            means = np.broadcast_to((means_init - self.center_) / self.scale_, (K, M, 3)).copy()
        w = self._weights_init()
        log_w = np.log(np.full(M, 1.0 / M) if w is None else w)
        u1 = q[idx]
        u2 = extra - np.sum(extra * u1, -1, keepdims=True) * u1
        u2 /= np.linalg.norm(u2, axis=-1, keepdims=True)
        eigvecs = np.zeros((K, M, 4, 4))
        eigvecs[..., 0] = u1
        eigvecs[..., 1] = u2
        proj = u1[..., :, None] * u1[..., None, :]
        proj[:, nw:] += u2[:, nw:, :, None] * u2[:, nw:, None, :]
        kappas = np.full((K, M), INITIAL_KAPPA)
        covs = np.broadcast_to((var_y * M ** (-2.0 / 3.0) + self._scaled_reg_covar()) * np.eye(3), (K, M, 3, 3))
        precs, log_dets = precision_and_log_det(covs)
        return _Attempts(
            log_weights=np.broadcast_to(log_w, (K, M)).copy(),
            means=means,
            covariances=covs.copy(),
            precisions=precs,
            log_dets=log_dets,
            offsets=np.broadcast_to(s0, (K, M, 3)).copy(),
            projectors=proj,
            eigvecs=eigvecs,
            kappas=kappas,
            log_norms=self._log_norms(kappas),
        )

    def _log_norms(self, kappas: np.ndarray) -> np.ndarray:
        nw = int(self.n_watson)
        out = np.empty_like(kappas)
        out[:, :nw] = log_c_watson(kappas[:, :nw])
        out[:, nw:] = log_c_girdle(kappas[:, nw:])
        return out

    def _coefficients(self, st: _Attempts, to_moments: np.ndarray) -> np.ndarray:
        """(K, M, F) weights with ``log(w_j g_j) = weights . moment_features``, for the
        feature basis whose moment map is ``to_moments``."""
        G = gaussian_quadratic(st.means, st.precisions, st.log_dets, st.offsets)
        K, M = st.kappas.shape
        lin = st.kappas[..., None] * (
            st.projectors.reshape(K, M, 16) @ qq_from_z().reshape(16, Z_DIM)
        )
        G[..., :, 12] += 0.5 * lin
        G[..., 12, :] += 0.5 * lin
        G[..., 12, 12] += st.log_weights - st.log_norms
        return (G.reshape(K * M, Z_DIM * Z_DIM) @ to_moments.T).reshape(K, M, -1)

    def _m_step(self, st: _Attempts, S: np.ndarray, S_all: np.ndarray, N: int) -> _Attempts:
        nw = int(self.n_watson)
        n = S[..., 12, 12]
        empty = n < MIN_COMPONENT_COUNT
        S_safe = np.where(empty[..., None, None], S_all, S)
        n_safe = S_safe[..., 12, 12]
        means, covs, offs = update_offset_gaussian(
            S_safe,
            st.means,
            st.covariances,
            st.offsets,
            learn_offset=self.offset == "learned",
            update=self.update,
            reg_covar=self._scaled_reg_covar(),
            precisions=st.precisions,
        )
        precs, log_dets = precision_and_log_det(covs)
        T = (S_safe[..., :, 12] @ qq_from_z().reshape(16, Z_DIM).T).reshape(n.shape + (4, 4))
        T /= n_safe[..., None, None]
        lam, vecs = scatter_eigh(T)
        kappas = np.empty_like(n)
        proj = vecs[..., :, 0, None] * vecs[..., None, :, 0]
        kappas[:, :nw] = watson_kappa_from_dispersion(np.clip(1.0 - lam[:, :nw, 0], 0.0, 1.0))
        g = vecs[:, nw:, :, 1]
        proj[:, nw:] += g[..., :, None] * g[..., None, :]
        kappas[:, nw:] = girdle_kappa_from_dispersion(
            np.clip(lam[:, nw:, 2] + lam[:, nw:, 3], 0.0, 1.0)
        )
        w = np.maximum(n, WEIGHT_FLOOR * N)
        log_w = np.log(w / w.sum(axis=1, keepdims=True))
        log_norms = self._log_norms(kappas)
        new = _Attempts(
            log_weights=log_w,
            means=means,
            covariances=covs,
            precisions=precs,
            log_dets=log_dets,
            offsets=offs,
            projectors=proj,
            eigvecs=vecs,
            kappas=kappas,
            log_norms=log_norms,
        )
        if not empty.any():
            return new
        # Empty components keep their previous parameters; only the (floored) weight is new.
        # In place, since usually only a few components are empty (``offs`` may be the very
        # array ``st.offsets``; writing its own values back is harmless).
        for name in _Attempts.__dataclass_fields__:
            if name != "log_weights":
                getattr(new, name)[empty] = getattr(st, name)[empty]
        return new

    def _feature_table(self, ps: np.ndarray, q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(N, F)`` feature table of scaled positions ``ps`` and its moment map.

        A fixed offset is folded into the reference points ``y = x + R s0``: EM then runs with
        offset zero in the 19-column offset-free basis instead of the 71-column one.
        """
        if self.offset == "fixed":
            s0 = self._fixed_offset() / self.scale_
            return moment_features(ps + R @ s0, q, offset_free=True), moment_map(offset_free=True)
        return moment_features(ps, q), moment_map()

    def _fit_attempts(
        self,
        p: np.ndarray,
        q: np.ndarray,
        seeds: Sequence[np.random.SeedSequence],
        validation: tuple[np.ndarray, np.ndarray] | None = None,
        race: tuple[int, int] | None = None,
    ) -> _AttemptResults:
        """Run EM for every seeded attempt at once (arrays validated by the caller); with
        ``race`` the results are those of the attempts that were kept, in seed order."""
        self.center_, self.scale_ = self._frame(p)
        ps = (p - self.center_) / self.scale_
        R = quat_to_matrix(q)
        N, M, K, T = len(p), self.n_components, len(seeds), int(self.max_iter)
        race = effective_race(race, K, T)
        offset_free = self.offset == "fixed"
        phi, to_moments = self._feature_table(ps, q, R)
        phi_t = np.ascontiguousarray(phi.T)
        S_all = (phi.sum(axis=0) @ to_moments).reshape(Z_DIM, Z_DIM)
        st = self._initial_state(ps, q, R, seeds)
        if offset_free:
            st.offsets.fill(0.0)

        e_step = _EStep(phi_t, K, M)

        def expected_ll(coef: np.ndarray, stats: np.ndarray) -> np.ndarray:
            return np.einsum("kmf,kmf->k", coef, stats.reshape(coef.shape))

        ell_hist = np.zeros((K, T))
        ell_before = np.zeros((K, T))
        ll_hist = np.zeros((K, T))
        n_iter = np.zeros(K, dtype=int)
        active = np.ones(K, dtype=bool)
        coef = self._coefficients(st, to_moments)
        prev_ll = np.full(K, -np.inf)
        for t in range(T):
            if race is not None and t == race[0]:
                keep = race_survivors(ll_hist[:, t - 1], race[1])
                st = _Attempts(**{f: getattr(st, f)[keep] for f in _Attempts.__dataclass_fields__})
                coef, n_iter, active, prev_ll = coef[keep], n_iter[keep], active[keep], prev_ll[keep]
                ell_hist, ell_before, ll_hist = ell_hist[keep], ell_before[keep], ll_hist[keep]
                K = len(keep)
                e_step = _EStep(phi_t, K, M)
            loglik, stats = e_step(coef)
            ll_hist[:, t] = loglik
            ell_before[:, t] = expected_ll(coef, stats)
            S = (stats @ to_moments).reshape(K, M, Z_DIM, Z_DIM)  # sum_i a_ij z_i z_i^T
            new = self._m_step(st, S, S_all, N)
            if not active.all():
                new = _select(active, new, st)
            st = new
            coef = self._coefficients(st, to_moments)
            ell_hist[:, t] = expected_ll(coef, stats)
            n_iter += active
            if self.tol > 0:
                active &= ~(np.abs(loglik - prev_ll) / N < self.tol)
                prev_ll = loglik
                if not active.any():
                    break
        _, stats = e_step(coef)
        ell = expected_ll(coef, stats)
        log_jac = 3.0 * np.log(self.scale_)
        val_icl = None
        if validation is not None:
            vp, vq = validation
            phi_v = self._feature_table((vp - self.center_) / self.scale_, vq, quat_to_matrix(vq))[0]
            L = (coef.reshape(K * M, -1) @ phi_v.T).reshape(K, M, -1)
            cll = L.max(axis=1).sum(axis=1) - len(vp) * log_jac
            val_icl = -2.0 * cll + self.zeta * self.n_parameters() * np.log(len(vp))
        if offset_free:
            s0 = self._fixed_offset() / self.scale_
            st.offsets = np.broadcast_to(s0, st.offsets.shape).copy()
        return _AttemptResults(
            state=st,
            ell=ell - N * log_jac,
            ell_history=ell_hist[:, : n_iter.max(initial=0)] - N * log_jac,
            ell_before_mstep=ell_before[:, : n_iter.max(initial=0)] - N * log_jac,
            log_likelihood_history=ll_hist[:, : n_iter.max(initial=0)] - N * log_jac,
            n_iter=n_iter,
            converged=~active if self.tol > 0 else np.zeros(K, dtype=bool),
            val_icl=val_icl,
        )

    def _set_fitted(self, res: _AttemptResults, k: int) -> None:
        st, c, sc = res.state, self.center_, self.scale_
        nw = int(self.n_watson)
        self.weights_ = np.exp(st.log_weights[k])
        self.kinds_ = ["watson"] * nw + ["girdle"] * int(self.n_girdle)
        self.means_ = c + sc * st.means[k]
        self.covariances_ = sc**2 * st.covariances[k]
        self.offsets_ = sc * st.offsets[k]
        self.orientations_ = [
            DimrothWatson(st.eigvecs[k, j, :, 0], float(st.kappas[k, j]))
            if j < nw
            else Girdle(st.eigvecs[k, j, :, :2].T, float(st.kappas[k, j]))
            for j in range(self.n_components)
        ]
        self.n_iter_ = int(res.n_iter[k])
        self.converged_ = bool(res.converged[k])
        self.ell_history_ = res.ell_history[k, : self.n_iter_].copy()
        self.log_likelihood_history_ = res.log_likelihood_history[k, : self.n_iter_].copy()

    # ------------------------------------------------------------------ scoring
    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise NotFittedError("this AffordanceMixture is not fitted yet; call fit first")

    def _weighted_log_prob(self, obj_p_hand: Any, obj_q_hand: Any) -> np.ndarray:
        """(N, M) ``log(w_j g_j(x_i, R_i))``."""
        self._check_fitted()
        p, q = _check_pair(obj_p_hand, obj_q_hand)
        R = quat_to_matrix(q)
        cols = [
            np.log(w) + offset_gaussian_log_pdf(p, R, mu, V, s) + o.log_pdf(q)
            for w, mu, V, s, o in zip(
                self.weights_,
                self.means_,
                self.covariances_,
                self.offsets_,
                self.orientations_,
                strict=True,
            )
        ]
        return np.stack(cols, axis=1)

    def score_samples(self, obj_p_hand: Any, obj_q_hand: Any) -> np.ndarray:
        """Log-density ``log h(x_i, R_i)`` per sample.

        Base measure: Lebesgue on R^3 (metres) times the uniform probability on S^3.
        """
        return logsumexp(self._weighted_log_prob(obj_p_hand, obj_q_hand), axis=1)

    def score(self, obj_p_hand: Any, obj_q_hand: Any) -> float:
        """Mean log-density per sample (see :meth:`score_samples`)."""
        return float(self.score_samples(obj_p_hand, obj_q_hand).mean())

    def predict_proba(self, obj_p_hand: Any, obj_q_hand: Any) -> np.ndarray:
        """(N, M) responsibilities."""
        L = self._weighted_log_prob(obj_p_hand, obj_q_hand)
        return np.exp(L - logsumexp(L, axis=1, keepdims=True))

    def predict(self, obj_p_hand: Any, obj_q_hand: Any) -> np.ndarray:
        """(N,) index of the most likely component of each sample."""
        return np.argmax(self._weighted_log_prob(obj_p_hand, obj_q_hand), axis=1)

    def ell(self, obj_p_hand: Any, obj_q_hand: Any) -> float:
        """Expected log-likelihood ``sum_ij a_ij log(w_j g_j)`` (base measure as above)."""
        L = self._weighted_log_prob(obj_p_hand, obj_q_hand)
        a = np.exp(L - logsumexp(L, axis=1, keepdims=True))
        return float(np.sum(a * L))

    def cll(self, obj_p_hand: Any, obj_q_hand: Any) -> float:
        """Completed log-likelihood: each sample under its most likely component only."""
        return float(self._weighted_log_prob(obj_p_hand, obj_q_hand).max(axis=1).sum())

    def icl(self, obj_p_hand: Any, obj_q_hand: Any) -> float:
        """``-2 CLL + zeta * n_parameters * log N`` on the given set (lower is better)."""
        n = len(np.asarray(obj_p_hand))
        return -2.0 * self.cll(obj_p_hand, obj_q_hand) + self.zeta * self.n_parameters() * np.log(n)

    def n_parameters(self) -> int:
        """Free parameters (docs/spec.md §3): weights M-1; per component mean 3 + covariance 6,
        learned offset 3, Watson 4 / girdle 5."""
        per = 9 + (3 if self.offset == "learned" else 0)
        return (
            self.n_components - 1
            + self.n_components * per
            + int(self.n_watson) * DimrothWatson.n_parameters
            + int(self.n_girdle) * Girdle.n_parameters
        )

    def sample(
        self, n: int, random_state: Any = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Draw ``n`` hand poses.

        Returns
        -------
        obj_p_hand : (n, 3) hand positions: sampled reference point minus ``R s_j``.
        obj_q_hand : (n, 4) hand orientations.
        labels : (n,) component of each sample.
        """
        self._check_fitted()
        if not isinstance(n, Integral) or n < 0:
            raise ValueError(f"n must be a non-negative int, got {n!r}")
        rng = np.random.default_rng(random_state)
        labels = rng.choice(self.n_components, size=n, p=self.weights_ / self.weights_.sum())
        p = np.empty((n, 3))
        q = np.empty((n, 4))
        for j in range(self.n_components):
            sel = np.flatnonzero(labels == j)
            if len(sel) == 0:
                continue
            y = rng.multivariate_normal(self.means_[j], self.covariances_[j], size=len(sel))
            qj = np.asarray(self.orientations_[j].sample(len(sel), rng), dtype=float)
            p[sel] = y - quat_to_matrix(qj) @ self.offsets_[j]
            q[sel] = qj
        return p, q, labels

    # ------------------------------------------------------------------ persistence
    def to_dict(self, object_name: str | None = None) -> dict[str, Any]:
        """JSON-ready dictionary of the parameters and the fitted state (format version 3).

        ``object_name`` is the object the model was learned for (``None``: none, e.g. the
        synthetic two-ring set); the library versions of the writer are recorded beside it.
        """
        params = self.get_params()
        for name in ("fixed_offset", "weights_init", "means_init"):
            if params[name] is not None:
                params[name] = np.asarray(params[name], dtype=float).tolist()
        if not (params["random_state"] is None or isinstance(params["random_state"], Integral)):
            params["random_state"] = None
        elif params["random_state"] is not None:
            params["random_state"] = int(params["random_state"])
        out: dict[str, Any] = {"format": _FORMAT, "version": _VERSION, "object": object_name,
                               "versions": library_versions(), "params": params}
        if hasattr(self, "weights_"):
            out["fitted"] = {
                "weights": self.weights_.tolist(),
                "kinds": list(self.kinds_),
                "means": self.means_.tolist(),
                "covariances": self.covariances_.tolist(),
                "offsets": self.offsets_.tolist(),
                "orientations": [o.to_dict() for o in self.orientations_],
                "n_iter": self.n_iter_,
                "converged": self.converged_,
                "center": self.center_.tolist(),
                "scale": self.scale_,
                "ell_history": self.ell_history_.tolist(),
                "log_likelihood_history": self.log_likelihood_history_.tolist(),
            }
        return out

    @classmethod
    def from_dict(cls, d: Any, object_name: str | None = None) -> "AffordanceMixture":
        """Inverse of :meth:`to_dict`, validating every field (formats 1 to 3).

        Parameters
        ----------
        d : dict
            The model dictionary.
        object_name : str, optional
            The object the caller will use the model for; the file must hold a fitted model
            and record the same object (formats 1 and 2 record none and are then refused).

        Raises
        ------
        InputError
            Naming the field and what is wrong: unknown format or version, bad parameters,
            fitted arrays of the wrong shape, non-finite values, weights that are negative or do
            not sum to 1, covariances that are not symmetric positive definite, ``kinds`` that
            disagree with the orientation densities or with ``n_watson``/``n_girdle``.
        """
        if not isinstance(d, dict) or d.get("format") != _FORMAT:
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            raise InputError(f"not a {_FORMAT} model (format {got!r})", field="format")
        version = d.get("version")
        if isinstance(version, bool) or version not in range(1, _VERSION + 1):
            raise InputError(f"version {version!r} is unknown; this reader knows 1 to {_VERSION}", field="version")
        recorded = d.get("object") if version >= 3 else None
        if recorded is not None and not isinstance(recorded, str):
            raise InputError(f"must be an object name or null, got {recorded!r}", field="object")
        if object_name is not None and recorded != object_name:
            if version < 3:
                raise InputError(f"format version {version} records no object, so it cannot be checked "
                                 f"against {object_name!r}; refit the model", field="object")
            raise InputError(f"the model was learned for {recorded!r}, not {object_name!r}", field="object")
        params = d.get("params")
        if not isinstance(params, dict):
            raise InputError(f"must be a dictionary, got {type(params).__name__}", field="params")
        unknown = sorted(set(params) - set(_param_names()))
        if unknown:
            raise InputError(f"unknown parameters {unknown}", field="params")
        model = cls(**params)
        try:
            model._check_params()
        except ValueError as exc:
            raise InputError(str(exc), field="params") from None
        f = d.get("fitted")
        if f is None and object_name is not None:
            raise InputError(f"missing: the model was never fitted, so it has nothing to say about {object_name!r}",
                             field="fitted")
        if f is not None:
            orientations = _check_fitted_dict(f, int(model.n_watson), int(model.n_girdle), version)
            model.weights_ = np.asarray(f["weights"], dtype=float)
            model.kinds_ = list(f["kinds"])
            model.means_ = np.asarray(f["means"], dtype=float)
            model.covariances_ = np.asarray(f["covariances"], dtype=float)
            model.offsets_ = np.asarray(f["offsets"], dtype=float)
            model.orientations_ = orientations
            model.n_iter_ = int(f["n_iter"])
            if version >= 2:
                model.converged_ = bool(f["converged"])
                model.center_ = np.asarray(f["center"], dtype=float)
                model.scale_ = float(f["scale"])
            model.ell_history_ = np.asarray(f["ell_history"], dtype=float)
            model.log_likelihood_history_ = np.asarray(f["log_likelihood_history"], dtype=float)
        return model

    def save(self, path: str | os.PathLike, object_name: str | None = None) -> None:
        """Write :meth:`to_dict` as strict JSON, atomically (temporary file + ``os.replace``)."""
        atomic_write_text(path, json.dumps(to_jsonable(self.to_dict(object_name)), indent=1, allow_nan=False))

    @classmethod
    def load(cls, path: str | os.PathLike, object_name: str | None = None) -> "AffordanceMixture":
        """Read and validate a model written by :meth:`save` (see :meth:`from_dict`).

        Raises
        ------
        InputError
            Naming ``path``, the field and what is wrong.
        """
        d = read_json(path)
        try:
            return cls.from_dict(d, object_name)
        except InputError as exc:
            raise InputError(exc.reason, path=path, field=exc.field) from None


#: Relative tolerance of the symmetry of a stored covariance and of the weights' sum.
_FILE_RTOL = 1e-6


def _field_array(f: dict, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """``f[name]`` as a finite float array of ``shape``, else :class:`InputError`."""
    field = f"fitted.{name}"
    if name not in f:
        raise InputError("missing", field=field)
    try:
        a = np.asarray(f[name], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"must be numeric, shape {shape}", field=field) from None
    if a.shape != shape:
        raise InputError(f"must have shape {shape}, got {a.shape}", field=field)
    if not np.all(np.isfinite(a)):
        raise InputError("holds NaN or inf", field=field)
    return a


def _check_fitted_dict(f: Any, n_watson: int, n_girdle: int, version: int) -> list[DimrothWatson | Girdle]:
    """Validate the ``fitted`` part of a model dictionary (see :meth:`AffordanceMixture.from_dict`);
    returns its orientation densities, which validating them has built."""
    if not isinstance(f, dict):
        raise InputError(f"must be a dictionary, got {type(f).__name__}", field="fitted")
    if version >= 2:
        _field_array(f, "center", (3,))
        scale = _field_array(f, "scale", ())
        if not scale > 0:
            raise InputError(f"must be a positive length, got {float(scale)!r}", field="fitted.scale")
        if not isinstance(f.get("converged"), bool):
            raise InputError(f"must be true or false, got {f.get('converged')!r}", field="fitted.converged")
    m = n_watson + n_girdle
    w = _field_array(f, "weights", (m,))
    if np.any(w < 0) or abs(w.sum() - 1.0) > _FILE_RTOL:
        raise InputError(f"must be {m} non-negative numbers summing to 1, got {w.tolist()}",
                         field="fitted.weights")
    want = ["watson"] * n_watson + ["girdle"] * n_girdle
    if f.get("kinds") != want:
        raise InputError(f"must be {want} (n_watson={n_watson}, n_girdle={n_girdle}), got {f.get('kinds')!r}",
                         field="fitted.kinds")
    for name in ("means", "offsets"):
        a = _field_array(f, name, (m, 3))
        if np.abs(a).max() > MAX_FILE_EXTENT_M:
            raise InputError(f"holds a coordinate of {np.abs(a).max():.3g} m, beyond {MAX_FILE_EXTENT_M:g} m",
                             field=f"fitted.{name}")
    cov = _field_array(f, "covariances", (m, 3, 3))
    for j, c in enumerate(cov):
        if not np.allclose(c, c.T, rtol=_FILE_RTOL, atol=0.0):
            raise InputError(f"component {j} is not symmetric", field="fitted.covariances")
        try:
            np.linalg.cholesky(c)
        except np.linalg.LinAlgError:
            raise InputError(f"component {j} is not positive definite (eigenvalues "
                             f"{np.linalg.eigvalsh(c).tolist()})", field="fitted.covariances") from None
        if np.sqrt(np.linalg.eigvalsh(c).max()) > MAX_FILE_EXTENT_M:
            raise InputError(f"component {j} has a standard deviation beyond {MAX_FILE_EXTENT_M:g} m",
                             field="fitted.covariances")
    ori = f.get("orientations")
    if not isinstance(ori, list) or len(ori) != m:
        raise InputError(f"must be a list of {m} densities", field="fitted.orientations")
    orientations = []
    for j, (o, kind) in enumerate(zip(ori, want)):
        if not isinstance(o, dict) or o.get("kind") != kind:
            got = o.get("kind") if isinstance(o, dict) else type(o).__name__
            raise InputError(f"component {j} must be a {kind} density (as fitted.kinds says), got {got!r}",
                             field="fitted.orientations")
        try:
            orientations.append(orientation_from_dict(o))
        except KeyError as exc:
            raise InputError(f"component {j}: missing {exc}", field="fitted.orientations") from None
        except (ValueError, TypeError) as exc:
            raise InputError(f"component {j}: {exc}", field="fitted.orientations") from None
    n_iter = f.get("n_iter")
    if isinstance(n_iter, bool) or not isinstance(n_iter, int) or n_iter < 0:
        raise InputError(f"must be an integer >= 0, got {n_iter!r}", field="fitted.n_iter")
    for name in ("ell_history", "log_likelihood_history"):
        h = f.get(name)
        if not isinstance(h, list) or len(h) != n_iter or not all(
            v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in h
        ):
            raise InputError(f"must be a list of {n_iter} numbers (one per EM step)", field=f"fitted.{name}")
    return orientations


class _EStep:
    """The E-step of ``K`` attempts x ``M`` components on ``N`` samples, in preallocated
    buffers: log-densities by one matrix product with the feature table, then normalised in
    place into responsibilities, then the responsibility-weighted feature sums. The stages
    are separate methods so that ``benchmarks/bench_em.py`` can time each on a real state.
    """

    def __init__(self, phi_t: np.ndarray, K: int, M: int) -> None:
        self.phi_t = phi_t  # (F, N), C-contiguous
        N = phi_t.shape[1]
        self.buf = np.empty((K * M, N))
        self._resp3 = self.buf.reshape(K, M, N)
        self._mx = np.empty((K, N))
        self._tot = np.empty((K, N))
        # Whether the previous step had few enough entries above the clip to gather them;
        # both branches give identical bits, so this only decides the speed.
        self._sparse = False

    def log_densities(self, coef: np.ndarray) -> None:
        """``log(w_j g_j(x_i))`` of every attempt and component into ``buf``."""
        np.matmul(coef.reshape(self.buf.shape[0], -1), self.phi_t, out=self.buf)

    def normalise(self) -> np.ndarray:
        """Turn ``buf`` into responsibilities; returns each attempt's log-likelihood."""
        resp3, mx, tot, flat = self._resp3, self._mx, self._tot, self.buf.reshape(-1)
        np.max(resp3, axis=1, out=mx)
        np.subtract(resp3, mx[:, None, :], out=resp3)
        if self._sparse:
            keep = np.flatnonzero(flat > _LOG_CLIP)
            values = np.exp(flat[keep])
            flat.fill(_EXP_CLIP)
            flat[keep] = values
            n_kept = keep.size
        else:
            np.maximum(flat, _LOG_CLIP, out=flat)
            np.exp(flat, out=flat)
            n_kept = np.count_nonzero(flat > _EXP_CLIP)
        self._sparse = n_kept < SPARSE_EXP_FRACTION * flat.size
        np.sum(resp3, axis=1, out=tot)
        loglik = (mx + np.log(tot)).sum(axis=1)
        # Multiplying by the reciprocal is one division per sample instead of per entry.
        np.reciprocal(tot, out=tot)
        np.multiply(resp3, tot[:, None, :], out=resp3)
        return loglik

    def moments(self) -> np.ndarray:
        """``(K * M, F)`` responsibility-weighted feature sums."""
        # (F, N) x (N, K*M) runs faster in BLAS than (K*M, N) x (N, F).
        return (self.phi_t @ self.buf.T).T

    def __call__(self, coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-attempt log-likelihood and feature sums of the responsibilities of ``coef``."""
        self.log_densities(coef)
        return self.normalise(), self.moments()


def effective_race(race: tuple[int, int] | None, n_init: int, max_iter: int) -> tuple[int, int] | None:
    """The race :meth:`AffordanceMixture.fit` runs for a validated ``race`` (:func:`check_race`):
    ``race``, or ``None`` where it changes nothing, keeping every attempt (``keep >= n_init``) or
    starting no earlier than the last EM step would end (``steps >= max_iter``)."""
    if race is None:
        return None
    steps, keep = int(race[0]), int(race[1])
    return None if keep >= n_init or steps >= max_iter else (steps, keep)


def race_survivors(log_likelihood: np.ndarray, keep: int) -> np.ndarray:
    """The attempts a race lets go on (seed order): the ``keep`` with the highest observed
    log-likelihood at its last E-step (``log_likelihood``, one per attempt), ties to the first."""
    return np.sort(np.argsort(-log_likelihood, kind="stable")[:keep])


def check_race(race: Any, n_init: int) -> None:
    """Validate the ``race`` argument of :meth:`AffordanceMixture.fit`."""
    if race is None:
        return
    ok = (
        isinstance(race, (tuple, list))
        and len(race) == 2
        and all(isinstance(v, Integral) and not isinstance(v, bool) for v in race)
    )
    if not ok or race[0] < 1 or not 1 <= race[1] <= n_init:
        raise ValueError(
            f"race must be None or (steps >= 1, keep in 1..n_init={n_init}) integers, got {race!r}"
        )


def _param_names() -> list[str]:
    return [n for n in inspect.signature(AffordanceMixture.__init__).parameters if n != "self"]


def _select(mask: np.ndarray, new: _Attempts, old: _Attempts) -> _Attempts:
    """Per-attempt choice between two states (``mask`` True -> ``new``)."""
    out = {}
    for name in _Attempts.__dataclass_fields__:
        a, b = getattr(new, name), getattr(old, name)
        out[name] = np.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), a, b)
    return _Attempts(**out)
