"""Placing the open hand at a posture: penetration, contacts, palm clearance, backing off.

Step 1 of the grasp test (:mod:`sim.grasp_test`) and the teacher's resting of a hand on the
object (:func:`sim.teacher.grasps.rest_on_object`) both start here: the object at rest at the
world origin, the hand at the posture with its fingers at the ``open`` synergy.
:func:`placement_report` gives the deepest hand–object penetration and the hand bodies in
contact, :func:`palm_clearance_in` how far the object lies over the palm (what ``"auto"``
chooses its synergy from), and :func:`back_off` / :func:`approach` move a penetrating hand back
along its −z until it is clear. :func:`palm_clearance`, :func:`placement_penetration` and
:func:`back_off` take an object's name and postures; the others a compiled scene.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from graspaff.rotations import as_positions, as_unit_quaternions, quat_rotate
from sim.contacts import hand_object_contacts
from sim.controls import hold_control, initial_states, set_state
from sim.grasp_protocol import APPROACH_MAX, APPROACH_STEP, GraspProtocol
from sim.hand import synergy_vector
from sim.hand_contract import DEFAULT_HAND, OPEN, HandSpec
from sim.objects import get_object
from sim.scene import Scene, load_scene


def check_postures(obj_p_hand: ArrayLike, obj_q_hand: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Validated postures: positions (N, 3) and unit quaternions (N, 4) of the same length.

    Raises
    ------
    ValueError
        Bad shapes, non-finite or non-unit rows (the message names the argument and the
        offending rows), or different lengths.
    """
    obj_p_hand = as_positions(obj_p_hand, "obj_p_hand")
    obj_q_hand = as_unit_quaternions(obj_q_hand, "obj_q_hand")
    if obj_p_hand.shape[0] != obj_q_hand.shape[0]:
        raise ValueError(
            f"obj_p_hand and obj_q_hand must have the same length, got {obj_p_hand.shape[0]} and {obj_q_hand.shape[0]}"
        )
    return obj_p_hand, obj_q_hand


def placement_report(
    scene: Scene, data: mujoco.MjData, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray
) -> tuple[float, int]:
    """(deepest hand–object penetration in m, hand bodies touching the object) of one posture at
    placement, fingers open; leaves ``data`` at that placement, its poses and contacts computed
    (``mj_kinematics`` and ``mj_collision``, not forces)."""
    open_hand = synergy_vector(OPEN, scene.hand_actuators, scene.hand)
    state = initial_states(scene, obj_p_hand[None], obj_q_hand[None], data)[0]
    set_state(scene, data, state, hold_control(scene, open_hand, 0.0, obj_p_hand, obj_q_hand, "drop"), dynamics=False)
    sel, geoms = hand_object_contacts(scene, data)
    if sel.size == 0:
        return 0.0, 0
    depth = float(max(0.0, -data.contact.dist[sel].min()))
    return depth, int(np.unique(scene.model.geom_bodyid[geoms]).size)


def palm_clearance_in(scene: Scene, data: mujoco.MjData) -> float:
    """Shortest distance (m) from the palm's skin to the object along the palm normal, over a
    grid of ``palm_rays`` x ``palm_rays`` points inset ``palm_ray_inset`` (along, across) from
    the palm's edges (the scene's :class:`~sim.hand_contract.HandSpec`), in ``data`` (its geom
    poses computed, e.g. by :func:`placement_report`); ``inf`` when no ray meets the object.

    The human-like hand's grid (5 x 5: 2 cm apart along the palm, 1.25 cm across) stays 5 mm
    inside the palm's wrist and finger ends and 15 mm inside its sides: a ray at a side edge
    meets what a pinch passes beside (the hammer's head, 1-6 mm from the palm's corner in 8-15 %
    of the hammer's pinches), while a wrapped handle or a plate lies across the middle of the
    palm.

    A ray that meets a hand segment first is blocked (the open hand holds nothing over the
    palm, so that only happens in hand poses the test does not start from).
    """
    model = scene.model
    g = scene.palm_geom
    half = model.geom_size[g]
    frame = data.geom_xmat[g].reshape(3, 3)
    normal = frame[:, 2].copy()
    body = int(model.geom_bodyid[g])
    hit = np.zeros(1, dtype=np.int32)
    best = np.inf
    along, across = scene.hand.palm_ray_inset
    rays = scene.hand.palm_rays
    for x in np.linspace(-half[0] + along, half[0] - along, rays):
        for y in np.linspace(-half[1] + across, half[1] - across, rays):
            start = data.geom_xpos[g] + frame @ np.array([x, y, half[2]])
            dist = mujoco.mj_ray(model, data, start, normal, None, 1, body, hit)
            if dist >= 0.0 and scene.obj_geom_mask[hit[0]]:
                best = min(best, dist)
    return float(best)


