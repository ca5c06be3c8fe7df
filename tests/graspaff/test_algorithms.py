"""graspaff.algorithms: the three offset algorithms and their offset errors."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspaff.algorithms import (
    ALGORITHMS,
    algorithm_offset,
    check_algorithm,
    offset_errors,
    offset_mode,
    type_offsets,
)
from graspaff.offsets import best_fixed_offset, offset_widening
from graspaff.synthetic import two_rings


def test_names_and_modes():
    assert ALGORITHMS == ("learned", "fixed", "fixed-best")
    assert [offset_mode(a) for a in ALGORITHMS] == ["learned", "fixed", "fixed"]
    with pytest.raises(ValueError, match="algorithm: unknown 'fixed_best'"):
        check_algorithm("fixed_best")


def test_fixed_best_is_the_best_single_offset_on_the_draw_and_the_others_keep_the_calibrated_one():
    data = two_rings(n_per_ring=80, random_state=3)
    calibrated = np.array([0.0, 0.0, 0.045])
    args = (data.obj_p_hand, data.obj_q_hand, data.labels)
    for alg in ("learned", "fixed"):
        np.testing.assert_array_equal(algorithm_offset(alg, calibrated, *args), calibrated)
    best = algorithm_offset("fixed-best", calibrated, *args)
    np.testing.assert_array_equal(best, best_fixed_offset(*args, calibrated))
    assert not np.allclose(best, calibrated)


def test_type_offsets_are_the_per_type_means():
    s = np.array([[0, 0, 1], [0, 0, 3], [1, 0, 0.0]])
    np.testing.assert_allclose(type_offsets(s, [0, 0, 1], 3)[:2], [[0, 0, 2], [1, 0, 0]])
    assert np.isnan(type_offsets(s, [0, 0, 1], 3)[2]).all()  # a type with no sample
    with pytest.raises(ValueError, match="labels"):
        type_offsets(s, [0, 1], 2)


def test_offset_errors_use_the_true_positive_component_or_the_one_fixed_offset():
    # a full girdle about the hand's y axis: an error along y widens nothing, one across it all
    q = Rotation.from_rotvec(np.outer(np.linspace(0, 2 * np.pi, 360, endpoint=False), [0, 1, 0])).as_quat(
        scalar_first=True)
    q = np.concatenate([q, q])
    labels = np.repeat([0, 1], 360)
    truth = np.array([[0.0, 0.0, 0.03], [0.0, 0.0, 0.06]])
    learned = np.array([[0.0, 0.05, 0.058], [0.004, 0.0, 0.03], [0.1, 0.0, 0.0]])
    errs = offset_errors("learned", learned, {0: 1, 1: 0}, truth, q, labels)
    assert errs == pytest.approx([0.004, 0.002], abs=1e-12)
    assert offset_errors("learned", learned, {1: 0}, truth, q, labels)[0] is None  # no true positive for type 0
    fixed = np.tile([0.0, 0.2, 0.045], (3, 1))
    for alg in ("fixed", "fixed-best"):
        assert offset_errors(alg, fixed, {}, truth, q, labels) == pytest.approx([0.015, 0.015], abs=1e-12)


def test_offset_widening_is_the_scatter_the_error_adds_to_the_reference_points():
    rng = np.random.default_rng(4)
    q = Rotation.random(300, random_state=5).as_quat(scalar_first=True)
    labels = rng.integers(0, 2, 300)
    s, t = rng.normal(size=(2, 3)) * 0.02, rng.normal(size=(2, 3)) * 0.02
    R = Rotation.from_quat(q, scalar_first=True).as_matrix()
    for k in range(2):  # by definition: the spread of R_i (s - t) about its mean
        moved = R[labels == k] @ (s[k] - t[k])
        expected = np.sqrt(np.mean(np.sum((moved - moved.mean(axis=0)) ** 2, axis=1)))
        assert offset_widening(q, labels, s, t)[k] == pytest.approx(expected, rel=1e-12)
    assert np.isnan(offset_widening(q, labels, np.full((2, 3), np.nan), t)).all()
    with pytest.raises(ValueError, match="labels"):
        offset_widening(q, labels[:-1], s, t)
