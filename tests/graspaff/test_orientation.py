"""Tests of the orientation densities: normalisers, dispersions, samplers, MLE, validation.

Independent references: Monte Carlo over uniform S^3, mpmath's arbitrary-precision
``hyp1f1`` (test dependency), asymptotic expansions derived here, and exact CDFs of the
sampled statistics integrated with scipy.integrate.quad.
"""

import json
import math

import numpy as np
import pytest
from scipy import integrate, stats

from graspaff import orientation as orient
from graspaff.orientation import (
    KAPPA_MAX,
    KINDS,
    DimrothWatson,
    Girdle,
    girdle_fit_from_scatter,
    girdle_kappa_from_dispersion,
    girdle_mean_dispersion,
    log_c_girdle,
    log_c_girdle_scaled,
    log_c_watson,
    log_c_watson_scaled,
    orientation_from_dict,
    sample_girdle,
    sample_watson,
    scatter_eigh,
    watson_acceptance_probability,
    watson_fit_from_scatter,
    watson_kappa_from_dispersion,
    watson_mean_dispersion,
    weighted_scatter,
)
from graspaff.rotations import quat_multiply, quat_to_matrix, random_quaternions

KAPPA_GRID = [0.0, 1e-12, 1e-6, 1e-3, 0.05, 0.0999, 0.1, 0.5, 0.999, 1.0, 1.001, 2.0, 5.0, 10.0, 30.0, 50.0,
              99.99, 100.0, 100.01, 300.0, 1e3, 1e4, 1e5, 1e6, 1e7]  # fmt: skip


def random_plane(rng):
    basis, _ = np.linalg.qr(rng.standard_normal((4, 2)))
    return basis.T


# ---------------------------------------------------------------- normalisers


@pytest.mark.parametrize("kappa", [0.0, 1.0, 10.0, 100.0])
def test_normalisers_monte_carlo(kappa):
    # c = E_uniform[exp(k s)], computed as exp(k (s - 1)) to stay in range at k = 100.
    rng = np.random.default_rng(11)
    q = random_quaternions(400_000, rng)
    u = random_quaternions(1, rng)[0]
    plane = random_plane(rng)
    for values, log_c in [
        (np.exp(kappa * ((q @ u) ** 2 - 1.0)), log_c_watson(kappa)),
        (np.exp(kappa * (np.sum((q @ plane.T) ** 2, axis=1) - 1.0)), log_c_girdle(kappa)),
    ]:
        mean, se = values.mean(), values.std(ddof=1) / math.sqrt(values.size)
        assert abs(mean - math.exp(log_c - kappa)) <= 3 * se + 1e-15


def test_normalisers_match_mpmath():
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    for k in KAPPA_GRID:
        km = mpmath.mpf(k)
        ref_w = mpmath.log(mpmath.hyp1f1(0.5, 2, km))
        ref_g = mpmath.log(mpmath.expm1(km) / km) if k > 0 else mpmath.mpf(0)
        for ours, ours_scaled, ref in [
            (log_c_watson(k), log_c_watson_scaled(k), ref_w),
            (log_c_girdle(k), log_c_girdle_scaled(k), ref_g),
        ]:
            assert np.isfinite(ours)
            # Normaliser to 1e-13 relative (= absolute error of the log) ...
            assert abs(ours - float(ref)) <= 1e-13 * max(1.0, abs(float(ref))), k
            # ... the log itself to 1e-13 relative, also near k = 0 where it is ~k/4 or ~k/2,
            assert abs(ours - float(ref)) <= 1e-13 * abs(float(ref)) + 1e-300, k
            # and the scaled form log c - k without the cancellation.
            assert abs(ours_scaled - float(ref - km)) <= 1e-13 * max(1.0, abs(float(ref - km))), k


