"""States and controls of the grasp test's rollouts: placement, hold, close, release, push, grip.

A trial is a sequence of open-loop ``mujoco.rollout`` calls. Each starts from a complete state
(:data:`STATE_SPEC`: the full physics state) and is driven by control rows
(:data:`CONTROL_SPEC`: ``[ctrl (nu), eq_active (neq), mocap_pos (3), mocap_quat (4)]``). This
module builds both: the placed initial states (:func:`initial_states`), the rows that hold the
object while the fingers close (:func:`hold_control`), ramp the hold down
(:func:`release_control`) and push it (:func:`push_control`), and the human-range grip
(:func:`grip_model`, :func:`hold_posture`; followed: :func:`grip_correction`, :func:`regrip`). Benchmarks replay a trial step by step from them.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.contacts import normal_force
from sim.grasp_protocol import GRAVITY, PUSH_DIRECTIONS, PhaseSteps
from sim.hand import synergy_vector
from sim.hand_contract import OPEN
from sim.scene import Scene

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
"""The ``mujoco.mjtState`` bits of a trial's state: the full physics state."""
CONTROL_SPEC = (
    mujoco.mjtState.mjSTATE_CTRL.value
    | mujoco.mjtState.mjSTATE_EQ_ACTIVE.value
    | mujoco.mjtState.mjSTATE_MOCAP_POS.value
    | mujoco.mjtState.mjSTATE_MOCAP_QUAT.value
)
"""The ``mujoco.mjtState`` bits of a control row: controls, active equalities, the mocap pose."""
GRIP_STEP = 2.0  # the most a followed grip's effort changes by at one reading (grip_correction)


def initial_states(scene: Scene, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, data: mujoco.MjData) -> np.ndarray:
    """Full physics states (N, nstate) of the placed postures (N, 3) and (N, 4): the object at
    the origin, the hand at the posture, fingers open, everything at rest, t = 0.

    ``data`` is scratch (reset here)."""
    model = scene.model
    mujoco.mj_resetData(model, data)
    qpos = np.tile(model.qpos0, (obj_p_hand.shape[0], 1))
    a = scene.hand_qpos_adr
    qpos[:, a : a + 3] = obj_p_hand
    qpos[:, a + 3 : a + 7] = obj_q_hand
    qpos[:, scene.finger_qpos_adr] = synergy_vector(OPEN, scene.hand_actuators, scene.hand)
    o = scene.obj_qpos_adr
    qpos[:, o : o + 7] = (0, 0, 0, 1, 0, 0, 0)
    states = np.zeros((obj_p_hand.shape[0], mujoco.mj_stateSize(model, STATE_SPEC)))
    for i in range(obj_p_hand.shape[0]):
        data.qpos[:] = qpos[i]
        data.qvel[:] = 0
        mujoco.mj_getState(model, data, states[i], STATE_SPEC)
    return states


def set_state(
    scene: Scene, data: mujoco.MjData, state: np.ndarray, control: np.ndarray, *, dynamics: bool = True
) -> None:
    """Put ``data`` at a full physics ``state`` under one control row and run ``mj_forward``.

    Neither the controls nor the solver's warm start are part of the state: both are set here
    (warm start zero, as every rollout starts), or forces read afterwards would depend on
    whatever this ``MjData`` simulated before.

    ``dynamics=False`` runs only ``mj_kinematics`` and ``mj_collision``: the poses and contacts
    (their distances the same bits as ``mj_forward``'s) without the constraint solve that
    ``mj_forward`` spends most of its time on, for callers that read geometry, not forces
    (placing a hand: :func:`sim.placement.placement_report`).
    """
    mujoco.mj_setState(scene.model, data, state, STATE_SPEC)
    mujoco.mj_setState(scene.model, data, control, CONTROL_SPEC)
    data.qacc_warmstart[:] = 0.0
    if dynamics:
        mujoco.mj_forward(scene.model, data)
    else:
        mujoco.mj_kinematics(scene.model, data)
        mujoco.mj_collision(scene.model, data)


def closing_targets(scene: Scene, synergy: str) -> np.ndarray:
    """Servo targets of ``synergy`` (``"precision"`` or ``"power"``; ``"auto"`` resolved by
    :func:`sim.hand.auto_synergy` first) in the scene's actuator order."""
    return synergy_vector(synergy, scene.hand_actuators, scene.hand)