def palm_clearance(
    object_name: str, obj_p_hand: ArrayLike, obj_q_hand: ArrayLike, *, hand: HandSpec | str = DEFAULT_HAND
) -> np.ndarray:
    """Palm clearance (m, ``inf`` when nothing lies over the palm) of each posture at
    placement, fingers open: what ``"auto"`` chooses its synergy from
    (:func:`sim.hand.auto_synergy`). ``hand``: :func:`sim.hand_contract.get_hand`."""
    scene, data, p, q = _placement_inputs(object_name, obj_p_hand, obj_q_hand, hand)
    clearance = np.empty(p.shape[0])
    for k in range(p.shape[0]):
        placement_report(scene, data, p[k], q[k])
        clearance[k] = palm_clearance_in(scene, data)
    return clearance


def placement_penetration(
    object_name: str, obj_p_hand: ArrayLike, obj_q_hand: ArrayLike, *, hand: HandSpec | str = DEFAULT_HAND
) -> np.ndarray:
    """Deepest hand–object penetration (m, 0 when clear) of each posture at placement, with the
    fingers at the ``open`` synergy: step 1 of the test without running it. ``hand``:
    :func:`sim.hand_contract.get_hand`."""
    scene, data, p, q = _placement_inputs(object_name, obj_p_hand, obj_q_hand, hand)
    return np.array([placement_report(scene, data, p[k], q[k])[0] for k in range(p.shape[0])])


def back_off(
    object_name: str,
    obj_p_hand: ArrayLike,
    obj_q_hand: ArrayLike,
    *,
    step: float = APPROACH_STEP,
    max_offset: float = APPROACH_MAX,
    hand: HandSpec | str = DEFAULT_HAND,
) -> tuple[np.ndarray, np.ndarray]:
    """Each posture moved back along the hand's −z in ``step`` increments until the open hand
    does not penetrate the object (at most ``max_offset``): the approach of step 1 as a function.
    ``hand``: :func:`sim.hand_contract.get_hand`.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The placed ``obj_p_hand`` (N, 3) and the back-off distance of each posture (N,), m;
        postures that start clear are returned unchanged with distance 0.
    """
    scene, data, p, q = _placement_inputs(object_name, obj_p_hand, obj_q_hand, hand)
    placed, offsets = p.copy(), np.zeros(p.shape[0])
    for k in range(p.shape[0]):
        if placement_report(scene, data, p[k], q[k])[0] > 0.0:
            placed[k], offsets[k], _ = _clear(scene, data, p[k], q[k], step, max_offset)
    return placed, offsets


def approach(
    scene: Scene, data: mujoco.MjData, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, grasp_protocol: GraspProtocol
) -> tuple[np.ndarray, float, float]:
    """Back the hand of one posture off along its −z until it does not penetrate the object, in
    steps of ``grasp_protocol.approach_step``.

    Returns (placed ``obj_p_hand``, back-off distance in m, remaining penetration in m: 0 when
    cleared within ``grasp_protocol.approach_max``).
    """
    return _clear(scene, data, obj_p_hand, obj_q_hand, grasp_protocol.approach_step, grasp_protocol.approach_max)


def _placement_inputs(
    object_name: str, obj_p_hand: ArrayLike, obj_q_hand: ArrayLike, hand: HandSpec | str
) -> tuple[Scene, mujoco.MjData, np.ndarray, np.ndarray]:
    get_object(object_name)  # an unknown object is refused here, naming the known ones
    scene = load_scene(object_name, hand)
    return (scene, mujoco.MjData(scene.model), *check_postures(obj_p_hand, obj_q_hand))


def _clear(
    scene: Scene, data: mujoco.MjData, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, step: float, max_offset: float
) -> tuple[np.ndarray, float, float]:
    obj_z_hand = quat_rotate(obj_q_hand, np.array([0.0, 0.0, 1.0]))
    n_steps = int(math.floor(max_offset / step + 1e-9))
    depth = float("inf")
    offset = 0.0
    for k in range(1, n_steps + 1):
        offset = k * step
        depth = placement_report(scene, data, obj_p_hand - offset * obj_z_hand, obj_q_hand)[0]
        if depth == 0.0:
            break
    return obj_p_hand - offset * obj_z_hand, offset, depth