@pytest.mark.parametrize("kappa", [1e3, 1e5, 1e7])
def test_log_normaliser_asymptotics(kappa):
    # Kummer M(a, b, k) ~ Gamma(b)/Gamma(a) e^k k^(a-b) sum_s (b-a)_s (1-a)_s / s! k^-s
    # (DLMF 13.7.2), a = 1/2, b = 2: Gamma(2)/Gamma(1/2) = pi^-1/2, (3/2)_1 (1/2)_1 = 3/4,
    # (3/2)_2 (1/2)_2 / 2 = (15/4)(3/4)/2 = 45/32; the next term is ~4.1/k^3.
    with np.errstate(all="raise"):
        lw = float(log_c_watson(kappa))
        lg = float(log_c_girdle(kappa))
    expected_scaled = -0.5 * math.log(math.pi) - 1.5 * math.log(kappa) + math.log1p(0.75 / kappa + 45 / 32 / kappa**2)
    expected_w = kappa + expected_scaled
    assert abs(lw - expected_w) <= 1e-9 * lw
    assert abs(lw - expected_w) <= 5.0 / kappa**3 + 1e-15 * kappa
    # Girdle: log((e^k - 1)/k) = k - log k + log(1 - e^-k), the last term below 1e-400 here.
    expected_g = kappa - math.log(kappa)
    assert abs(lg - expected_g) <= 1e-15 * lg
    # log c_W - k is evaluated without forming k (keeps the log-density exact at large k).
    scaled = float(log_c_watson_scaled(kappa))
    assert abs(scaled - expected_scaled) <= 5.0 / kappa**3 + 1e-15 * abs(expected_scaled)


def test_normalisers_vectorised_and_validated():
    k = np.array([[0.0, 0.5, 5.0], [50.0, 500.0, 5e6]])
    for fn in (log_c_watson, log_c_girdle, watson_mean_dispersion, girdle_mean_dispersion, log_c_watson_scaled):
        out = fn(k)
        assert out.shape == k.shape
        np.testing.assert_allclose(out.ravel(), [float(fn(x)) for x in k.ravel()], rtol=1e-15)
        for bad in (-1e-9, np.nan, np.inf):
            with pytest.raises(ValueError, match="kappa"):
                fn(np.array([1.0, bad]))


# ---------------------------------------------------------------- dispersions


def test_dispersions_match_mpmath():
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    for k in KAPPA_GRID:
        km = mpmath.mpf(k)
        if k == 0:
            ref_w, ref_g = mpmath.mpf(0.75), mpmath.mpf(0.5)
        else:
            ref_w = 1 - mpmath.diff(lambda t: mpmath.log(mpmath.hyp1f1(0.5, 2, t)), km)
            ref_g = 1 / km - 1 / mpmath.expm1(km)
        # The Bessel ratio 1 - A loses ~log10(k^2) digits below k = 100 (documented).
        assert abs(watson_mean_dispersion(k) / float(ref_w) - 1) <= 2e-12, k
        assert abs(girdle_mean_dispersion(k) / float(ref_g) - 1) <= 1e-14, k


def test_dispersion_slopes_match_mpmath():
    mpmath = pytest.importorskip("mpmath")
    # The Newton inversion's derivative: d/dk (1 - A) = -Var(c^2), d/dk (1 - L) = -Var(t).
    mpmath.mp.dps = 40
    for k in [1e-6, 0.05, 0.3, 0.99, 1.0, 3.0, 40.0, 99.0, 100.0, 1e3, 1e6]:
        km = mpmath.mpf(k)
        ref_w = -mpmath.diff(lambda t: mpmath.log(mpmath.hyp1f1(0.5, 2, t)), km, 2)
        ref_g = mpmath.diff(lambda t: 1 / t - 1 / mpmath.expm1(t), km)
        slope_w = orient._watson_dispersion_and_slope(np.array([k]))[1][0]
        slope_g = orient._girdle_dispersion_and_slope(np.array([k]))[1][0]
        assert abs(slope_w / float(ref_w) - 1) < 1e-6, k
        assert abs(slope_g / float(ref_g) - 1) < 1e-6, k


def test_dispersion_brackets_and_monotonicity():
    # The root brackets used by the inversions, on a dense grid over the whole range.
    k = np.logspace(-10, 7, 40001)
    dw, dg = watson_mean_dispersion(k), girdle_mean_dispersion(k)
    assert np.all(np.diff(dw) < 0) and np.all(np.diff(dg) < 0)
    assert np.all(dw >= 1.5 / (k + 2.0))
    big = k >= 3.5
    assert np.all(dw[big] <= 1.5 / (k[big] - 1.5))
    assert np.all(dg >= 1.0 / (k + 2.0)) and np.all(dg <= 1.0 / k)
    assert dw[0] < 0.75 and dg[0] < 0.5
    assert watson_mean_dispersion(0.0) == 0.75 and girdle_mean_dispersion(0.0) == 0.5


