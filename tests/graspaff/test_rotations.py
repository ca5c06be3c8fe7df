"""Tests of graspaff.rotations against independent formulas written out here."""

import numpy as np
import pytest
from scipy import stats

from graspaff.rotations import (
    as_positions,
    as_rotation_matrices,
    as_unit_quaternions,
    canonicalize,
    check_finite_array,
    geodesic_angle,
    hamilton_product,
    matrix_to_quat,
    quat_conjugate,
    quat_multiply,
    quat_to_matrix,
    random_quaternions,
)


def hamilton(p, q):
    """The Hamilton product written out component by component (``graspaff.rotations.
    hamilton_product``): an implementation independent of scipy's, which ``quat_multiply`` uses."""
    return hamilton_product(np.asarray(p, dtype=float), np.asarray(q, dtype=float))


def matrix_formula(q):
    """Textbook rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def axis_angle(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * a])


# ---------------------------------------------------------------- validation


def test_unit_quaternions_shapes_and_normalisation():
    q = as_unit_quaternions([1.0, 0.0, 0.0, 0.0])
    assert q.shape == (1, 4) and q.dtype == np.float64
    near = np.array([[1.0005, 0.0, 0.0, 0.0], [0.0, 0.0, 0.9996, 0.0]])
    out = as_unit_quaternions(near)
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(out, [[1, 0, 0, 0], [0, 0, 1, 0]], atol=1e-15)
    # Rows already unit are passed through bit for bit (needed for exact round trips).
    unit = random_quaternions(5, 0)
    assert np.array_equal(as_unit_quaternions(unit), unit)
    # The sign is kept.
    assert as_unit_quaternions([-1.0, 0, 0, 0])[0, 0] == -1.0


@pytest.mark.parametrize(
    "bad, fragment",
    [
        (np.zeros(3), "shape"),
        (np.zeros((2, 3)), "shape"),
        (np.zeros((2, 4, 1)), "shape"),
        (np.zeros((0, 4)), "at least one row"),
        ([[1.0, 0, 0, 0], [np.nan, 0, 0, 0], [1, 0, 0, 0], [0, np.inf, 0, 0]], "2 rows (first: 1, 3)"),
        ([[1.0, 0, 0, 0], [0, 0, 0, 0]], "zero norm in 1 row (first: 1)"),
        ([[1.0, 0, 0, 0], [1.01, 0, 0, 0]], "1 row (first: 1)"),
        ("abc", "numeric"),
    ],
)
def test_unit_quaternions_errors_name_argument(bad, fragment):
    with pytest.raises(ValueError) as err:
        as_unit_quaternions(bad, name="obj_q_hand")
    assert "obj_q_hand" in str(err.value)
    assert fragment in str(err.value)


def test_unit_quaternion_tolerance_is_configurable():
    with pytest.raises(ValueError, match="my_q"):
        as_unit_quaternions([1.0 + 2e-6, 0, 0, 0], name="my_q", atol=1e-6)
    assert as_unit_quaternions([1.0 + 2e-6, 0, 0, 0], atol=1e-5)[0, 0] == 1.0


def test_positions_validation():
    p = as_positions([0.1, 0.2, 0.3])
    assert p.shape == (1, 3)
    assert as_positions(np.zeros((7, 3))).shape == (7, 3)
    with pytest.raises(ValueError, match="obj_p_hand .*shape"):
        as_positions(np.zeros((4, 4)))
    many_bad = np.zeros((10, 3))
    many_bad[[2, 4, 5, 6, 7, 8, 9], 1] = np.nan
    with pytest.raises(ValueError, match=r"val_p contains NaN or inf in 7 rows \(first: 2, 4, 5, 6, 7, \.\.\.\)"):
        as_positions(many_bad, name="val_p")


def test_check_finite_array_generic_tail():
    assert check_finite_array(np.eye(3), "R", (3, 3)).shape == (1, 3, 3)
    with pytest.raises(ValueError, match="hand_s"):
        check_finite_array(np.zeros(4), "hand_s", (3,))


def test_rotation_matrix_validation():
    with pytest.raises(ValueError, match="obj_R_hand.*1 row"):
        as_rotation_matrices(np.stack([np.eye(3), 2 * np.eye(3)]))
    with pytest.raises(ValueError, match="obj_R_hand"):
        as_rotation_matrices(-np.eye(3))  # orthogonal but a reflection


# ---------------------------------------------------------------- algebra


def test_multiply_matches_hamilton_and_broadcasts():
    a = random_quaternions(6, 1)
    b = random_quaternions(6, 2)
    np.testing.assert_allclose(quat_multiply(a, b), hamilton(a, b), atol=1e-15)
    # No canonicalisation: the sign follows the operands.
    np.testing.assert_allclose(quat_multiply(-a, b), -hamilton(a, b), atol=1e-15)
    # Broadcasting one against many, and an outer table.
    np.testing.assert_allclose(quat_multiply(a[0], b), hamilton(a[0], b), atol=1e-15)
    table = quat_multiply(a[:, None, :], b[None, :4, :])
    assert table.shape == (6, 4, 4)
    np.testing.assert_allclose(table, hamilton(a[:, None, :], b[None, :4, :]), atol=1e-15)
    # Conjugate is the inverse.
    np.testing.assert_allclose(quat_multiply(a, quat_conjugate(a)), np.tile([1.0, 0, 0, 0], (6, 1)), atol=1e-15)


def test_matrix_conversion_matches_formula_and_composes():
    q = random_quaternions(8, 3)
    R = quat_to_matrix(q)
    assert R.shape == (8, 3, 3)
    for qi, Ri in zip(q, R):
        np.testing.assert_allclose(Ri, matrix_formula(qi), atol=1e-14)
    # R(a ⊗ b) = R(a) R(b)
    a, b = q[:4], q[4:]
    np.testing.assert_allclose(quat_to_matrix(quat_multiply(a, b)), R[:4] @ R[4:], atol=1e-14)
    # q and -q give the same matrix; matrix_to_quat returns the canonical one.
    np.testing.assert_allclose(quat_to_matrix(-q), R, atol=1e-15)
    back = matrix_to_quat(R)
    np.testing.assert_allclose(back, canonicalize(q), atol=1e-14)
    assert np.all(back[:, 0] >= 0)
    # The rotation is active: rotating x by 90 deg about z gives y.
    np.testing.assert_allclose(quat_to_matrix(axis_angle([0, 0, 1], np.pi / 2))[0] @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_canonicalize_rules():
    q = random_quaternions(50, 4)
    c = canonicalize(q)
    assert np.all(c[:, 0] > 0)
    np.testing.assert_array_equal(canonicalize(-q), c)
    np.testing.assert_array_equal(canonicalize(c), c)
    ties = np.array([[0.0, -0.6, 0.8, 0.0], [0.0, 0.0, 0.0, -1.0], [-0.0, 0.0, -1.0, 0.0], [0.0, 0.6, -0.8, 0.0]])
    np.testing.assert_array_equal(
        canonicalize(ties), [[0.0, 0.6, -0.8, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.6, -0.8, 0.0]]
    )
    assert canonicalize([-1.0, 0, 0, 0]).shape == (4,)


def test_geodesic_angle():
    q = random_quaternions(20, 5)
    np.testing.assert_allclose(geodesic_angle(q, -q), 0.0, atol=1e-7)
    angles = np.linspace(0.0, np.pi, 9)
    rotated = np.array([hamilton(q[0], axis_angle([1, 2, 3], t)) for t in angles])
    np.testing.assert_allclose(geodesic_angle(q[0], rotated), angles, atol=1e-12)
    np.testing.assert_allclose(geodesic_angle(rotated, q[0]), angles, atol=1e-12)
    # docs/spec.md's formula, where arccos is well conditioned.
    other = random_quaternions(20, 6)
    np.testing.assert_allclose(
        geodesic_angle(q, other), 2 * np.arccos(np.minimum(1, np.abs(np.sum(q * other, axis=1)))), atol=1e-12
    )
    # Small angles keep full relative precision (arccos would give ~1e-8 absolute noise).
    tiny = hamilton(q[1], axis_angle([0, 1, 0], 1e-10))
    assert abs(geodesic_angle(q[1], tiny) - 1e-10) < 1e-15


def test_random_quaternions_uniform_and_seeded():
    q = random_quaternions(40000, 7)
    assert q.shape == (40000, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    np.testing.assert_array_equal(q, random_quaternions(40000, 7))
    assert not np.array_equal(q[:10], random_quaternions(10, 8))
    assert (q[:, 0] < 0).mean() > 0.45  # both hemispheres: uniform on S^3, not SO(3) canonical
    # For uniform q on S^3 each q_i^2 ~ Beta(1/2, 3/2); second moments are I/4.
    for i in range(4):
        assert stats.kstest(q[:, i] ** 2, stats.beta(0.5, 1.5).cdf).pvalue > 0.001
    np.testing.assert_allclose(q.T @ q / len(q), np.eye(4) / 4, atol=0.01)
    with pytest.raises(ValueError, match="n must"):
        random_quaternions(-1, 0)
    assert random_quaternions(0, 0).shape == (0, 4)