def hold_controls(
    scene: Scene, targets: np.ndarray, hold: np.ndarray, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, release: str
) -> np.ndarray:
    """Control rows, one per entry of ``hold``, with the finger servo ``targets``, the hold at
    strength ``hold`` (0..1: the springs for the ``"ramp"`` release, the weld on when
    ``hold > 0`` for ``"drop"``), the hand's mocap body at the posture and no push."""
    model = scene.model
    hold = np.asarray(hold, dtype=np.float64)
    row = np.zeros(model.nu + model.neq + 7)
    row[scene.hand_act] = targets
    row[model.nu : model.nu + model.neq] = 1.0
    row[model.nu + model.neq :] = np.concatenate([obj_p_hand, obj_q_hand])
    rows = np.repeat(row[None], hold.size, axis=0)
    eq_hold = model.nu + scene.eq_object_hold
    if release == "ramp":
        rows[:, scene.hold_act] = hold[:, None]
        rows[:, eq_hold] = 0.0
    else:
        rows[:, eq_hold] = hold > 0
    return rows


def hold_control(
    scene: Scene, targets: np.ndarray, hold: float, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, release: str
) -> np.ndarray:
    """One row of :func:`hold_controls`."""
    return hold_controls(scene, targets, np.array([hold]), obj_p_hand, obj_q_hand, release)[0]


def _hold_schedule(steps: PhaseSteps, release: str) -> np.ndarray:
    """Hold strength at each step of the grip, release and settle."""
    if release == "ramp":
        ramp = 1.0 - np.arange(1, steps.release + 1) / steps.release
    else:
        ramp = np.zeros(steps.release)
    return np.concatenate([np.ones(steps.grip), ramp, np.zeros(steps.settle)])


def release_control(
    scene: Scene, targets: np.ndarray, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, steps: PhaseSteps, release: str
) -> np.ndarray:
    """Control rows (grip + release + settle steps, nctrl), one per step of the grip (held),
    the release (hold ramped down, or dropped) and the settle (no hold)."""
    return hold_controls(scene, targets, _hold_schedule(steps, release), obj_p_hand, obj_q_hand, release)


def push_force(scene: Scene, load: float) -> float:
    """The force of a push of ``load`` times the object's weight, N: ``load * m g``."""
    return load * scene.obj_mass * GRAVITY


def push_control(
    scene: Scene, targets: np.ndarray, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, load: float
) -> np.ndarray:
    """Controls (6, nctrl) of the six pushes: servo ``targets``, no hold, and
    :func:`push_force` along world +x, −x, +y, −y, +z, −z on the perturbation actuators (a force
    at the centre of mass, N)."""
    base = hold_control(scene, targets, 0.0, obj_p_hand, obj_q_hand, "drop")
    control = np.repeat(base[None], len(PUSH_DIRECTIONS), axis=0)
    control[:, scene.perturb_act] = push_force(scene, load) * PUSH_DIRECTIONS
    return control


def actuated_bodies(scene: Scene) -> np.ndarray:
    """(finger servos, bodies) bool: which bodies each finger servo's joint moves (the subtree
    of the joint's body), in the order of ``scene.hand_act``."""
    model = scene.model
    moved = np.zeros((scene.hand_act.size, model.nbody), dtype=bool)
    for i, a in enumerate(scene.hand_act):
        root = model.jnt_bodyid[model.actuator_trnid[a, 0]]
        moved[i, root] = True
        for b in range(root + 1, model.nbody):  # a body's parent has a lower id
            moved[i, b] = moved[i, model.body_parentid[b]]
    return moved


def touch_model(scene: Scene, touched: np.ndarray, close_strength: float) -> mujoco.MjModel:
    """The scene's model with the force limits of the finger servos ``touched`` (bool, in the
    order of ``scene.hand_act``) at ``close_strength`` of the scene's, the others at full
    strength: the model a trial closes with once those servos' digits touch the object."""
    if not touched.any():
        return scene.model
    model = scene.model.__copy__()
    model.actuator_forcerange[scene.hand_act[touched]] *= close_strength
    return model


