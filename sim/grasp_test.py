"""The physical grasp test of SPEC §7, batched with ``mujoco.rollout``.

Protocol for one posture (``obj_p_hand``, ``obj_q_hand``: the hand frame in the object frame):

0. The object sits at rest at the world origin (world frame = object frame at the start) on
   a free joint; the hand's free joint and its mocap body are put at the posture; fingers at
   the ``open`` synergy; global gravity is 0 (object gravity off, the hand hangs on its weld).
1. ``penetration`` if the deepest hand–object contact after ``mj_forward`` is deeper than
   :data:`PENETRATION_LIMIT` (2 mm). Such postures are not simulated.
2. Close: the finger servos get the closing strategy's targets (``sim.hand``; ``"auto"``
   changes them once, after a 0.15 s touch probe, see :func:`_close`) for
   :data:`CLOSE_STEPS` steps (0.8 s) while the weld ``object_hold`` keeps the object in place,
   as its support would (a free-floating object is otherwise knocked away by whichever finger
   touches first); force limits make the fingers stop on contact and squeeze.
3. Settle: the hold is switched off (``eq_active``) and the hand alone holds the object for
   :data:`SETTLE_STEPS` steps (0.2 s). ``no_contact`` if then fewer than
   :data:`MIN_CONTACT_BODIES` hand bodies touch the object.
4. Perturb: six rollouts from the post-settle state, each pushing the object's centre of mass
   with its weight ``m g`` along world +x, -x, +y, -y, +z, -z for :data:`PUSH_STEPS` steps
   (1 s) while the servos keep their closing targets.
5. ``ok`` when in all six the object's centre of mass stays within :data:`MAX_DISPLACEMENT`
   (2 cm) and its orientation within :data:`MAX_ROTATION` (15°, angle ``2 acos|w|``) of its
   post-settle pose relative to the hand, at every step, and at the end at least two hand
   bodies touch it; else ``slip`` or ``lost_contact``.

A trial whose simulation produces a non-finite number, a MuJoCo reset (the simulation time
jumps back, which is how MuJoCo reacts to a diverging solver) or a material point faster than
:data:`MAX_SPEED` (m/s) fails ``unstable``; the others in the batch are unaffected. Speeds are
compared as point speeds, not raw ``qvel``: an angular rate is multiplied by the distance of the
farthest geometry from its axis (:func:`dof_lever_arms`), so that a 45 g spoon spinning at
80 rad/s about its own handle (points at most 2.3 cm from the axis: under 2 m/s) is not taken
for a diverging simulation while a body whose points fly at 50 m/s still is.

Every trajectory starts from a complete state (the full physics state, zero solver warm start)
and runs alone on one ``MjData``, so a posture's result does not depend on its position in a
batch, on the chunking or on the number of threads (tests check bitwise equality).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from graspaff.rotations import as_positions, as_unit_quaternions
from sim.hand import (
    AUTO_PROBE_TIME,
    CLOSING_STRATEGIES,
    auto_probe_targets,
    auto_second_stage,
    closing_targets,
    synergy_vector,
)
from sim.objects import get_object
from sim.results import GraspResults
from sim.scene import Scene, load_scene

PENETRATION_LIMIT = 0.002
CLOSE_STEPS = 400  # 0.8 s closing with the object held in place
SETTLE_STEPS = 100  # 0.2 s with the object released, held by the hand alone
PUSH_STEPS = 500
MAX_DISPLACEMENT = 0.02
MAX_ROTATION = float(np.deg2rad(15.0))
MIN_CONTACT_BODIES = 2
MAX_SPEED = 50.0  # m/s of any material point: far beyond any grasping motion (a flung spoon: 3 m/s)
GRAVITY = 9.81
CHUNK_POSTURES = 32  # bounds rollout memory: 32 x 6 x 500 steps x 67 doubles ~ 51 MB

PUSH_DIRECTIONS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64
)

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CONTROL = (
    mujoco.mjtState.mjSTATE_CTRL.value
    | mujoco.mjtState.mjSTATE_EQ_ACTIVE.value
    | mujoco.mjtState.mjSTATE_MOCAP_POS.value
    | mujoco.mjtState.mjSTATE_MOCAP_QUAT.value
)


def _check_n_threads(n_threads: int | None) -> int:
    if n_threads is None:
        if hasattr(os, "sched_getaffinity"):
            return max(1, len(os.sched_getaffinity(0)))
        return os.cpu_count() or 1
    if isinstance(n_threads, bool) or not isinstance(n_threads, (int, np.integer)) or n_threads < 1:
        raise ValueError(f"n_threads must be a positive integer or None, got {n_threads!r}")
    return int(n_threads)


def _check_synergy(synergy: str | Sequence[str], n: int) -> np.ndarray:
    if isinstance(synergy, str):
        names = np.full(n, synergy, dtype=object)
    elif not isinstance(synergy, Iterable):
        raise ValueError(f"synergy: must be a closing strategy name or one per posture, got {synergy!r}")
    else:
        names = np.asarray(list(synergy), dtype=object)
        if names.shape != (n,):
            raise ValueError(f"synergy must be one name or {n} names (one per posture), got {names.shape[0]}")
    bad = [i for i, s in enumerate(names) if s not in CLOSING_STRATEGIES]
    if bad:
        raise ValueError(
            f"synergy: unknown name {names[bad[0]]!r} at indices {bad[:5]}; "
            f"choose from {list(CLOSING_STRATEGIES)}"
        )
    return names.astype(str)


def evaluate_postures(
    object_name: str,
    obj_p_hand: ArrayLike,
    obj_q_hand: ArrayLike,
    *,
    synergy: str | Sequence[str] = "auto",
    seed: int = 0,
    n_threads: int | None = None,
) -> GraspResults:
    """Run the SPEC §7 grasp test for every posture.

    Parameters
    ----------
    object_name : str
        A key of ``sim.objects.OBJECTS``.
    obj_p_hand : array_like, shape (N, 3) or (3,)
        Hand-frame origin in the object frame (m).
    obj_q_hand : array_like, shape (N, 4) or (4,)
        Hand-frame orientation in the object frame, unit scalar-first quaternions; ``q`` and
        ``-q`` give identical results.
    synergy : str or sequence of str
        ``"auto"`` (default), ``"precision"`` or ``"power"``, one for all or one per posture.
    seed : int
        Seeds the order in which trials are packed into batches. The protocol itself has no
        random choice, and results do not depend on batch order, so every seed gives the same
        results (which the tests check); the seed only exercises that independence.
    n_threads : int, optional
        Rollout threads (default: the CPUs this process may use). Results do not depend on it.

    Returns
    -------
    GraspResults

    Raises
    ------
    ValueError
        Unknown object (the message lists the known ones), bad shapes, non-finite or non-unit
        postures (the message names the argument and the offending indices), unknown synergy,
        bad ``n_threads``. All checks happen before any simulation.
    """
    get_object(object_name)
    p = as_positions(obj_p_hand, "obj_p_hand")
    q = as_unit_quaternions(obj_q_hand, "obj_q_hand")
    if p.shape[0] != q.shape[0]:
        raise ValueError(
            f"obj_p_hand and obj_q_hand must have the same length, got {p.shape[0]} and {q.shape[0]}"
        )
    names = _check_synergy(synergy, p.shape[0])
    threads = _check_n_threads(n_threads)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    return run_trials(load_scene(object_name), p, q, names, seed=int(seed), n_threads=threads)


def run_trials(
    scene: Scene,
    obj_p_hand: np.ndarray,
    obj_q_hand: np.ndarray,
    synergy: np.ndarray,
    *,
    seed: int = 0,
    n_threads: int = 1,
    chunk_postures: int = CHUNK_POSTURES,
) -> GraspResults:
    """Grasp test on an already compiled :class:`~sim.scene.Scene` with validated inputs.

    :func:`evaluate_postures` is the public entry point; this one exists so that tests and
    benchmarks can run the protocol on a modified scene (e.g. absurd gains, to check that an
    unstable trial is reported rather than raised).
    """
    n = obj_p_hand.shape[0]
    model = scene.model
    datas = [mujoco.MjData(model) for _ in range(n_threads)]
    order = np.random.default_rng(seed).permutation(n)

    success = np.zeros(n, dtype=bool)
    reason = np.full(n, "ok", dtype=object)
    displacement = np.full(n, np.nan)
    rotation = np.full(n, np.nan)
    n_contact = np.zeros(n, dtype=np.int64)
    penetration = np.zeros(n)

    init = _initial_states(scene, obj_p_hand, obj_q_hand, datas[0])
    for i in range(n):
        penetration[i], n_contact[i] = _contact_report(scene, datas[0], init[i], obj_p_hand[i], obj_q_hand[i])
    reason[penetration > PENETRATION_LIMIT] = "penetration"

    runner = rollout.Rollout(nthread=n_threads if n_threads > 1 else 0)
    try:
        live = order[reason[order] == "ok"]
        for start in range(0, live.size, chunk_postures):
            idx = live[start : start + chunk_postures]
            _run_chunk(scene, runner, datas, idx, init, obj_p_hand, obj_q_hand, synergy,
                       reason, displacement, rotation, n_contact)  # fmt: skip
    finally:
        runner.close()
    success[:] = reason == "ok"
    return GraspResults(
        object_name=scene.name,
        success=success,
        reason=reason.astype(str),
        displacement=displacement,
        rotation=rotation,
        n_contact_bodies=n_contact,
        penetration=penetration,
        synergy=synergy.astype(str),
        meta={
            "close_steps": CLOSE_STEPS,
            "settle_steps": SETTLE_STEPS,
            "push_steps": PUSH_STEPS,
            "timestep": float(model.opt.timestep),
            "n_threads": n_threads,
            "seed": seed,
        },
    )


def _closing_targets(scene: Scene, name: str) -> np.ndarray:
    """Servo targets of closing strategy ``name`` in the scene's actuator order."""
    model = scene.model
    upper = model.jnt_range[model.actuator_trnid[scene.hand_act, 0], 1]
    return closing_targets(name, scene.hand_actuators, upper)