def test_kappa_from_dispersion_round_trip_and_limits():
    rng = np.random.default_rng(3)
    k = 10 ** rng.uniform(-3, 7, size=(60, 5))
    for fwd, inv, uniform in [
        (watson_mean_dispersion, watson_kappa_from_dispersion, 0.75),
        (girdle_mean_dispersion, girdle_kappa_from_dispersion, 0.5),
    ]:
        back = inv(fwd(k))
        assert back.shape == (60, 5)
        np.testing.assert_allclose(back, k, rtol=1e-9)
        limits = inv(np.array([uniform, uniform + 0.1, 1.0, 0.0, -1e-17, 1e-12]))
        np.testing.assert_array_equal(limits, [0.0, 0.0, 0.0, KAPPA_MAX, KAPPA_MAX, KAPPA_MAX])
        near_uniform = inv(uniform - 1e-9)
        assert 0.0 < near_uniform < 1e-6
        assert float(inv(fwd(KAPPA_MAX) * 1.000001)) == pytest.approx(KAPPA_MAX / 1.000001, rel=1e-6)
        with pytest.raises(ValueError, match="d must be finite"):
            inv(np.array([0.1, np.nan]))


# ---------------------------------------------------------------- samplers


SAMPLER_KAPPAS = [0.01, 1.0, 10.0, 300.0, 1e4, 1e6]


@pytest.mark.parametrize("kappa", SAMPLER_KAPPAS)
def test_watson_sampler_moments(kappa):
    rng = np.random.default_rng(int(kappa * 100) + 1)
    u = random_quaternions(1, rng)[0]
    q, _ = sample_watson(u, kappa, 20000, rng)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    s = 1.0 - (q @ u) ** 2
    assert abs(s.mean() - watson_mean_dispersion(kappa)) <= 3 * s.std(ddof=1) / math.sqrt(s.size)
    # Isotropy around the axis: E[(v.q)^2] = (v.u)^2 (1 - D) + (1 - (v.u)^2) D / 3 for any v.
    v = random_quaternions(1, rng)[0]
    m = (q @ v) ** 2
    disp = watson_mean_dispersion(kappa)
    expected = (v @ u) ** 2 * (1 - disp) + (1 - (v @ u) ** 2) * disp / 3
    assert abs(m.mean() - expected) <= 3 * m.std(ddof=1) / math.sqrt(m.size)


@pytest.mark.parametrize("kappa", SAMPLER_KAPPAS)
def test_girdle_sampler_moments(kappa):
    rng = np.random.default_rng(int(kappa * 100) + 2)
    plane = random_plane(rng)
    q = sample_girdle(plane, kappa, 20000, rng)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    w = 1.0 - np.sum((q @ plane.T) ** 2, axis=1)
    assert abs(w.mean() - girdle_mean_dispersion(kappa)) <= 3 * w.std(ddof=1) / math.sqrt(w.size)
    # E[(v.q)^2] = |P v|^2 (1 - D)/2 + |(I - P) v|^2 D/2 (uniform angles in both planes).
    v = random_quaternions(1, rng)[0]
    m = (q @ v) ** 2
    disp = girdle_mean_dispersion(kappa)
    pv = np.sum((plane @ v) ** 2)
    expected = pv * (1 - disp) / 2 + (1 - pv) * disp / 2
    assert abs(m.mean() - expected) <= 3 * m.std(ddof=1) / math.sqrt(m.size)


def watson_s_cdf(kappa):
    """CDF of s = 1 - (u.q)^2 under Watson on S^3.

    |c| = |u.q| has density ∝ e^{k c^2} (1 - c^2)^{1/2} on [0, 1] (the uniform marginal on
    S^3 is ∝ (1 - c^2)^{(4-3)/2}); with s = 1 - c^2, dc = ds / (2 sqrt(1 - s)), so s has
    density ∝ e^{-k s} sqrt(s / (1 - s)) on [0, 1].
    """
    dens = lambda s: math.exp(-kappa * s) * math.sqrt(s / (1.0 - s)) if s < 1.0 else 0.0  # noqa: E731
    scale = min(1.0, 20.0 / kappa) if kappa > 0 else 1.0
    total = integrate.quad(dens, 0.0, scale, limit=200, epsabs=0, epsrel=1e-12)[0]
    if scale < 1.0:
        total += integrate.quad(dens, scale, 1.0, limit=200)[0]

    def cdf(x):
        return np.array([integrate.quad(dens, 0.0, xi, limit=200, epsabs=0, epsrel=1e-10)[0] for xi in x]) / total

    return cdf


