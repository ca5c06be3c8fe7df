"""AffordanceMixture: recovery of known offsets, an oracle against scikit-learn, EM
monotonicity, batching, persistence."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.exceptions import ConvergenceWarning
from sklearn.metrics import adjusted_rand_score
from sklearn.mixture import GaussianMixture

from graspaff import AffordanceMixture, two_rings
from graspaff.orientation import DimrothWatson
from graspaff.rotations import quat_to_matrix, random_quaternions


@pytest.fixture(scope="module")
def rings():
    return two_rings(1000, random_state=0), two_rings(1000, random_state=1)


def _matched(model, truth):
    """Order the model's components like the true grasp types (by nearest offset)."""
    cost = np.linalg.norm(model.offsets_[:, None] - truth.hand_s[None], axis=-1)
    order = [int(np.argmin(cost[:, k])) for k in range(len(truth.hand_s))]
    assert len(set(order)) == len(order)
    return order


@pytest.mark.parametrize("heights", [(0.10, 0.14), (0.12, 0.12)])
def test_learned_offset_recovers_two_rings_and_beats_fixed(heights):
    train = two_rings(1000, heights=heights, random_state=0)
    test = two_rings(1000, heights=heights, random_state=1)
    s_avg = train.hand_s.mean(axis=0)
    learned = AffordanceMixture(0, 2, fixed_offset=s_avg, random_state=0)
    learned.fit(train.obj_p_hand, train.obj_q_hand)
    order = _matched(learned, train)
    assert np.abs(learned.offsets_[order] - train.hand_s).max() < 0.005
    assert np.abs(learned.means_[order] - train.obj_mu).max() < 0.005
    ari = adjusted_rand_score(test.labels, learned.predict(test.obj_p_hand, test.obj_q_hand))
    assert ari >= 0.95
    assert learned.kinds_ == ["girdle", "girdle"]

    fixed = AffordanceMixture(0, 2, offset="fixed", fixed_offset=s_avg, random_state=0)
    fixed.fit(train.obj_p_hand, train.obj_q_hand)
    np.testing.assert_array_equal(fixed.offsets_, np.broadcast_to(s_avg, (2, 3)))
    cll_l = learned.cll(test.obj_p_hand, test.obj_q_hand)
    cll_f = fixed.cll(test.obj_p_hand, test.obj_q_hand)
    # Per sample: a 2.5 cm ring squeezed into a Gaussian costs about a nat and more.
    assert (cll_l - cll_f) / len(test.labels) > 1.0
    if heights[0] == heights[1]:
        # Same reference point and same girdle: without the offsets the types coincide.
        ari_f = adjusted_rand_score(test.labels, fixed.predict(test.obj_p_hand, test.obj_q_hand))
        assert ari_f < 0.5


