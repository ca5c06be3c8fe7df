"""The closed-form 3x3 precision and log-determinant against LAPACK."""

import numpy as np
import pytest

from graspaff.position import precision_and_log_det


def test_precision_and_log_det_match_numpy_on_random_spd_batches():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(60, 5, 3, 3))
    # Scales from 1 mm^2 to 1 m^2 and condition numbers up to ~1e6, as EM covariances have.
    scale = 10.0 ** rng.uniform(-6, 0, size=(60, 5, 1, 1))
    cov = scale * (a @ np.swapaxes(a, -1, -2) + 1e-6 * np.eye(3))
    prec, log_det = precision_and_log_det(cov)
    sign, ref_log_det = np.linalg.slogdet(cov)
    assert np.all(sign > 0)
    np.testing.assert_allclose(log_det, ref_log_det, rtol=1e-10, atol=1e-9)
    ref_prec = np.linalg.inv(cov)
    err = np.abs(prec - ref_prec).max(axis=(-1, -2)) / np.abs(ref_prec).max(axis=(-1, -2))
    assert err.max() < 1e-7
    np.testing.assert_allclose(prec @ cov, np.broadcast_to(np.eye(3), cov.shape), atol=1e-6)


def test_precision_and_log_det_rejects_a_non_positive_definite_matrix():
    cov = np.stack([np.eye(3), np.diag([1.0, 1.0, -1.0])])
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        precision_and_log_det(cov)


@pytest.mark.parametrize("threads", [1, 2])
def test_moment_basis_maps_are_exact_whatever_the_blas_thread_count(threads):
    # The maps are cached for the process: if their last bits followed the BLAS thread count of
    # the first fit, every later fit in the process would depend on what ran before it.
    from threadpoolctl import threadpool_limits

    from graspaff.position import _basis_maps

    _basis_maps.cache_clear()
    try:
        with threadpool_limits(limits=threads):
            to_moments, qq_from_z, offset_free = _basis_maps()
    finally:
        _basis_maps.cache_clear()
    assert np.array_equal(to_moments, np.round(to_moments))
    assert np.array_equal(offset_free, np.round(offset_free))
    assert np.array_equal(4.0 * qq_from_z, np.round(4.0 * qq_from_z))


def test_offset_free_basis_gives_the_quadratic_forms_and_moments_of_the_full_one():
    """With offset zero, a component's log-density and the moments an M-step reads are the
    same in the 19-column offset-free basis as in the 71-column one."""
    from graspaff.position import (
        N_OFFSET_FREE_FEATURES,
        gaussian_quadratic,
        moment_features,
        moment_map,
        precision_and_log_det,
        qq_from_z,
    )
    from graspaff.rotations import random_quaternions

    rng = np.random.default_rng(3)
    q = random_quaternions(200, rng)
    y = rng.normal(size=(200, 3))
    a = rng.normal(size=(5, 3, 3))
    prec, log_det = precision_and_log_det(a @ np.swapaxes(a, -1, -2) + 0.1 * np.eye(3))
    G = gaussian_quadratic(rng.normal(size=(5, 3)), prec, log_det, np.zeros((5, 3)))
    # Orientation term k q^T P q is linear in (vec R, 1): it sits in the R-1 entries.
    lin = rng.uniform(1, 100, size=(5, 1)) * (rng.normal(size=(5, 16)) @ qq_from_z().reshape(16, 13))
    G[..., :, 12] += 0.5 * lin
    G[..., 12, :] += 0.5 * lin
    full, free = moment_features(y, q), moment_features(y, q, offset_free=True)
    assert free.shape == (200, N_OFFSET_FREE_FEATURES)
    vec_g = G.reshape(5, 169)
    np.testing.assert_allclose(free @ (moment_map(True) @ vec_g.T), full @ (moment_map() @ vec_g.T), rtol=1e-12, atol=1e-10)
    w = rng.uniform(size=200)
    s_full, s_free = (w @ full @ moment_map()).reshape(13, 13), (w @ free @ moment_map(True)).reshape(13, 13)
    used = np.ones((13, 13), bool)
    used[:9, :12] = used[:12, :9] = False
    used[:9, 12] = used[12, :9] = True
    np.testing.assert_allclose(s_free[used], s_full[used], rtol=1e-12, atol=1e-12)
    assert not s_free[~used].any()
