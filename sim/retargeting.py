"""A hand's synergies retargeted from another hand's: the digits' pads put where the other hand puts them.

Both hands share the project's hand frame (docs/spec.md §2; a robot hand's description places
its model in it, docs/hands.md), so a synergy of one hand is a set of places, in that frame,
for the pads of its digits: the centre of each fingertip's and the thumb tip's collision geoms,
and of the segment before each (weighted ``middle_weight``, so that the finger curls the same
way and not only ends at the same point). :func:`retarget` finds, for each synergy, the servo
targets of the other hand that put its pads nearest to those places (least squares over the
targets inside their control ranges, from several seeded starts): the standard fingertip
retargeting of teleoperation (e.g. DexPilot, AnyTeleop), done once per synergy rather than per
frame. Fingers are matched by their names in the descriptions (``index`` .. ``little``); the
thumb by ``thumb_parts``.

The places are those of the free-space posture at the synergy's targets: the human-like hand's
targets lie beyond the contact (its pinch crosses the thumb under the fingertips), so the
retargeted targets do too, and the robot squeezes where the person's hand would have.

Joints the target hand couples by a tendon instead of an actuator (the Shadow Hand's distal
joints) follow their actuated partner as the tendon's tight range makes them.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.optimize import minimize

from sim.hand_contract import CLOSING_SYNERGIES, OPEN, HandSpec, get_hand
from sim.scene import Scene, load_scene

_ANY_OBJECT = "hammer_handle"
"""The scene the pads are computed in needs an object; only the hand's kinematics are read."""
COUPLING_WIDTH = 0.01
"""A fixed tendon of two joints whose range is at most this wide (m or rad) couples them."""


def _couplings(scene: Scene) -> list[tuple[int, int, float, np.ndarray]]:
    """(driven qpos index, driving qpos index, ratio, the driven joint's range) of every tendon
    coupling of the hand."""
    model = scene.model
    actuated = set(scene.finger_qpos_adr.tolist())
    out = []
    for t in range(model.ntendon):
        if model.tendon_num[t] != 2 or not model.tendon_limited[t]:
            continue
        low, high = model.tendon_range[t]
        if high - low > COUPLING_WIDTH:
            continue
        adr = model.tendon_adr[t]
        joints = [int(model.wrap_objid[adr + k]) for k in range(2)]
        coefs = [float(model.wrap_prm[adr + k]) for k in range(2)]
        qpos = [int(model.jnt_qposadr[j]) for j in joints]
        for driven, driving in ((0, 1), (1, 0)):
            if qpos[driving] in actuated and qpos[driven] not in actuated:
                out.append((qpos[driven], qpos[driving], -coefs[driving] / coefs[driven],
                            model.jnt_range[joints[driven]].copy()))
    return out


class _Pads:
    """The pad points of one hand's digits as a function of its servo targets (kinematics only)."""

    def __init__(self, hand: HandSpec, middle_weight: float):
        self.scene = scene = load_scene(_ANY_OBJECT, hand)
        self.data = mujoco.MjData(scene.model)
        self.couplings = _couplings(scene)
        prefix = scene.model.body(int(scene.model.eq_obj2id[scene.eq_hand_weld])).name
        model = scene.model
        collide = scene.hand_geom_mask
        digits = [*((f, segs) for f, segs in hand.fingers), ("thumb", hand.thumb_parts)]
        self.names, self.geoms, self.weights = [], [], []
        for digit, segments in digits:
            for segment, weight in ((segments[-1], 1.0), (segments[-2], middle_weight)):
                body = model.body(prefix + segment).id
                geoms = np.flatnonzero(collide & (model.geom_bodyid == body))
                self.names.append((digit, "tip" if weight == 1.0 else "middle"))
                self.geoms.append(geoms)
                self.weights.append(weight)
        self.weights = np.array(self.weights)

    def at(self, targets: np.ndarray) -> np.ndarray:
        """Pad points (n_pads, 3) in the hand frame with the fingers at ``targets``."""
        model, data = self.scene.model, self.data
        data.qpos[:] = model.qpos0
        data.qpos[self.scene.finger_qpos_adr] = targets
        for driven, driving, ratio, limits in self.couplings:
            data.qpos[driven] = np.clip(ratio * data.qpos[driving], *limits)
        mujoco.mj_kinematics(model, data)
        return np.array([data.geom_xpos[g].mean(axis=0) for g in self.geoms])


def retarget(source: HandSpec | str, target: HandSpec | str, *, middle_weight: float = 0.5, starts: int = 8,
             seed: int = 0) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Servo targets of ``target`` for every synergy of ``source``, and the root-mean-square
    distance (m) left between the two hands' tip pads for each.

    Raises ``ValueError`` when the two hands do not name the same fingers.
    """
    source, target = get_hand(source), get_hand(target)
    if [f for f, _ in source.fingers] != [f for f, _ in target.fingers]:
        raise ValueError(f"target: fingers {[f for f, _ in target.fingers]} are not the source's "
                         f"{[f for f, _ in source.fingers]}")
    pads_from, pads_to = _Pads(source, middle_weight), _Pads(target, middle_weight)
    from sim.controls import closing_targets

    low, high = pads_to.scene.model.actuator_ctrlrange[pads_to.scene.hand_act].T
    rng = np.random.default_rng(seed)
    found, residual = {}, {}
    for name in (OPEN, *CLOSING_SYNERGIES):
        goal = pads_from.at(closing_targets(pads_from.scene, name))

        def cost(x: np.ndarray) -> float:
            return float(pads_to.weights @ np.sum((pads_to.at(x) - goal) ** 2, axis=1))

        best = None
        for k in range(starts):
            x0 = closing_targets(pads_to.scene, name) if k == 0 else rng.uniform(low, high)
            result = minimize(cost, x0, bounds=list(zip(low, high)), method="L-BFGS-B")
            if best is None or result.fun < best.fun:
                best = result
        found[name] = np.round(best.x, 3)
        tips = pads_to.weights == 1.0
        residual[name] = float(np.sqrt(np.mean(np.sum((pads_to.at(found[name]) - goal)[tips] ** 2, axis=1))))
    return found, residual
