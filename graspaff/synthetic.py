"""Synthetic ground truth for the affordance model: the two-ring data set.

Two grasp types of a vertical handle (the object's +z axis). In both the hand approaches
horizontally from any angle around the handle, so the hand orientations form a girdle:
``R = Rz(theta) R0`` with ``theta`` uniform. Hand +z (out of the palm) points at the axis,
hand +y (thumb side) along +z of the object, hand +x = y x z. The grasp reference point lies
on the handle axis; the two types differ in the hand-to-reference offset along the hand's z
(``offset_gap``: a fingertip grip holds the hand further out than a palm wrap), so the hand
positions lie on two rings of different radius. Positions and orientations then get
tracker-like noise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

# R0 columns are the hand axes expressed in the object frame at theta = 0.
_R0 = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True)
class TwoRings:
    """A generated two-ring set.

    Attributes
    ----------
    obj_p_hand : (N, 3) hand positions (m).
    obj_q_hand : (N, 4) hand orientations (w, x, y, z).
    labels : (N,) grasp type (0 = wrap, the inner ring; 1 = fingertip, the outer ring).
    hand_s : (2, 3) true hand-frame offsets per type.
    obj_mu : (2, 3) true reference-point means per type (object frame).
    """

    obj_p_hand: np.ndarray
    obj_q_hand: np.ndarray
    labels: np.ndarray
    hand_s: np.ndarray
    obj_mu: np.ndarray


def two_rings(
    n_per_ring: int = 1000,
    *,
    offset_gap: float = 0.05,
    position_noise: float = 0.001,
    orientation_noise_deg: float = 0.2,
    wrap_offset: tuple[float, float, float] = (0.04, 0.0, 0.03),
    heights: tuple[float, float] = (0.10, 0.14),
    reference_spread: float = 0.002,
    random_state: Any = None,
) -> TwoRings:
    """Generate the two-ring set.

    Parameters
    ----------
    n_per_ring : samples per grasp type.
    offset_gap : the fingertip type's offset minus the wrap type's, along hand z (m).
    position_noise : per-axis standard deviation of the position noise (m).
    orientation_noise_deg : per-axis standard deviation of the orientation noise, applied
        as a rotation vector in the hand frame (degrees).
    wrap_offset : hand-frame offset of the wrap type (m).
    heights : heights on the handle axis of the two types' reference-point means (m).
    reference_spread : per-axis standard deviation of the true reference point about its
        mean (m), before the tracker noise.
    random_state : seed or Generator.

    Returns
    -------
    TwoRings
    """
    if not isinstance(n_per_ring, (int, np.integer)) or n_per_ring < 1:
        raise ValueError(f"n_per_ring must be a positive int, got {n_per_ring!r}")
    for name, v in (
        ("offset_gap", offset_gap),
        ("position_noise", position_noise),
        ("orientation_noise_deg", orientation_noise_deg),
        ("reference_spread", reference_spread),
    ):
        if not np.isfinite(v) or v < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    s_wrap = np.asarray(wrap_offset, dtype=float)
    if s_wrap.shape != (3,) or not np.all(np.isfinite(s_wrap)):
        raise ValueError(f"wrap_offset must be a finite 3-vector, got {wrap_offset!r}")
    if np.shape(heights) != (2,) or not np.all(np.isfinite(heights)):
        raise ValueError(f"heights must be two finite numbers, got {heights!r}")
    rng = np.random.default_rng(random_state)
    hand_s = np.stack([s_wrap, s_wrap + np.array([0.0, 0.0, offset_gap])])
    obj_mu = np.array([[0.0, 0.0, heights[0]], [0.0, 0.0, heights[1]]])
    n = 2 * n_per_ring
    labels = np.repeat([0, 1], n_per_ring)
    theta = rng.uniform(0.0, 2.0 * np.pi, size=n)
    rot = Rotation.from_rotvec(theta[:, None] * np.array([0.0, 0.0, 1.0])) * Rotation.from_matrix(
        _R0
    )
    R = rot.as_matrix()
    y = obj_mu[labels] + reference_spread * rng.normal(size=(n, 3))
    p = y - np.einsum("nij,nj->ni", R, hand_s[labels]) + position_noise * rng.normal(size=(n, 3))
    noise = Rotation.from_rotvec(np.deg2rad(orientation_noise_deg) * rng.normal(size=(n, 3)))
    q = (rot * noise).as_quat(scalar_first=True)
    return TwoRings(p, q, labels, hand_s, obj_mu)