def _initial_states(scene: Scene, p: np.ndarray, q: np.ndarray, data: mujoco.MjData) -> np.ndarray:
    """Full physics states of the placed postures, fingers open, everything at rest, t = 0."""
    model = scene.model
    mujoco.mj_resetData(model, data)
    qpos = np.tile(model.qpos0, (p.shape[0], 1))
    a = scene.hand_qpos_adr
    qpos[:, a : a + 3] = p
    qpos[:, a + 3 : a + 7] = q
    qpos[:, scene.finger_qpos_adr] = synergy_vector("open", scene.hand_actuators)
    o = scene.obj_qpos_adr
    qpos[:, o : o + 7] = (0, 0, 0, 1, 0, 0, 0)
    states = np.zeros((p.shape[0], mujoco.mj_stateSize(model, _STATE)))
    for i in range(p.shape[0]):
        data.qpos[:] = qpos[i]
        data.qvel[:] = 0
        mujoco.mj_getState(model, data, states[i], _STATE)
    return states


def _set(scene: Scene, data: mujoco.MjData, state: np.ndarray, p: np.ndarray, q: np.ndarray) -> None:
    mujoco.mj_setState(scene.model, data, state, _STATE)
    data.mocap_pos[0] = p
    data.mocap_quat[0] = q
    mujoco.mj_forward(scene.model, data)


