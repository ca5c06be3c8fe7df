"""graspaff.algorithms: the three offset algorithms and their offset errors."""

import numpy as np
import pytest

from graspaff.algorithms import (
    ALGORITHMS,
    algorithm_offset,
    check_algorithm,
    offset_errors,
    offset_mode,
    type_offsets,
)
from graspaff.offsets import best_fixed_offset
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
    truth = np.array([[0.0, 0.0, 0.03], [0.0, 0.0, 0.06]])
    learned = np.array([[0.0, 0.0, 0.058], [0.0, 0.004, 0.03], [0.1, 0.0, 0.0]])
    errs = offset_errors("learned", learned, {0: 1, 1: 0}, truth)
    assert errs == pytest.approx([0.004, 0.002])
    assert offset_errors("learned", learned, {1: 0}, truth)[0] is None  # no true positive for type 0
    fixed = np.tile([0.0, 0.0, 0.045], (3, 1))
    for alg in ("fixed", "fixed-best"):
        assert offset_errors(alg, fixed, {}, truth) == pytest.approx([0.015, 0.015])