@pytest.mark.parametrize("offset", ["fixed", "learned"])
def test_equal_orientations_reduce_to_sklearn_gaussian_mixture(offset):
    """Oracle. Every sample has the same orientation and the offset starts at zero.

    The Watson components start from the same axis (a seed's quaternion: all equal) and
    concentration, and every M-step sees the same scatter ``q q^T`` for every component, so
    all components carry the *same* orientation density: its factor cancels from the
    responsibilities and the position part is exactly a Gaussian mixture of ``x``. For the
    learned offset, the offset is unidentifiable in every direction and stays at zero.
    scikit-learn starts from the same weights, means and covariances (ours after 0 steps).
    """
    rng = np.random.default_rng(5)
    centres = np.array([[0.0, 0.0, 0.0], [0.03, 0.01, 0.0], [0.0, 0.05, 0.02]])
    p = np.concatenate([c + rng.normal(scale=s, size=(300, 3)) for c, s in zip(centres, (0.004, 0.008, 0.006), strict=True)])
    q = np.tile(random_quaternions(1, rng), (len(p), 1))
    means0 = centres + np.array([0.01, -0.01, 0.005])
    w0 = np.array([0.5, 0.3, 0.2])
    kw = dict(n_watson=3, n_girdle=0, offset=offset, n_init=1, means_init=means0, weights_init=w0, random_state=0)
    start = AffordanceMixture(max_iter=0, **kw).fit(p, q)
    ours = AffordanceMixture(max_iter=40, **kw).fit(p, q)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ref = GaussianMixture(
            3, covariance_type="full", max_iter=40, tol=0.0, reg_covar=1e-6,
            weights_init=w0, means_init=means0,
            precisions_init=np.linalg.inv(start.covariances_),
        ).fit(p)
    np.testing.assert_allclose(ours.weights_, ref.weights_, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(ours.means_, ref.means_, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(ours.covariances_, ref.covariances_, rtol=1e-5, atol=1e-10)
    np.testing.assert_array_equal(ours.offsets_, np.zeros((3, 3)))
    kappas = [o.kappa for o in ours.orientations_]
    assert kappas[0] == kappas[1] == kappas[2]
    # The observed log-likelihood differs from scikit-learn's (7-D vs 3-D x orientation) only
    # by the orientation factor, a constant.
    diff = ours.score_samples(p, q) - ref.score_samples(p)
    np.testing.assert_allclose(diff, diff[0], atol=1e-6)


def _mixed_data(seed=0):
    """Two rings plus a Watson cluster: every kind and a spread of overlaps."""
    r = two_rings(300, random_state=seed, position_noise=0.003, orientation_noise_deg=3.0)
    rng = np.random.default_rng(seed)
    axis = random_quaternions(1, rng)[0]
    qw = DimrothWatson(axis, 200.0).sample(300, rng)
    pw = np.array([0.05, 0.0, 0.2]) + rng.normal(scale=0.01, size=(300, 3))
    return np.concatenate([r.obj_p_hand, pw]), np.concatenate([r.obj_q_hand, qw])


def test_joint_update_never_lowers_ell(rings):
    """The joint order is an ECM algorithm: given the responsibilities of an iteration, its
    M-step cannot lower the ELL, and the observed log-likelihood never decreases.

    ``reg_covar=0`` because adding a ridge to the covariance makes the V-step maximise a
    slightly penalised ELL instead. Across iterations the ELL ``sum a_t log(w g)`` changes
    also through the entropy of the responsibilities; on overlapping data (``_mixed_data``)
    it can dip by ~1e-6 relative, on the separated two rings it must not (1e-10: round-off of
    the quadratic forms at convergence).
    """
    p, q = _mixed_data()
    model = AffordanceMixture(1, 2, n_init=12, max_iter=30, reg_covar=0.0, update="joint")
    res = model._fit_attempts(p, q, np.random.SeedSequence(7).spawn(12))
    scale = np.abs(res.ell_history).max()
    assert np.all(res.ell_history - res.ell_before_mstep >= -1e-10 * scale)
    assert np.all(np.diff(res.log_likelihood_history, axis=1) >= -1e-10 * scale)
    assert np.all(np.isfinite(res.ell_history))

    train, _ = rings
    model = AffordanceMixture(0, 2, n_init=12, max_iter=30, reg_covar=0.0, update="joint",
                              fixed_offset=train.hand_s.mean(0))
    res = model._fit_attempts(train.obj_p_hand, train.obj_q_hand, np.random.SeedSequence(3).spawn(12))
    scale = np.abs(res.ell_history).max()
    assert np.all(np.diff(res.ell_history, axis=1) >= -1e-10 * scale)
    assert np.all(res.ell_history - res.ell_before_mstep >= -1e-10 * scale)


def test_batched_attempts_equal_one_at_a_time():
    p, q = _mixed_data(1)
    model = AffordanceMixture(1, 2, n_init=6, max_iter=15, random_state=11)
    seeds = np.random.SeedSequence(11).spawn(6)
    batch = model._fit_attempts(p, q, seeds)
    singles = [model._fit_attempts(p, q, [s]) for s in seeds]
    for k, single in enumerate(singles):
        np.testing.assert_allclose(batch.state.means[k], single.state.means[0], rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(batch.state.covariances[k], single.state.covariances[0], rtol=1e-8, atol=1e-14)
        np.testing.assert_allclose(batch.state.offsets[k], single.state.offsets[0], rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(batch.state.kappas[k], single.state.kappas[0], rtol=1e-8)
        np.testing.assert_allclose(batch.ell[k], single.ell[0], rtol=1e-10)
    # fit() keeps the best of the batch, which is the best of the single runs.
    best = int(np.argmax([s.ell[0] for s in singles]))
    model.fit(p, q)
    np.testing.assert_allclose(model.ell(p, q), singles[best].ell[0], rtol=1e-8)
    np.testing.assert_allclose(
        model.means_, model.center_ + model.scale_ * singles[best].state.means[0], rtol=1e-8, atol=1e-12
    )
    assert len(np.unique(np.round(batch.ell, 6))) > 1, "attempts should differ"


def test_gathered_exp_gives_the_bits_of_the_full_exp(monkeypatch):
    """The E-step exponentiates only entries above the clip when few are (a speed choice
    made from the previous step); forcing either branch on every step changes no bit."""
    from graspaff import mixture

    p, q = _mixed_data(2)
    fits, clipped = [], []
    real_exp = np.exp

    def counting_exp(x, *args, **kwargs):
        clipped.append(np.count_nonzero(x == mixture._LOG_CLIP))
        return real_exp(x, *args, **kwargs)

    for fraction in (0.0, 2.0):  # never gather / always gather after the first step
        monkeypatch.setattr(mixture, "SPARSE_EXP_FRACTION", fraction)
        monkeypatch.setattr(mixture.np, "exp", counting_exp)
        m = AffordanceMixture(2, 2, n_init=8, max_iter=10, random_state=3)
        fits.append(m._fit_attempts(p, q, np.random.SeedSequence(3).spawn(8)))
        monkeypatch.undo()
    assert max(clipped) > 0, "the data must leave entries below the clip"
    dense, sparse = fits
    for name in ("means", "covariances", "offsets", "kappas", "log_weights"):
        np.testing.assert_array_equal(getattr(sparse.state, name), getattr(dense.state, name), err_msg=name)
    np.testing.assert_array_equal(sparse.log_likelihood_history, dense.log_likelihood_history)


def test_batched_validation_icl_matches_direct_scores(rings):
    train, val = rings
    model = AffordanceMixture(1, 2, n_init=4, random_state=2)
    seeds = np.random.SeedSequence(2).spawn(4)
    res = model._fit_attempts(train.obj_p_hand, train.obj_q_hand, seeds, (val.obj_p_hand, val.obj_q_hand))
    model.fit(train.obj_p_hand, train.obj_q_hand, validation=(val.obj_p_hand, val.obj_q_hand))
    assert model.icl(val.obj_p_hand, val.obj_q_hand) == pytest.approx(res.val_icl.min(), rel=1e-8)
    assert model.ell(train.obj_p_hand, train.obj_q_hand) == pytest.approx(res.ell[np.argmin(res.val_icl)], rel=1e-8)


def test_save_load_round_trip(rings, tmp_path):
    train, val = rings
    model = AffordanceMixture(1, 1, n_init=5, random_state=3).fit(train.obj_p_hand, train.obj_q_hand)
    path = tmp_path / "model.json"
    model.save(path)
    loaded = AffordanceMixture.load(path)
    np.testing.assert_array_equal(
        loaded.score_samples(val.obj_p_hand, val.obj_q_hand), model.score_samples(val.obj_p_hand, val.obj_q_hand)
    )
    assert loaded.to_dict() == model.to_dict()
    again = AffordanceMixture.from_dict(model.to_dict())
    for name in ("weights_", "means_", "covariances_", "offsets_", "ell_history_"):
        np.testing.assert_array_equal(getattr(again, name), getattr(model, name))
    assert again.kinds_ == model.kinds_ and again.n_iter_ == model.n_iter_


def test_sample_round_trip_recovers_model(rings):
    train, _ = rings
    model = AffordanceMixture(0, 2, fixed_offset=train.hand_s.mean(0), random_state=4)
    model.fit(train.obj_p_hand, train.obj_q_hand)
    p, q, labels = model.sample(4000, random_state=9)
    assert p.shape == (4000, 3) and q.shape == (4000, 4) and labels.shape == (4000,)
    # Samples drawn from the model are labelled by the model as their own component.
    assert np.mean(model.predict(p, q) == labels) > 0.99
    # Reference points x + R s_j of the samples sit at the component means.
    for j in range(2):
        y = p[labels == j] + quat_to_matrix(q[labels == j]) @ model.offsets_[j]
        np.testing.assert_allclose(y.mean(0), model.means_[j], atol=5e-4)
    np.testing.assert_allclose(np.bincount(labels) / 4000, model.weights_, atol=0.03)


def test_unidentifiable_offset_stays_at_fixed_offset():
    rng = np.random.default_rng(8)
    q0 = random_quaternions(1, rng)[0]
    # Orientations 0.1 deg apart: a shift of s is undone by a shift of mu.
    q = DimrothWatson(q0, 3e6).sample(500, rng)
    p = rng.normal(scale=0.002, size=(500, 3))
    s0 = np.array([0.01, -0.02, 0.03])
    model = AffordanceMixture(1, 0, fixed_offset=s0, n_init=3, random_state=0).fit(p, q)
    np.testing.assert_allclose(model.offsets_[0], s0, atol=1e-6)
    assert np.all(np.isfinite(model.covariances_))
    # The reference point mean absorbs the offset: the hand positions are still fitted.
    assert np.all(np.isfinite(model.score_samples(p, q)))


def test_component_losing_its_samples_stays_finite():
    rng = np.random.default_rng(3)
    p = rng.normal(scale=0.01, size=(400, 3))
    q = DimrothWatson(np.array([1.0, 0, 0, 0]), 50.0).sample(400, rng)
    far = np.array([[0.0, 0.0, 0.0], [5.0, 5.0, 5.0]])
    model = AffordanceMixture(2, 0, n_init=2, max_iter=10, means_init=far, random_state=0).fit(p, q)
    assert model.weights_[1] < 1e-9
    np.testing.assert_array_equal(model.means_[1], far[1])
    for name in ("weights_", "means_", "covariances_", "offsets_", "ell_history_"):
        assert np.all(np.isfinite(getattr(model, name))), name
    assert np.all(np.isfinite(model.score_samples(p, q)))


def test_n_parameters_follows_spec():
    assert AffordanceMixture(1, 1).n_parameters() == 1 + 2 * 12 + 4 + 5
    assert AffordanceMixture(2, 0, offset="fixed").n_parameters() == 1 + 2 * 9 + 2 * 4


def test_tol_stops_attempts_independently():
    p, q = _mixed_data(2)
    model = AffordanceMixture(1, 2, n_init=5, max_iter=200, tol=1e-6, random_state=0).fit(p, q)
    assert model.n_iter_ < 200
    seeds = np.random.SeedSequence(0).spawn(5)
    batch = model._fit_attempts(p, q, seeds)
    single = model._fit_attempts(p, q, seeds[:1])
    assert batch.n_iter[0] == single.n_iter[0]
    np.testing.assert_allclose(batch.state.means[0], single.state.means[0], rtol=1e-8, atol=1e-12)


def test_racing_keeps_the_attempts_with_the_best_log_likelihood_and_changes_nothing_else():
    p, q = _mixed_data(3)
    model = AffordanceMixture(1, 2, n_init=8, max_iter=12, random_state=5)
    seeds = np.random.SeedSequence(5).spawn(8)
    full = model._fit_attempts(p, q, seeds)
    raced = model._fit_attempts(p, q, seeds, race=(4, 3))
    keep = np.sort(np.argsort(-full.log_likelihood_history[:, 3])[:3])
    assert raced.ell.shape == (3,) and raced.ell_history.shape == (3, 12)
    np.testing.assert_allclose(raced.state.means, full.state.means[keep], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(raced.state.kappas, full.state.kappas[keep], rtol=1e-8)
    np.testing.assert_allclose(raced.ell, full.ell[keep], rtol=1e-10)
    np.testing.assert_allclose(raced.log_likelihood_history, full.log_likelihood_history[keep], rtol=1e-10)
    # The kept ones are the leaders at the race, not simply the first three.
    assert not np.array_equal(keep, np.arange(3))


@pytest.mark.parametrize("race", [(0, 3), (4, 0), (4, 9), (4.0, 3), "fast", (1, 2, 3), (True, 2)])
def test_bad_race_is_refused_naming_it(race):
    p, q = _mixed_data(3)
    with pytest.raises(ValueError, match="race must be"):
        AffordanceMixture(1, 1, n_init=8, max_iter=3).fit(p, q, race=race)