def _contact_report(
    scene: Scene, data: mujoco.MjData, state: np.ndarray, p: np.ndarray, q: np.ndarray
) -> tuple[float, int]:
    """(deepest hand–object penetration in m, number of hand bodies touching the object)."""
    _set(scene, data, state, p, q)
    ncon = data.ncon
    if ncon == 0:
        return 0.0, 0
    g1 = data.contact.geom1[:ncon]
    g2 = data.contact.geom2[:ncon]
    dist = data.contact.dist[:ncon]
    hand_obj = (scene.hand_geom_mask[g1] & scene.obj_geom_mask[g2]) | (
        scene.hand_geom_mask[g2] & scene.obj_geom_mask[g1]
    )
    if not hand_obj.any():
        return 0.0, 0
    hand_geom = np.where(scene.hand_geom_mask[g1], g1, g2)[hand_obj]
    bodies = np.unique(scene.model.geom_bodyid[hand_geom])
    return float(max(0.0, -dist[hand_obj].min())), int(bodies.size)


def _touching_bodies(
    scene: Scene, data: mujoco.MjData, state: np.ndarray, p: np.ndarray, q: np.ndarray
) -> set[str]:
    """Names (without the hand's attachment prefix) of the hand bodies touching the object."""
    _set(scene, data, state, p, q)
    ncon = data.ncon
    g1 = data.contact.geom1[:ncon]
    g2 = data.contact.geom2[:ncon]
    hand_geom = np.concatenate(
        [
            g1[scene.hand_geom_mask[g1] & scene.obj_geom_mask[g2]],
            g2[scene.hand_geom_mask[g2] & scene.obj_geom_mask[g1]],
        ]
    )
    bodies = np.unique(scene.model.geom_bodyid[hand_geom])
    names = (mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies)
    return {name.rsplit("/", 1)[-1] for name in names}


def _rollout(
    scene: Scene,
    runner: rollout.Rollout,
    datas: list[mujoco.MjData],
    init: np.ndarray,
    control: np.ndarray,
    nstep: int,
) -> np.ndarray:
    """States (batch, nstep, nstate) of open-loop rollouts; ``control`` is (batch, 1 or nstep, nctrl)."""
    state, _ = runner.rollout(
        scene.model,
        datas,
        init,
        control,
        control_spec=_CONTROL,
        nstep=nstep,
        initial_warmstart=np.zeros((init.shape[0], scene.model.nv)),
    )
    return state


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