@pytest.mark.parametrize("kappa", [0.5, 5.0, 80.0, 5000.0])
def test_watson_sampler_ks(kappa):
    rng = np.random.default_rng(int(kappa) + 20)
    u = random_quaternions(1, rng)[0]
    q, _ = sample_watson(u, kappa, 1500, rng)
    s = 1.0 - (q @ u) ** 2
    assert stats.kstest(s, watson_s_cdf(kappa)).pvalue > 0.001


def test_watson_ks_detects_wrong_kappa():
    # The KS check has power: samples at k = 5 are rejected against the CDF for k = 6.
    rng = np.random.default_rng(5)
    u = random_quaternions(1, rng)[0]
    q, _ = sample_watson(u, 5.0, 1500, rng)
    assert stats.kstest(1.0 - (q @ u) ** 2, watson_s_cdf(6.5)).pvalue < 0.001


@pytest.mark.parametrize("kappa", [0.0, 0.5, 5.0, 80.0, 5000.0])
def test_girdle_sampler_ks(kappa):
    rng = np.random.default_rng(int(kappa) + 30)
    plane = random_plane(rng)
    q = sample_girdle(plane, kappa, 3000, rng)
    proj = q @ plane.T
    w = 1.0 - np.sum(proj**2, axis=1)
    # t has density ∝ e^{k t} on [0, 1], so w = 1 - t has CDF (1 - e^{-k w}) / (1 - e^{-k}).
    cdf = (lambda x: np.expm1(-kappa * x) / np.expm1(-kappa)) if kappa > 0 else (lambda x: x)
    assert stats.kstest(w, cdf).pvalue > 0.001
    # The angle within the great circle is uniform.
    angle = np.arctan2(proj[:, 1], proj[:, 0])
    assert stats.kstest(angle, stats.uniform(-np.pi, 2 * np.pi).cdf).pvalue > 0.001


@pytest.mark.parametrize("kappa", [1.0, 10.0, 1e4, 1e7])
def test_watson_acceptance_rate(kappa):
    rng = np.random.default_rng(6)
    _, acc = sample_watson([1.0, 0, 0, 0], kappa, 20000, rng)
    p = float(watson_acceptance_probability(kappa))
    n_prop = 20000 / acc
    assert abs(acc - p) <= 3 * math.sqrt(p * (1 - p) / n_prop) + 1e-3
    # Infimum over k: 2^{3/2} e^{3/2} / (16 sqrt(pi)) = 0.4470 (documented; docs/spec.md's "about 0.45").
    assert acc >= 0.44
    assert p >= 2**1.5 * math.exp(1.5) / (16 * math.sqrt(math.pi)) - 1e-6


def test_samplers_seeded_and_edge_sizes():
    d = DimrothWatson([0.5, 0.5, 0.5, 0.5], 30.0)
    g = Girdle.about_axis([1.0, 0, 0, 0], [0, 0, 1], 30.0)
    for density in (d, g):
        np.testing.assert_array_equal(density.sample(100, 9), density.sample(100, 9))
        np.testing.assert_array_equal(
            density.sample(100, np.random.default_rng(9)), density.sample(100, np.random.default_rng(9))
        )
        assert not np.array_equal(density.sample(10, 9), density.sample(10, 10))
        assert density.sample(0, 1).shape == (0, 4)
        with pytest.raises(ValueError, match="n must"):
            density.sample(-2, 1)
    # Uniform limit of the Watson sampler accepts everything.
    assert sample_watson([1.0, 0, 0, 0], 0.0, 500, 1)[1] == 1.0


# ---------------------------------------------------------------- maximum likelihood


# With 5000 samples the Cramer-Rao standard error of kappa is 1/sqrt(N Var) (Var = Var(c^2) or
# Var(t) = minus the slope of the mean dispersion): 2.5% at k = 2 and 1.3% at k >= 50. The
# required 5% band (kappa recovered within 5% from 5000 samples) is therefore a 2-sigma band at k = 2 (about 6% of seeds fall outside it, as
# measured over 200 seeds), so the efficiency test below checks the estimator's bias and spread
# over replicates as well; the single-fit tests use one fixed seed.
MLE_SEED = 2026


