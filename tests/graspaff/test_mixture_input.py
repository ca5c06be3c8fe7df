"""AffordanceMixture rejects bad input with a ValueError naming the argument."""

from __future__ import annotations

import numpy as np
import pytest

from graspaff import AffordanceMixture, two_rings


@pytest.fixture(scope="module")
def data():
    d = two_rings(20, random_state=0)
    return d.obj_p_hand, d.obj_q_hand


def _fit(p, q, **kw):
    return AffordanceMixture(n_init=2, max_iter=2, **kw).fit(p, q)


def _with(a, index, value):
    a = np.array(a, dtype=float)
    a[index] = value
    return a


CASES = [
    # (name, function of (p, q), expected substring)
    ("positions shape", lambda p, q: _fit(p[:, :2], q), "obj_p_hand"),
    ("quaternion shape", lambda p, q: _fit(p, q[:, :3]), "obj_q_hand"),
    ("lengths", lambda p, q: _fit(p[:-1], q), "same length"),
    ("nan position", lambda p, q: _fit(_with(p, (3, 1), np.nan), q), "obj_p_hand"),
    ("inf quaternion", lambda p, q: _fit(p, _with(q, (2, 0), np.inf)), "obj_q_hand"),
    ("zero quaternion", lambda p, q: _fit(p, _with(q, 4, 0.0)), "obj_q_hand"),
    ("far from unit", lambda p, q: _fit(p, _with(q, 5, q[5] * 1.01)), "obj_q_hand"),
    ("too few samples", lambda p, q: AffordanceMixture(30, 20).fit(p, q), "fewer than"),
    ("offset mode", lambda p, q: _fit(p, q, offset="sometimes"), "offset"),
    ("update order", lambda p, q: _fit(p, q, update="serial"), "update"),
    ("fixed offset", lambda p, q: _fit(p, q, fixed_offset=[0.0, 0.1]), "fixed_offset"),
    ("fixed offset nan", lambda p, q: _fit(p, q, fixed_offset=[0.0, np.nan, 0.0]), "fixed_offset"),
    ("negative count", lambda p, q: _fit(p, q, n_watson=-1), "n_watson"),
    ("no components", lambda p, q: _fit(p, q, n_watson=0, n_girdle=0), r"n_watson \+ n_girdle"),
    ("n_init", lambda p, q: AffordanceMixture(n_init=0).fit(p, q), "n_init"),
    ("max_iter", lambda p, q: AffordanceMixture(max_iter=-1).fit(p, q), "max_iter"),
    ("reg_covar", lambda p, q: _fit(p, q, reg_covar=-1.0), "reg_covar"),
    ("tol", lambda p, q: _fit(p, q, tol=float("nan")), "tol"),
    ("weights_init", lambda p, q: _fit(p, q, weights_init=[0.2, 0.2]), "weights_init"),
    ("means_init", lambda p, q: _fit(p, q, means_init=np.zeros((3, 3))), "means_init"),
    ("random_state", lambda p, q: _fit(p, q, random_state="seed"), "random_state"),
    ("validation pair", lambda p, q: AffordanceMixture(n_init=1).fit(p, q, validation=p), "validation"),
    ("validation shape", lambda p, q: AffordanceMixture(n_init=1).fit(p, q, validation=(p, q[:, :2])), "validation: obj_q_hand"),
]


@pytest.mark.parametrize("name,call,match", CASES, ids=[c[0] for c in CASES])
def test_bad_input_names_argument(data, name, call, match):
    with pytest.raises(ValueError, match=match):
        call(*data)


def test_nearly_unit_quaternions_are_normalised(data):
    p, q = data
    a = AffordanceMixture(n_init=2, max_iter=3, random_state=0).fit(p, q)
    b = AffordanceMixture(n_init=2, max_iter=3, random_state=0).fit(p, q * (1 + 5e-4))
    np.testing.assert_allclose(a.means_, b.means_, rtol=1e-9, atol=1e-12)


def test_unfitted_and_bad_calls(data):
    p, q = data
    with pytest.raises(ValueError, match="not fitted"):
        AffordanceMixture().score_samples(p, q)
    model = _fit(p, q, random_state=0)
    with pytest.raises(ValueError, match="obj_q_hand"):
        model.predict(p, q[:, ::2])
    with pytest.raises(ValueError, match="n must be"):
        model.sample(-3)
    with pytest.raises(ValueError, match="parameter"):
        model.set_params(colour="red")
    with pytest.raises(ValueError, match="not a graspaff.AffordanceMixture model"):
        AffordanceMixture.from_dict({"format": "other"})
