"""The fixed-best offset (docs/spec.md §4) on synthetic girdles with known offsets."""

import numpy as np
import pytest

from graspaff.offsets import best_fixed_offset, reference_spread
from graspaff.rotations import matrix_to_quat, quat_multiply, quat_to_matrix
from graspaff.synthetic import two_rings

#: A hand-frame change: rotation by +90 degrees about hand z (hand x -> old hand y).
_Q = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _two_axes(seed):
    """Two girdle grasp types of one handle, about different hand axes, with known offsets.

    Type 0 (two_rings as generated): hand y along the handle, true offset ``s0``. Type 1: the
    same kind of ring re-expressed in a hand frame turned by ``_Q`` (``R' = R Q``,
    ``s' = Q^T s``), so that hand *x* lies along the handle, true offset ``s1``. Each type fixes
    the two components of one offset orthogonal to its own axis, so exactly one offset,
    ``(s0_x, s1_y, z)``, puts every reference point of both types on its type's mean.
    """
    s0 = np.array([0.04, 0.0, 0.03])
    s1 = np.array([0.02, 0.06, 0.03])
    # the inner ring of each generated set (its outer one has another offset)
    a = two_rings(300, wrap_offset=tuple(s0), random_state=seed)
    b = two_rings(300, wrap_offset=tuple(_Q @ s1), random_state=seed + 1)
    pa, qa = a.obj_p_hand[a.labels == 0], a.obj_q_hand[a.labels == 0]
    pb, qb = b.obj_p_hand[b.labels == 0], b.obj_q_hand[b.labels == 0]
    qb_turned = quat_multiply(qb, matrix_to_quat(_Q))
    # the re-expressed type-1 postures carry the offset s1: their reference points are b's
    assert np.allclose(quat_to_matrix(qb_turned) @ s1, quat_to_matrix(qb) @ (_Q @ s1), atol=1e-12)
    labels = np.repeat([0, 1], [len(pa), len(pb)])
    return np.vstack([pa, pb]), np.vstack([qa, qb_turned]), labels, s0, s1


def test_recovers_the_one_offset_that_fits_both_types():
    p, q, labels, s0, s1 = _two_axes(seed=5)
    calibrated = (s0 + s1) / 2  # the mean of the types' offsets, as the calibration session
    s = best_fixed_offset(p, q, labels, calibrated)
    assert s == pytest.approx([s0[0], s1[1], 0.03], abs=1e-3)
    best = reference_spread(p, q, labels, s)
    mean = reference_spread(p, q, labels, calibrated)
    # reference noise (2 mm per axis) plus tracker noise: about 3.6 mm RMS about the mean
    assert np.all(best < 0.005)
    # the calibrated mean is 1 cm (type 0) and 3 cm (type 1) off in the directions each type
    # turns: its reference points lie on circles of those radii, blurred by the same noise
    assert mean == pytest.approx(np.sqrt(np.array([0.01, 0.03]) ** 2 + best**2), abs=1e-3)
    assert np.all(mean > 2.5 * best)
    # it is the minimum: any nearby offset spreads the reference points more
    rng = np.random.default_rng(0)
    total = np.sum(np.bincount(labels) * best**2)
    for d in rng.normal(size=(20, 3)):
        other = reference_spread(p, q, labels, s + 0.002 * d / np.linalg.norm(d))
        assert np.sum(np.bincount(labels) * other**2) > total


def test_a_shared_axis_keeps_the_start_there():
    # both rings of two_rings turn about hand y: that component stays at the start; the other
    # two are the ring offsets' sample-weighted mean (one wrap, one fingertip ring, equal counts)
    data = two_rings(400, offset_gap=0.05, random_state=2)
    start = np.array([0.01, 0.123, 0.02])
    s = best_fixed_offset(data.obj_p_hand, data.obj_q_hand, data.labels, start)
    assert s[1] == pytest.approx(start[1], abs=1e-6)
    assert s[[0, 2]] == pytest.approx(data.hand_s.mean(axis=0)[[0, 2]], abs=1e-3)
    # with one type only, it is that type's offset
    one = data.labels == 1
    s = best_fixed_offset(data.obj_p_hand[one], data.obj_q_hand[one], data.labels[one], start)
    assert s[[0, 2]] == pytest.approx(data.hand_s[1][[0, 2]], abs=1e-3)


def test_does_not_depend_on_label_values_or_order():
    p, q, labels, s0, s1 = _two_axes(seed=9)
    start = (s0 + s1) / 2
    s = best_fixed_offset(p, q, labels, start)
    perm = np.random.default_rng(1).permutation(labels.size)
    assert best_fixed_offset(p[perm], q[perm], 7 * labels[perm] + 3, start) == pytest.approx(s, abs=1e-12)


def test_bad_input_names_the_argument():
    data = two_rings(10, random_state=0)
    p, q, lab = data.obj_p_hand, data.obj_q_hand, data.labels
    with pytest.raises(ValueError, match="labels"):
        best_fixed_offset(p, q, lab[:-1], np.zeros(3))
    with pytest.raises(ValueError, match="labels"):
        best_fixed_offset(p, q, lab + 0.5, np.zeros(3))
    with pytest.raises(ValueError, match="obj_q_hand"):
        best_fixed_offset(p, q[:-1], lab, np.zeros(3))
    with pytest.raises(ValueError, match="hand_s_start"):
        best_fixed_offset(p, q, lab, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="hand_s_start"):
        best_fixed_offset(p, q, lab, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="hand_s"):
        reference_spread(p, q, lab, [0.0, 0.0])