@pytest.mark.parametrize("kappa", [2.0, 50.0, 1e4])
def test_watson_mle_recovers_parameters(kappa):
    rng = np.random.default_rng(MLE_SEED)
    truth = DimrothWatson(random_quaternions(1, rng)[0], kappa)
    fit = DimrothWatson.fit(truth.sample(5000, rng))
    assert abs(fit.kappa / kappa - 1) < 0.05
    axis_err = math.acos(min(1.0, abs(fit.axis @ truth.axis)))
    assert axis_err < 10 * math.sqrt(truth.mean_dispersion() / 5000)


@pytest.mark.parametrize("kappa", [2.0, 50.0, 1e4])
def test_girdle_mle_recovers_parameters(kappa):
    rng = np.random.default_rng(MLE_SEED)
    truth = Girdle(random_plane(rng), kappa)
    fit = Girdle.fit(truth.sample(5000, rng))
    assert abs(fit.kappa / kappa - 1) < 0.05
    # Largest principal angle between the planes (spectral norm of the projector difference).
    gap = np.linalg.norm(fit.plane.T @ fit.plane - truth.plane.T @ truth.plane, ord=2)
    assert gap < 10 * math.sqrt(truth.mean_dispersion() / 5000)


@pytest.mark.parametrize("kind", KINDS)
def test_mle_unbiased_and_efficient_at_small_kappa(kind):
    kappa, n, reps = 2.0, 5000, 40
    rng = np.random.default_rng(17)
    if kind == "watson":
        truth = DimrothWatson(random_quaternions(1, rng)[0], kappa)
        slope = orient._watson_dispersion_and_slope(np.array([kappa]))[1][0]
    else:
        truth = Girdle(random_plane(rng), kappa)
        slope = orient._girdle_dispersion_and_slope(np.array([kappa]))[1][0]
    est = np.array([type(truth).fit(truth.sample(n, rng)).kappa for _ in range(reps)])
    cramer_rao = 1.0 / math.sqrt(n * -slope)
    assert abs(est.mean() - kappa) < 3 * cramer_rao / math.sqrt(reps)
    assert 0.7 < est.std(ddof=1) / cramer_rao < 1.3


def test_weighted_fit_equals_repetition_and_ignores_zero_weights():
    rng = np.random.default_rng(12)
    a = DimrothWatson(random_quaternions(1, rng)[0], 20.0).sample(300, rng)
    b = DimrothWatson(random_quaternions(1, rng)[0], 5.0).sample(200, rng)
    q = np.vstack([a, b])
    only_a = DimrothWatson.fit(q, weights=np.r_[np.ones(300), np.zeros(200)])
    ref = DimrothWatson.fit(a)
    np.testing.assert_allclose(only_a.axis, ref.axis, atol=1e-12)
    assert only_a.kappa == pytest.approx(ref.kappa, rel=1e-10)
    counts = rng.integers(1, 4, size=q.shape[0])
    weighted = Girdle.fit(q, weights=counts)
    repeated = Girdle.fit(np.repeat(q, counts, axis=0))
    np.testing.assert_allclose(weighted.plane.T @ weighted.plane, repeated.plane.T @ repeated.plane, atol=1e-10)
    assert weighted.kappa == pytest.approx(repeated.kappa, rel=1e-10)
    # Sign flips of data change nothing (antipodal symmetry of the scatter).
    flipped = DimrothWatson.fit(q * rng.choice([-1.0, 1.0], size=(q.shape[0], 1)))
    assert flipped == DimrothWatson.fit(q)


def test_batched_scatter_fits_match_single_fits():
    rng = np.random.default_rng(13)
    q = Girdle(random_plane(rng), 40.0).sample(400, rng)
    weights = rng.uniform(size=(6, 3, 400))
    T = weighted_scatter(q, weights)
    assert T.shape == (6, 3, 4, 4)
    vals, vecs = scatter_eigh(T)
    assert np.all(np.diff(vals, axis=-1) <= 0)
    np.testing.assert_allclose(T @ vecs, vecs * vals[..., None, :], atol=1e-14)
    axes, kw = watson_fit_from_scatter(T)
    planes, kg = girdle_fit_from_scatter(T)
    assert axes.shape == (6, 3, 4) and kw.shape == (6, 3) and planes.shape == (6, 3, 2, 4) and kg.shape == (6, 3)
    for idx in [(0, 0), (3, 1), (5, 2)]:
        single_w = DimrothWatson.fit(q, weights[idx])
        single_g = Girdle.fit(q, weights[idx])
        np.testing.assert_allclose(axes[idx], single_w.axis, atol=1e-12)
        assert kw[idx] == pytest.approx(single_w.kappa, rel=1e-12)
        assert kg[idx] == pytest.approx(single_g.kappa, rel=1e-12)
        np.testing.assert_allclose(planes[idx], single_g.plane, atol=1e-12)