def _unstable(scene: Scene, states: np.ndarray, t0: np.ndarray) -> np.ndarray:
    """Per-trajectory flag: non-finite values, a MuJoCo reset (time not advancing) or a material
    point faster than :data:`MAX_SPEED` (``|qvel|`` times :func:`dof_lever_arms`)."""
    model = scene.model
    nstep = states.shape[1]
    expected = t0[:, None] + model.opt.timestep * np.arange(1, nstep + 1)[None, :]
    time_ok = np.abs(states[:, :, 0] - expected).max(axis=1) < 0.5 * model.opt.timestep
    finite = np.isfinite(states).all(axis=(1, 2))
    qvel = states[:, :, 1 + model.nq : 1 + model.nq + model.nv]
    with np.errstate(invalid="ignore"):
        slow = (np.abs(qvel) * dof_lever_arms(model)).max(axis=(1, 2)) < MAX_SPEED
    return ~(time_ok & finite & slow)


def _com_pose_in_hand(scene: Scene, qpos: np.ndarray) -> tuple[np.ndarray, Rotation]:
    """Object COM position and orientation in the hand frame from free-joint coordinates."""
    a, o = scene.hand_qpos_adr, scene.obj_qpos_adr
    flat = qpos.reshape(-1, qpos.shape[-1])
    hand_R = Rotation.from_quat(flat[:, a + 3 : a + 7], scalar_first=True)
    obj_R = Rotation.from_quat(flat[:, o + 3 : o + 7], scalar_first=True)
    com = flat[:, o : o + 3] + obj_R.apply(scene.obj_com)
    return hand_R.inv().apply(com - flat[:, a : a + 3]), hand_R.inv() * obj_R


