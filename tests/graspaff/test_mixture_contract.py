"""AffordanceMixture against scikit-learn's estimator contract."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone

from graspaff import AffordanceMixture, NotFittedError, two_rings


@pytest.fixture(scope="module")
def rings():
    return two_rings(n_per_ring=150, random_state=0)


def test_parameters_after_n_girdle_are_keyword_only():
    with pytest.raises(TypeError):
        AffordanceMixture(1, 1, "fixed")


def test_clone_and_params_round_trip():
    model = AffordanceMixture(0, 2, offset="fixed", fixed_offset=[0.0, 0.0, 0.05], n_init=3, max_iter=4,
                              zeta=2.0, random_state=7)
    twin = clone(model)
    assert twin is not model
    assert twin.get_params() == model.get_params()
    twin.set_params(n_init=5, offset="learned")
    assert (twin.n_init, twin.offset) == (5, "learned")
    assert model.get_params()["n_init"] == 3
    with pytest.raises(ValueError, match="unknown parameter 'n_components'"):
        twin.set_params(n_components=3)


def test_clone_of_a_fitted_model_is_unfitted_and_refits_identically(rings):
    model = AffordanceMixture(0, 2, n_init=3, max_iter=5, random_state=1).fit(rings.obj_p_hand, rings.obj_q_hand)
    twin = clone(model)
    assert not hasattr(twin, "weights_")
    twin.fit(rings.obj_p_hand, rings.obj_q_hand)
    assert twin.to_dict() == model.to_dict()


@pytest.mark.parametrize("method", ["score_samples", "predict", "predict_proba"])
def test_not_fitted_error_follows_both_conventions(rings, method):
    model = AffordanceMixture(0, 2)
    for exc in (NotFittedError, ValueError, AttributeError):
        with pytest.raises(exc, match="not fitted"):
            getattr(model, method)(rings.obj_p_hand, rings.obj_q_hand)
    with pytest.raises(NotFittedError):
        model.sample(3)


def test_fitted_frame_attributes(rings):
    p = rings.obj_p_hand
    model = AffordanceMixture(0, 2, n_init=2, max_iter=3, random_state=0).fit(p, rings.obj_q_hand)
    np.testing.assert_allclose(model.center_, p.mean(axis=0))
    assert model.scale_ == pytest.approx(np.sqrt(p.var(axis=0).mean()))
    assert model.converged_ is False  # tol = 0: the schedule's fixed number of steps


def test_converged_reports_a_stop_by_tol(rings):
    p, q = rings.obj_p_hand, rings.obj_q_hand
    stopped = AffordanceMixture(0, 2, n_init=2, max_iter=500, tol=1e-3, random_state=0).fit(p, q)
    assert stopped.converged_ and stopped.n_iter_ < 500
    cut = AffordanceMixture(0, 2, n_init=2, max_iter=2, tol=1e-12, random_state=0).fit(p, q)
    assert not cut.converged_ and cut.n_iter_ == 2