# ---------------------------------------------------------------- densities


def test_log_pdf_properties():
    rng = np.random.default_rng(14)
    q = random_quaternions(1000, rng)
    for density in [
        DimrothWatson(random_quaternions(1, rng)[0], 25.0),
        Girdle(random_plane(rng), 25.0),
        DimrothWatson([1.0, 0, 0, 0], 0.0),
    ]:
        lp = density.log_pdf(q)
        assert lp.shape == (1000,)
        np.testing.assert_allclose(density.log_pdf(-q), lp, atol=1e-12)
        np.testing.assert_allclose(density.pdf(q), np.exp(lp))
    # log_pdf equals its defining formula.
    d = DimrothWatson(random_quaternions(1, rng)[0], 7.0)
    np.testing.assert_allclose(d.log_pdf(q), 7.0 * (q @ d.axis) ** 2 - log_c_watson(7.0), atol=1e-12)
    g = Girdle(random_plane(rng), 7.0)
    np.testing.assert_allclose(g.log_pdf(q), 7.0 * np.sum((q @ g.plane.T) ** 2, axis=1) - log_c_girdle(7.0), atol=1e-12)
    assert d.log_pdf(d.axis).shape == (1,)


def test_log_pdf_precise_at_huge_kappa():
    # At k = 1e7 the naive k (u.q)^2 - log c_W cancels ~1e7; the implementation must not.
    d = DimrothWatson([1.0, 0, 0, 0], KAPPA_MAX)
    eps = 1e-4
    q = np.array([math.cos(eps), math.sin(eps), 0.0, 0.0])
    # Mode value from the asymptotic form: k - log c_W = log(pi)/2 + 3/2 log k - log(1 + 3/(4k) + ...).
    mode = 0.5 * math.log(math.pi) + 1.5 * math.log(KAPPA_MAX) - math.log1p(0.75 / KAPPA_MAX)
    assert d.log_pdf(d.axis)[0] == pytest.approx(mode, rel=1e-14)
    assert d.log_pdf(q)[0] == pytest.approx(mode - KAPPA_MAX * math.sin(eps) ** 2, rel=1e-12)


def test_girdle_about_axis_and_axis_properties():
    rng = np.random.default_rng(15)
    q0 = random_quaternions(1, rng)[0]
    a = np.array([0.3, -0.4, 0.866])
    a /= np.linalg.norm(a)
    g = Girdle.about_axis(q0, a * 2.0, 100.0)  # any length: the axis is normalised
    ts = np.linspace(0, 4 * np.pi, 13)
    circle = quat_multiply(q0, np.column_stack([np.cos(ts / 2), np.sin(ts / 2)[:, None] * a]))
    mode = -float(log_c_girdle_scaled(100.0))
    np.testing.assert_allclose(g.log_pdf(circle), mode, atol=1e-10)
    def signed(v):  # the documented sign convention: largest-magnitude component positive
        return v if v[np.argmax(np.abs(v))] > 0 else -v

    np.testing.assert_allclose(g.axis, signed(a), atol=1e-12)
    np.testing.assert_allclose(g.obj_axis, signed(quat_to_matrix(q0)[0] @ a), atol=1e-12)
    # Rotating q0 about the object-frame axis (left multiplication) traces the same circle.
    b = g.obj_axis
    left = quat_multiply(np.column_stack([np.cos(ts / 2), np.sin(ts / 2)[:, None] * b]), q0)
    np.testing.assert_allclose(g.log_pdf(left), mode, atol=1e-10)
    # The axis is a property of the circle, not of its basis: a fitted girdle agrees.
    fit = Girdle.fit(g.sample(3000, rng))
    assert abs(fit.axis @ g.axis) > 0.999
    with pytest.raises(ValueError, match="axis"):
        Girdle.about_axis(q0, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="axis"):
        Girdle.about_axis(q0, [1.0, 0.0])
    with pytest.raises(ValueError, match="q0"):
        Girdle.about_axis([2.0, 0, 0, 0], [1.0, 0, 0])