def grip_model(scene: Scene, closing: mujoco.MjModel, data: mujoco.MjData, target_force: float) -> mujoco.MjModel:
    """The scene's model with the finger servos' force limits scaled to squeeze with about
    ``target_force`` (N, total normal force), from the end-of-close state in ``data`` (after
    ``mj_forward`` on ``closing``, the model the trial closed with).

    At the end of the close the fingers press on the object with their force limits in
    ``closing`` (their targets lie beyond the contact); contact forces of a static grasp scale
    with the joint torques, so those limits times ``target_force / N_close``, at most the
    scene's, squeeze with about ``target_force`` while the fingers still close onto the object
    as it moves. Without contact the model is returned at full strength.
    """
    found = normal_force(scene, data)
    full = scene.model.actuator_forcerange[scene.hand_act]
    if found <= target_force and closing is scene.model:
        return scene.model
    model = scene.model.__copy__()
    scaled = closing.actuator_forcerange[scene.hand_act] * (target_force / found if found > 0 else np.inf)
    model.actuator_forcerange[scene.hand_act] = np.clip(scaled, full[:, :1], full[:, 1:])
    return model


def press_posture(scene: Scene, data: mujoco.MjData, pressing: np.ndarray, toward: np.ndarray,
                  strength: float) -> np.ndarray:
    """Servo targets that hold the fingers' posture in ``data`` (after ``mj_forward``) and make
    the servos ``pressing`` (bool, in the order of ``scene.hand_act``) push towards the targets
    ``toward`` with ``strength`` (a fraction of their force limits), the others at rest there.

    The servo's gain keeps the posture stiff: unlike a lowered force limit, a digit that presses
    this way does not give way when the object pushes back, nor roll on along the object.
    """
    q = data.qpos[scene.finger_qpos_adr]
    limits = scene.model.actuator_forcerange[scene.hand_act]
    return _servo_targets(scene, q, np.where(toward >= q, limits[:, 1], limits[:, 0]) * strength * pressing)


def yielding_hold(scene: Scene, model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` (one of the scene's) whose hold springs have no stiffness and keep
    their damping: a hold that follows the object instead of pulling it back to its placed pose."""
    model = model.__copy__()
    model.actuator_gainprm[scene.hold_act, 1] = 0.0
    return model


def hold_posture(scene: Scene, data: mujoco.MjData) -> np.ndarray:
    """Servo targets that hold the fingers' posture in ``data`` (after ``mj_forward``) with the
    torques they exert there: ``q + tau / kp``.

    After the settle a person holds the grasp as it has settled: the preload is the set grip,
    and a load is resisted by the fingers' stiffness, up to their strength (the scene's force
    limits). Force limits alone would let a push move the fingers freely, and a pinch under
    constant finger torques has no equilibrium: it keeps rolling (measured: hammer pinch
    fixture 22-30° in every push, also at 0.3 m g).
    """
    return _servo_targets(scene, data.qpos[scene.finger_qpos_adr], data.actuator_force[scene.hand_act])


def grip_correction(grip: np.ndarray, target: np.ndarray, band: float) -> np.ndarray:
    """Factors (n,) by which grips (n,: N; NaN: not read) that follow their ``target`` (n,: N) scale
    the digits' effort: 1 while the grip is within ``band`` of its target or unread, else
    ``target / grip``, at most :data:`GRIP_STEP` either way (a grip that lost every contact
    tightens by the most): the correction of one reading, so that it cannot overshoot much
    before the next one.
    """
    grip, target = np.asarray(grip, dtype=np.float64), np.asarray(target, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.clip(target / grip, 1.0 / GRIP_STEP, GRIP_STEP)
    inside = ~np.isfinite(grip) | (np.abs(grip - target) <= band * target)
    return np.where(inside, 1.0, factor)


def regrip(scene: Scene, q: np.ndarray, targets: np.ndarray, factor: float) -> np.ndarray:
    """Finger servo targets that keep the posture's stiffness and scale the torques the servos
    ``targets`` exert at the joint positions ``q`` (``kp (target - q)`` within the force limits)
    by ``factor``: how a followed grip squeezes harder or less during a push."""
    gain = scene.model.actuator_gainprm[scene.hand_act, 0]
    limits = scene.model.actuator_forcerange[scene.hand_act]
    torque = np.clip(gain * (targets - q), limits[:, 0], limits[:, 1])
    return _servo_targets(scene, q, factor * torque)


def _servo_targets(scene: Scene, q: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """Targets of the finger servos (position servos of gain ``kp``) that exert ``torque`` at the
    joint positions ``q`` when at rest: ``q + torque / kp``, clipped to their control range."""
    lo, hi = scene.model.actuator_ctrlrange[scene.hand_act].T
    return np.clip(q + torque / scene.model.actuator_gainprm[scene.hand_act, 0], lo, hi)
