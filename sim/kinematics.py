"""Where the object is relative to the hand, how far it moved, and how fast a dof can move geometry.

The grasp test judges motion in the hand frame: :func:`hand_pose_of_object` turns rows of a
scene's ``qpos`` into the object's pose in the hand frame, :func:`motion_from` measures a
pose's displacement and rotation from a reference pose, and :func:`dof_lever_arms` gives the
factors that turn joint velocities into bounds on point speeds (the divergence check of
:func:`sim.grading.unstable_trajectories`).

The quaternion arithmetic is :func:`graspaff.rotations.hamilton_product` and
:func:`graspaff.rotations.quat_rotate` on raw states, not SciPy's product: a diverged trial's
NaN must pass through to be graded ``unstable``, and the verdicts rest on those formulas'
exact rounding.
"""

from __future__ import annotations

import mujoco
import numpy as np

from graspaff.rotations import hamilton_product, quat_conjugate, quat_rotate
from sim.scene import Scene


def hand_pose_of_object(scene: Scene, qpos: np.ndarray) -> np.ndarray:
    """Object frame in the hand frame, ``(..., 7)`` = ``hand_p_obj`` (3) and ``hand_q_obj`` (4,
    scalar first), from ``qpos`` rows ``(..., nq)`` of the scene."""
    a, o = scene.hand_qpos_adr, scene.obj_qpos_adr
    world_q_hand = qpos[..., a + 3 : a + 7]
    hand_q_world = quat_conjugate(world_q_hand)
    hand_p_obj = quat_rotate(hand_q_world, qpos[..., o : o + 3] - qpos[..., a : a + 3])
    return np.concatenate([hand_p_obj, hamilton_product(hand_q_world, qpos[..., o + 3 : o + 7])], axis=-1)


def motion_from(scene: Scene, reference: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centre-of-mass displacement in m, rotation in rad) of object poses in the hand frame
    ``pose`` (..., 7) relative to ``reference`` (7,) or one per pose (broadcasting) (as
    :func:`hand_pose_of_object` gives them).

    The rotation is ``2 atan2(|v|, |w|)`` of the relative quaternion (= ``2 acos|w|``, so ``q``
    and ``-q`` agree, without the loss of precision of ``acos`` near 0).
    """
    hand_p_com = pose[..., :3] + quat_rotate(pose[..., 3:], scene.obj_com)
    hand_p_com0 = reference[..., :3] + quat_rotate(reference[..., 3:], scene.obj_com)
    rel = hamilton_product(quat_conjugate(reference[..., 3:]), pose[..., 3:])
    angle = 2.0 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))
    return np.linalg.norm(hand_p_com - hand_p_com0, axis=-1), angle


def dof_lever_arms(model: mujoco.MjModel) -> np.ndarray:
    """Per dof, the factor that turns its velocity into a bound on a material point's speed (m).

    1 for a translation. For a rotation (hinge, ball, the angular part of a free joint), the
    largest distance from the dof's axis of any corner of the bounding boxes of the geoms that
    the dof moves (its body's subtree), in the model's reference configuration ``qpos0``
    (fingers straight: their farthest reach). ``|qvel[i]| * arm[i]`` is then the speed the
    farthest point of that geometry would have from this dof alone.

    Parameters
    ----------
    model : mujoco.MjModel

    Returns
    -------
    numpy.ndarray, shape (nv,)
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    aabb = model.geom_aabb.reshape(model.ngeom, 2, 3)
    local = aabb[:, None, 0, :] + signs[None] * aabb[:, None, 1, :]  # (ngeom, 8, 3), geom frame
    corners = data.geom_xpos[:, None, :] + np.einsum("gij,gkj->gki", data.geom_xmat.reshape(-1, 3, 3), local)
    # subtree membership of every geom: walk each geom's body up to the world
    in_subtree = np.zeros((model.nbody, model.ngeom), dtype=bool)
    for g in range(model.ngeom):
        b = model.geom_bodyid[g]
        while b > 0:
            in_subtree[b, g] = True
            b = model.body_parentid[b]
    arms = np.ones(model.nv)
    for dof in range(model.nv):
        jnt = model.dof_jntid[dof]
        kind = model.jnt_type[jnt]
        first = model.jnt_dofadr[jnt]
        if kind == mujoco.mjtJoint.mjJNT_SLIDE or (kind == mujoco.mjtJoint.mjJNT_FREE and dof - first < 3):
            continue
        body = model.jnt_bodyid[jnt]
        if kind == mujoco.mjtJoint.mjJNT_HINGE:
            anchor, axis = data.xanchor[jnt], data.xaxis[jnt]
        else:  # free-joint and ball angular velocities are in the body frame, about its origin
            k = dof - first - (3 if kind == mujoco.mjtJoint.mjJNT_FREE else 0)
            anchor, axis = data.xanchor[jnt], data.xmat[body].reshape(3, 3)[:, k]
        pts = corners[in_subtree[body]].reshape(-1, 3) - anchor
        arms[dof] = np.linalg.norm(pts - np.outer(pts @ axis, axis), axis=1).max(initial=0.0)
    return arms
