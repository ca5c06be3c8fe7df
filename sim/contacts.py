"""The hand's contacts with the object: which parts touch, how hard, where, and the grasp class.

Every function here reads the contacts of an ``MjData``'s current state (after ``mj_collision``,
which ``mj_forward`` runs); those that read forces need ``mj_forward``.
"""

from __future__ import annotations

from collections.abc import Collection

import mujoco
import numpy as np

from sim.grasp_protocol import GRIP_MIN_SPREAD
from sim.hand_contract import DEFAULT_HAND, HandSpec, get_hand
from sim.scene import GRIP_SENSOR_CONTACTS, Scene


def contact_class(contact_set: Collection[str], hand: HandSpec | str = DEFAULT_HAND) -> str:
    """Grasp class of a set of touching parts of ``hand`` (``HandSpec.contact_parts``; default
    the human-like hand).

    ``"pinch"``: the thumb (a body of ``thumb_parts``) and at least one fingertip (a finger's
    last segment) touch, the palm (``palm_parts``) does not; ``"wrap"``: the palm, at least one
    finger segment and the thumb touch; ``"other"`` otherwise. The human-like hand's thumb
    metacarpal lies in the thenar eminence of the palm, so its ``palm_parts`` name it too.
    """
    spec = get_hand(hand)
    parts = set(contact_set)
    unknown = parts - set(spec.contact_parts)
    if unknown:
        raise ValueError(f"contact_set: not parts of hand {spec.name!r}: {sorted(unknown)}")
    palm = bool(parts & set(spec.palm_parts))
    thumb = bool(parts & set(spec.thumb_parts))
    tips = bool(parts & set(spec.fingertips))
    fingers = bool(parts & set(spec.finger_parts))
    if thumb and tips and not palm:
        return "pinch"
    if palm and fingers and thumb:
        return "wrap"
    return "other"


def hand_object_contacts(scene: Scene, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """(contact indices, hand geom of each) of the hand–object contacts in ``data``."""
    ncon = data.ncon
    g1 = data.contact.geom1[:ncon]
    g2 = data.contact.geom2[:ncon]
    hand1 = scene.hand_geom_mask[g1] & scene.obj_geom_mask[g2]
    hand2 = scene.hand_geom_mask[g2] & scene.obj_geom_mask[g1]
    sel = np.flatnonzero(hand1 | hand2)
    return sel, np.where(hand1, g1, g2)[sel]


def touching_parts(scene: Scene, data: mujoco.MjData) -> tuple[str, ...]:
    """Names (without the hand's attachment prefix) of the hand bodies touching the object in
    ``data``, sorted."""
    _, geoms = hand_object_contacts(scene, data)
    bodies = np.unique(scene.model.geom_bodyid[geoms])
    names = (mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies)
    return tuple(sorted(name.rsplit("/", 1)[-1] for name in names))


def normal_force(scene: Scene, data: mujoco.MjData) -> float:
    """Total normal force (N) of the hand–object contacts in ``data``."""
    sel, _ = hand_object_contacts(scene, data)
    force = np.zeros(6)
    total = 0.0
    for c in sel:
        mujoco.mj_contactForce(scene.model, data, int(c), force)
        total += force[0]
    return float(total)


def grip_forces(scene: Scene, sensordata: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total normal force (N) of the hand on the object at every step of a rollout, from its
    ``sensordata`` (..., nsensordata): the ``grip`` sensor's contacts summed (:func:`normal_force`
    of each step's state).

    Returns (forces (...), and where a step had more contacts than the sensor reports, so that its
    force misses the weakest of them).
    """
    rows = sensordata[..., scene.grip_sensor_adr : scene.grip_sensor_adr + 4 * GRIP_SENSOR_CONTACTS]
    rows = rows.reshape(*rows.shape[:-1], GRIP_SENSOR_CONTACTS, 4)
    return rows[..., 1].sum(axis=-1), rows[..., 0, 0] > GRIP_SENSOR_CONTACTS


def grasp_lever_ratio(scene: Scene, data: mujoco.MjData) -> float:
    """How far the grasp in ``data`` holds the object from its centre of mass, in units of the
    grasp's own spread: ``|COM - c| / max(r, GRIP_MIN_SPREAD)`` with ``c`` the centroid of the
    hand–object contact points and ``r`` their RMS distance from it.

    A push ``F`` at the centre of mass loads the grasp with ``F`` and a moment ``F |COM - c|``,
    which contacts ``r`` apart resist with friction forces ~ ``moment / r``: the grip a person
    sets grows with this ratio (0 without contacts).
    """
    sel, _ = hand_object_contacts(scene, data)
    if sel.size == 0:
        return 0.0
    pts = data.contact.pos[sel]
    centre = pts.mean(axis=0)
    spread = max(float(np.sqrt(((pts - centre) ** 2).sum(axis=1).mean())), GRIP_MIN_SPREAD)
    com = data.subtree_com[scene.obj_body_id]
    return float(np.linalg.norm(com - centre)) / spread