def _close(
    scene: Scene,
    runner: rollout.Rollout,
    datas: list[mujoco.MjData],
    init: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
    synergy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Close (hold + settle) the postures with initial states ``init``; per-row ``synergy``.

    Returns (final servo targets (n, n_hand_servos), post-settle states, unstable flags).
    Named synergies run one rollout with constant targets. ``"auto"`` runs its probe stage
    (:data:`sim.hand.AUTO_PROBE_TIME`, :func:`sim.hand.auto_probe_targets`), reads which
    hand bodies touch the object, lets :func:`sim.hand.auto_second_stage` choose the targets
    for the rest, and continues from the probe's end state.
    """
    n = len(synergy)
    final = np.stack([_closing_targets(scene, s) for s in synergy])
    after = np.zeros_like(init)
    bad = np.zeros(n, dtype=bool)
    probe = int(round(AUTO_PROBE_TIME / scene.model.opt.timestep))
    auto = synergy == "auto"
    start = init.copy()
    if auto.any():
        k = np.flatnonzero(auto)
        model = scene.model
        upper = model.jnt_range[model.actuator_trnid[scene.hand_act, 0], 1]
        probe_targets = auto_probe_targets(scene.hand_actuators, upper)
        ctrl = np.stack([_control_vector(scene, probe_targets, True, p[j], q[j]) for j in k])
        states = _rollout(scene, runner, datas, init[k], ctrl[:, None], probe)
        bad[k] = _unstable(scene, states, init[k, 0])
        for j, state in zip(k, states[:, -1]):
            if bad[j]:
                continue
            start[j] = state
            touching = _touching_bodies(scene, datas[0], state, p[j], q[j])
            final[j] = _closing_targets(scene, auto_second_stage(touching))
        del states
    stages = ((np.flatnonzero(~auto), CLOSE_STEPS), (np.flatnonzero(auto & ~bad), CLOSE_STEPS - probe))
    for group, held_steps in stages:
        if group.size == 0:
            continue
        held = np.stack([_control_vector(scene, final[j], True, p[j], q[j]) for j in group])
        free = np.stack([_control_vector(scene, final[j], False, p[j], q[j]) for j in group])
        control = np.concatenate(
            [np.repeat(held[:, None], held_steps, axis=1), np.repeat(free[:, None], SETTLE_STEPS, axis=1)],
            axis=1,
        )
        states = _rollout(scene, runner, datas, start[group], control, held_steps + SETTLE_STEPS)
        del control
        bad[group] |= _unstable(scene, states, start[group, 0])
        after[group] = states[:, -1]
        del states
    return final, after, bad


def _run_chunk(scene, runner, datas, idx, init, p, q, synergy,
               reason, displacement, rotation, n_contact) -> None:  # fmt: skip
    """Close then perturb the postures ``idx``; writes their outcome into the output arrays."""
    model = scene.model
    final, after, bad = _close(scene, runner, datas, init[idx], p[idx], q[idx], synergy[idx])
    free_ctrl = np.stack([_control_vector(scene, final[k], False, p[i], q[i]) for k, i in enumerate(idx)])
    held = []
    for k, i in enumerate(idx):
        if bad[k]:
            reason[i] = "unstable"
            continue
        _, n_contact[i] = _contact_report(scene, datas[0], after[k], p[i], q[i])
        if n_contact[i] < MIN_CONTACT_BODIES:
            reason[i] = "no_contact"
        else:
            held.append(k)
    if not held:
        return
    held = np.array(held)
    push_init = np.repeat(after[held], len(PUSH_DIRECTIONS), axis=0)  # post-settle states
    push_ctrl = np.repeat(free_ctrl[held], len(PUSH_DIRECTIONS), axis=0)
    push_ctrl[:, scene.perturb_act] = scene.obj_mass * GRAVITY * np.tile(PUSH_DIRECTIONS, (held.size, 1))
    push = _rollout(scene, runner, datas, push_init, push_ctrl[:, None], PUSH_STEPS)
    traj_bad = _unstable(scene, push, push_init[:, 0])
    bad = traj_bad.reshape(held.size, -1).any(axis=1)

    qpos = push[:, :, 1 : 1 + model.nq]
    # An unstable trajectory may hold NaN quaternions, which SciPy rejects: measure it as if
    # it had stood still (its trial fails "unstable" anyway).
    qpos[traj_bad] = push_init[traj_bad, None, 1 : 1 + model.nq]
    com0, rot0 = _com_pose_in_hand(scene, push_init[:, 1 : 1 + model.nq])
    com, rot = _com_pose_in_hand(scene, qpos)
    nstep = qpos.shape[1]
    with np.errstate(invalid="ignore"):
        disp = np.linalg.norm(com.reshape(-1, nstep, 3) - com0[:, None, :], axis=2).max(axis=1)
        rot0_t = Rotation.from_quat(np.repeat(rot0.as_quat(), nstep, axis=0))
        rel = rot0_t.inv() * rot
        w = np.abs(rel.as_quat(scalar_first=True)[:, 0]).reshape(-1, nstep)
        ang = (2.0 * np.arccos(np.clip(w, 0.0, 1.0))).max(axis=1)
    final = push[:, -1].copy()
    del push
    n6 = len(PUSH_DIRECTIONS)
    for j, k in enumerate(held):
        i = idx[k]
        rows = slice(j * n6, (j + 1) * n6)
        if bad[j]:
            reason[i] = "unstable"
            continue
        displacement[i] = disp[rows].max()
        rotation[i] = ang[rows].max()
        counts = [
            _contact_report(scene, datas[0], final[r], p[i], q[i])[1] for r in range(rows.start, rows.stop)
        ]
        n_contact[i] = min(counts)
        if displacement[i] >= MAX_DISPLACEMENT or rotation[i] >= MAX_ROTATION:
            reason[i] = "slip"
        elif n_contact[i] < MIN_CONTACT_BODIES:
            reason[i] = "lost_contact"


def _control_vector(
    scene: Scene, targets: np.ndarray, hold_object: bool, p: np.ndarray, q: np.ndarray
) -> np.ndarray:
    """Control of ``mujoco.rollout``: [ctrl (nu), eq_active (neq), mocap_pos (3), mocap_quat (4)].

    The perturbation forces (part of ``ctrl``) are zero here.
    """
    model = scene.model
    ctrl = np.zeros(model.nu)
    ctrl[scene.hand_act] = targets
    eq = np.ones(model.neq)
    eq[scene.eq_object_hold] = 1.0 if hold_object else 0.0
    return np.concatenate([ctrl, eq, p, q])


def close_hand(
    object_name: str, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, synergy: str
) -> tuple[Scene, mujoco.MjData]:
    """Scene and data after the close phase (hold + settle) of one posture, as the test runs it.

    For inspection and rendering (``scripts/show_grasp.py``); the grasp test itself batches this
    phase inside :func:`run_trials`.
    """
    p = as_positions(obj_p_hand, "obj_p_hand")
    q = as_unit_quaternions(obj_q_hand, "obj_q_hand")
    scene = load_scene(object_name)
    data = mujoco.MjData(scene.model)
    init = _initial_states(scene, p, q, data)
    runner = rollout.Rollout(nthread=0)
    try:
        _, after, _ = _close(scene, runner, [data], init, p, q, _check_synergy(synergy, 1))
    finally:
        runner.close()
    _set(scene, data, after[0], p[0], q[0])
    return scene, data