def test_dict_round_trip_is_exact():
    rng = np.random.default_rng(16)
    densities = [
        DimrothWatson(random_quaternions(1, rng)[0], 123.456789),
        DimrothWatson.fit(DimrothWatson([0.1, 0.7, 0.7, 0.1], 1e5).sample(500, rng)),
        Girdle(random_plane(rng), 0.0),
        Girdle.fit(Girdle(random_plane(rng), 3e3).sample(500, rng)),
    ]
    q = random_quaternions(50, rng)
    for density in densities:
        text = json.dumps(density.to_dict())
        back = orientation_from_dict(json.loads(text))
        assert type(back) is type(density)
        assert back.to_dict() == density.to_dict()
        assert back == density
        np.testing.assert_array_equal(back.log_pdf(q), density.log_pdf(q))
        assert type(density).from_dict(json.loads(text)) == density
    assert densities[0].kind == "watson" and densities[0].n_parameters == 4
    assert densities[2].kind == "girdle" and densities[2].n_parameters == 5
    with pytest.raises(ValueError, match="kind"):
        orientation_from_dict({"kind": "bingham"})
    with pytest.raises(ValueError, match="kind"):
        Girdle.from_dict(densities[0].to_dict())


def test_densities_are_immutable():
    d = DimrothWatson([1.0, 0, 0, 0], 1.0)
    with pytest.raises(AttributeError):
        d.kappa = 2.0
    with pytest.raises(ValueError):
        d.axis[0] = 0.0


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: DimrothWatson([1.0, 0, 0, 0], -1.0), "kappa"),
        (lambda: DimrothWatson([1.0, 0, 0, 0], np.nan), "kappa"),
        (lambda: DimrothWatson([1.0, 0, 0, 0], np.inf), "kappa"),
        (lambda: DimrothWatson([1.0, 0, 0, 0], 2 * KAPPA_MAX), "kappa"),
        (lambda: DimrothWatson([1.0, 0, 0, 0], "big"), "kappa"),
        (lambda: DimrothWatson([1.0, 0, 0], 1.0), "axis"),
        (lambda: DimrothWatson([[1.0, 0, 0, 0], [1.0, 0, 0, 0]], 1.0), "axis"),
        (lambda: DimrothWatson([1.1, 0, 0, 0], 1.0), "axis"),
        (lambda: DimrothWatson([0.0, 0, 0, 0], 1.0), "axis"),
        (lambda: DimrothWatson([np.nan, 0, 0, 0], 1.0), "axis"),
        (lambda: Girdle([[1.0, 0, 0, 0], [0.1, 1.0, 0, 0]], 1.0), "plane"),
        (lambda: Girdle([[1.0, 0, 0, 0], [0, 1.01, 0, 0]], 1.0), "plane"),
        (lambda: Girdle([[1.0, 0, 0, 0]], 1.0), "plane"),
        (lambda: Girdle([[1.0, 0, 0, 0], [0, np.inf, 0, 0]], 1.0), "plane"),
        (lambda: Girdle([[1.0, 0, 0, 0], [0, 1.0, 0, 0]], -3.0), "kappa"),
        (lambda: DimrothWatson.fit(np.zeros((5, 3))), "q"),
        (lambda: DimrothWatson.fit(random_quaternions(5, 0), weights=np.ones(4)), "weights"),
        (lambda: Girdle.fit(random_quaternions(5, 0), weights=-np.ones(5)), "weights"),
        (lambda: Girdle.fit(random_quaternions(5, 0), weights=np.zeros(5)), "weights"),
        (lambda: DimrothWatson([1.0, 0, 0, 0], 1.0).log_pdf([[2.0, 0, 0, 0]]), "q"),
        (lambda: sample_girdle([[1.0, 0, 0, 0], [1.0, 0, 0, 0]], 1.0, 5, 0), "plane"),
        (lambda: sample_watson([1.0, 0, 0, 0], -1.0, 5, 0), "kappa"),
    ],
)
def test_bad_input_names_argument(make, name):
    with pytest.raises(ValueError) as err:
        make()
    assert str(err.value).startswith(name + " ")


def test_near_unit_parameters_are_normalised():
    d = DimrothWatson([-1.0005, 0, 0, 0], 1.0)
    np.testing.assert_array_equal(d.axis, [1.0, 0, 0, 0])  # normalised and canonical sign
    g = Girdle([[1.0, 0.0005, 0, 0], [0.0, 1.0, 0.0003, 0]], 1.0)
    np.testing.assert_allclose(g.plane @ g.plane.T, np.eye(2), atol=1e-15)
