"""The floor: random postures, whose success in the grasp test every learned model must beat.

A model that has learned nothing about where to grasp should do no better than hands put
anywhere near the object: orientation uniform on SO(3) (Haar), position uniform in the
object's bounding box (of its collision geometry, in the object frame) grown by ``margin``
(10 cm) on every side. Used by ``scripts/random_floor.py`` and by the experiment's per-object
bounds (the floor beside the teacher's ceiling).
"""

from __future__ import annotations

import numpy as np

from graspaff.rotations import random_quaternions
from sim.objects import get_object

MARGIN = 0.10


def geom_aabb(model, data, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact axis-aligned bounding box (lo, hi) of one geom in the world frame."""
    import mujoco

    pos, rot = data.geom_xpos[geom], data.geom_xmat[geom].reshape(3, 3)
    size, kind = model.geom_size[geom], model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start, n = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        pts = model.mesh_vert[start : start + n] @ rot.T + pos
        return pts.min(axis=0), pts.max(axis=0)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        half = np.abs(rot) @ size
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        axis = rot[:, 2]
        half = np.abs(axis) * size[1] + size[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, None))
    elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        half = np.abs(rot[:, 2]) * size[1] + size[0]
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        half = np.full(3, size[0])
    else:
        raise ValueError(f"geom: bounding box of geom type {int(kind)} is not implemented")
    return pos - half, pos + half


def object_aabb(object_name: str) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo, hi) of an object's collision geoms in its object frame (metres);
    ``object_name`` is a built-in object's name or an imported object's folder."""
    import mujoco

    from sim.scene import object_model_path

    model = mujoco.MjModel.from_xml_path(str(object_model_path(get_object(object_name))))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geoms = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    boxes = [geom_aabb(model, data, g) for g in geoms]
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def sample_postures(object_name: str, n: int, rng: np.random.Generator, margin: float = MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random postures (obj_p_hand (n,3), obj_q_hand (n,4)) around ``object_name`` (a name
    or an imported object's folder)."""
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if not np.isfinite(margin) or margin < 0:
        raise ValueError(f"margin must be a finite non-negative length, got {margin!r}")
    lo, hi = object_aabb(object_name)
    obj_p_hand = rng.uniform(lo - margin, hi + margin, size=(int(n), 3))
    obj_q_hand = random_quaternions(int(n), rng)
    return obj_p_hand, obj_q_hand
