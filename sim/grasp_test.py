"""The physical grasp test of docs/spec.md §7, batched with ``mujoco.rollout``.

Protocol for one posture (``obj_p_hand``, ``obj_q_hand``: the hand frame in the object frame),
with the durations, limits and loads of a :class:`~sim.grasp_protocol.GraspProtocol`
(defaults: the constants of :mod:`sim.grasp_protocol`). ``REFERENCE_PROTOCOL`` (by name
``"reference"``) runs all the steps below, docs/spec.md §7 made precise so that the test judges
the grasp that was placed; ``DEFAULT_PROTOCOL`` (``"default"``) establishes the same criteria
more cheaply, stopping a trial once it has failed and a push once it is decided;
``FORMER_PROTOCOL`` (``"former"``) is the test the project used before the reference, kept for
comparison: weld hold dropped at once after the close, no grip phase, the actuators' full
squeeze, motion judged from the post-settle pose.

0. *Placement* (t = 0): the object sits at rest at the world origin (world frame = object
   frame) on a free joint; the hand's free joint and its mocap body are put at the posture;
   fingers at the ``open`` synergy; global gravity 0 (object gravity off, the hand hangs on its
   weld). The object's pose relative to the hand now is the *reference* of every motion
   measure (:mod:`sim.placement`).
1. ``penetration`` if the deepest hand–object contact is deeper than
   ``PENETRATION_LIMIT`` (2 mm). With ``approach=True`` such a posture is first backed off
   along the hand's −z in steps of ``approach_step`` until it penetrates no more (at most
   ``approach_max``), and that placement is tested (``GraspResults.approach_offset``).
2. *Close* (``CLOSE_TIME``): the finger servos get the closing strategy's targets
   (``sim.hand``; ``"auto"`` picks the pinch or the wrap from the object's
   :func:`~sim.placement.palm_clearance` at placement) while the hold
   (``sim.scene``: the weld ``object_hold`` for ``release="drop"``, six spring-dampers for
   ``"ramp"``, by default a person's relaxed hold, ``HOLD_STIFFNESS`` and ``HOLD_DAMPING`` over
   the object's extent) keeps the object at its placed pose, as the other hand of a person
   would; force limits make the fingers stop on contact. With ``close_strength < 1`` (a preload close) a
   digit that touches the object keeps that fraction of its servos' force limits for the rest
   of the close (:func:`~sim.controls.touch_model`; the touching digits are found every
   ``touch_check_time``); with ``touch_response="stop"`` (a guarded close) it stops where it
   touched instead, and presses there stiffly with ``close_strength`` of its force limits
   (:func:`~sim.controls.press_posture`): the default, with ``CLOSE_STRENGTH`` (5 %).
3. *Grip* (``GRIP_TIME``, still held; ``human_grip``): the squeeze is set to a human
   range. At the end of the close the fingers press with their force limits (those the close
   ended with; after a guarded close every servo's at ``close_strength``); the total normal
   force ``N_close`` is read and the rest of the trial runs on a
   copy of the model whose finger-servo force limits are those times ``N_grip / N_close``, at
   most the hand's full strength, so the fingers keep closing
   onto the object and press with about ``N_grip``:
   ``grip_margin * grip_load * m g / friction * (1 + lever_ratio) + grip_floor`` — what the
   expected push (``grip_load``, default the test's m g) needs through friction, as a force and
   as a moment about the contacts (:func:`~sim.contacts.grasp_lever_ratio`), times a safety
   margin, plus a floor (``GRIP_MARGIN``, ``GRIP_FLOOR``; :func:`~sim.controls.grip_model`).
   With ``grip_control="follow"`` (the default) the grip, release and settle run in rollouts of
   ``grip_check_time``, after each of which a grip that strayed from ``N_grip`` by more than
   ``grip_band`` has its force limits scaled back towards it (:func:`~sim.controls.grip_correction`).
4. *Release* (``RELEASE_TIME``): the hold's strength is ramped linearly from 1 to 0, so a
   balanced grasp takes the object over without a jolt (``release="drop"``: the weld is
   switched off at once). *Settle* (``SETTLE_TIME``): the hand alone holds it.
   ``no_contact`` if then fewer than ``MIN_CONTACT_BODIES`` hand bodies touch it.
5. *Push*: six rollouts from the post-settle state, each pushing the object's centre of mass
   with ``push_load * m g`` (``PUSH_LOAD``) along world +x, −x, +y, −y, +z, −z for
   ``PUSH_TIME`` while the servos keep their targets; after a human-range grip these hold
   the settled posture with the set grip as preload (:func:`~sim.controls.hold_posture`).
   With ``grip_control="follow"`` the grip follows the push's load (grip–load coupling): the
   pushes run in rollouts of at most ``grip_check_time``, and a grip that strayed beyond
   ``grip_band`` of its target for ``push_load`` plus the push's force (the contacts' normal
   forces also carry the push) has the servos' set torques scaled back towards it at the
   posture's stiffness (:func:`~sim.controls.regrip`).
6. ``ok`` (:func:`sim.grading.grade`) when, at every step from the start of the release through the end
   of each push, the object's centre of mass stays within ``MAX_DISPLACEMENT`` (2 cm,
   inclusive) and its orientation within ``MAX_ROTATION`` (15°, inclusive; angle
   ``2 acos|w|``) of its pose relative to the hand at placement (``reference="placement"``;
   with ``"release"``, from its pose at the start of the release; with ``"settle"``, at every
   push step from the post-settle pose), and at the end of every
   push at least
   ``MIN_CONTACT_BODIES`` hand bodies touch it; else ``slip`` (motion) or
   ``lost_contact`` (contacts).

*Stopping failed trials* (``stop_failed``, the default protocol): a trial whose release and
settle already broke a motion limit is graded ``slip`` without pushes, and the pushes run in
segments of ``segment_time`` (each a rollout from where the last ended) after each of which a
trial that broke a limit in any push leaves (``slip``). The motion limits hold over the running
maximum, so such a trial could not have passed; only its failure reason can differ from the
reference's, when it would have gone ``unstable`` later. Its motion measures cover the steps run.

*Ending decided pushes* (``stop_at_rest``, the default protocol): a push ends at the first step at
which the object has rested relative to the hand for ``rest_time`` and its motion, carried on at
the rest rates to the end of the push, stays within ``rest_margin`` of the limits
(:func:`sim.rest.rest_stops`); it is judged on the steps it ran, its contacts counted where it
ended, and ``GraspResults.push_time`` says how long it ran. The criterion is evaluated at every
step, so where a push ends does not depend on the segments.

Per trial the results also hold the motion of the release + settle and of each push
separately, the total normal force after the settle (``grip_force``), the final contact set
(after the settle) as digits and pads and its class (:func:`sim.contacts.contact_class`), and with
``record=True`` the object's pose in the hand frame over time at ``RECORD_RATE``.

A trial whose simulation produces a non-finite number, a MuJoCo reset (the simulation time
jumps back, which is how MuJoCo reacts to a diverging solver) or a material point faster than
``MAX_SPEED`` (m/s) fails ``unstable``; the others in the batch are unaffected. Speeds are
compared as point speeds, not raw ``qvel``: an angular rate is multiplied by the distance of the
farthest geometry from its axis (:func:`sim.kinematics.dof_lever_arms`,
:func:`sim.grading.unstable_trajectories`).

Every trajectory starts from a complete state (the full physics state, zero solver warm start)
and runs alone on one ``MjData``, so a posture's result does not depend on its position in a
batch, on the chunking or on the number of threads (tests check bitwise equality).
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import ArrayLike

from sim.contacts import (
    contact_class,
    grasp_lever_ratio,
    grip_forces,
    hand_object_contacts,
    normal_force,
    touching_parts,
)
from sim.controls import (
    CONTROL_SPEC,
    actuated_bodies,
    closing_targets,
    grip_correction,
    grip_model,
    hold_control,
    hold_posture,
    initial_states,
    press_posture,
    push_control,
    push_force,
    regrip,
    release_control,
    set_state,
    touch_model,
    yielding_hold,
)
from sim.grading import GRADED, beyond_limits, grade, unstable_steps, unstable_trajectories, worst_motion
from sim.grasp_protocol import (
    DEFAULT_PROTOCOL,
    PHASES,
    PUSH_DIRECTIONS,
    PUSH_PHASES,
    GraspProtocol,
    PhaseSteps,
    get_protocol,
)
from sim.hand import CLOSING_STRATEGIES, auto_synergy
from sim.hand_contract import DEFAULT_HAND, HandSpec, get_hand
from sim.kinematics import dof_lever_arms, hand_pose_of_object, motion_from
from sim.objects import get_object
from sim.placement import approach, check_postures, palm_clearance_in, placement_report
from sim.rest import rest_stops, step_increments
from sim.results import GraspResults, TrialRecord
from sim.scene import Scene, hold_gains, load_scene

CHUNK_POSTURES = 32  # bounds rollout memory: 32 x 6 x 500 steps x 80 doubles ~ 61 MB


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
    grasp_protocol: GraspProtocol | str = DEFAULT_PROTOCOL,
    record: bool = False,
    hand: HandSpec | str = DEFAULT_HAND,
) -> GraspResults:
    """Run the grasp test of docs/spec.md §7 for every posture.

    Parameters
    ----------
    object_name : str or path-like
        A key of ``sim.objects.OBJECTS``, or an object folder written by
        :func:`sim.mesh_import.object_from_mesh` (docs/own_object.md).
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
    grasp_protocol : GraspProtocol or str
        Durations, limits and loads (default :data:`~sim.grasp_protocol.DEFAULT_PROTOCOL`), or
        a name of :data:`~sim.grasp_protocol.PROTOCOLS` (``"default"``, ``"reference"``,
        ``"former"``).
    record : bool
        Also return per trial the object's pose in the hand frame over time
        (``GraspResults.records``).
    hand : HandSpec, str or path-like
        The hand that grasps (:func:`sim.hand_contract.get_hand`: a built-in hand's name, a
        hand folder, or a description; docs/hands.md), default the human-like hand.

    Returns
    -------
    GraspResults

    Raises
    ------
    ValueError
        Unknown object (the message lists the known ones), unknown hand or one whose
        description does not hold in its model (``InputError`` naming the field), bad shapes,
        non-finite or non-unit postures (the message names the argument and the offending
        indices), unknown or missing synergy, bad ``n_threads``, ``seed``, ``grasp_protocol``
        or ``record``. All checks happen before any simulation.
    """
    get_object(object_name)
    hand = get_hand(hand)
    p, q = check_postures(obj_p_hand, obj_q_hand)
    names = _check_synergy(synergy, p.shape[0])
    threads = _check_n_threads(n_threads)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    grasp_protocol = get_protocol(grasp_protocol)
    if not isinstance(record, (bool, np.bool_)):
        raise ValueError(f"record must be a bool, got {record!r}")
    return run_trials(load_scene(object_name, hand), p, q, names, seed=int(seed), n_threads=threads,
                      grasp_protocol=grasp_protocol, record=bool(record))  # fmt: skip


@dataclass
class _Outcome:
    """What one trial produced (filled in stage by stage; see :class:`GraspResults`)."""

    reason: str = "ok"
    penetration: float = 0.0
    approach_offset: float = 0.0
    palm_clearance: float = float("inf")
    n_contact: int = 0
    contact_set: tuple[str, ...] = ()
    grip_force: float = float("nan")
    grip_target: float = float("nan")
    close_motion: tuple[float, float] = (float("nan"), float("nan"))
    settle_motion: tuple[float, float] = (float("nan"), float("nan"))
    push_motion: np.ndarray = dataclasses.field(default_factory=lambda: np.full((len(PUSH_DIRECTIONS), 2), np.nan))
    push_time: np.ndarray = dataclasses.field(default_factory=lambda: np.full(len(PUSH_DIRECTIONS), np.nan))
    push_grip: np.ndarray = dataclasses.field(default_factory=lambda: np.full(len(PUSH_DIRECTIONS), -np.inf))
    samples: list[tuple[np.ndarray, list[str], np.ndarray]] = dataclasses.field(default_factory=list)


@dataclass(frozen=True)
class _BatchContext:
    """What every stage of a batched run shares: the scene, the rollout runner and its
    ``MjData`` (one per thread; ``datas[0]`` also serves for single-state reads), the grasp
    protocol and its phases in steps, and whether the motion is recorded."""

    scene: Scene
    runner: rollout.Rollout
    datas: tuple[mujoco.MjData, ...]
    grasp_protocol: GraspProtocol
    steps: PhaseSteps
    record: bool = False

    def rollout(
        self, init: np.ndarray, control: np.ndarray, nstep: int,
        models: mujoco.MjModel | Sequence[mujoco.MjModel] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """States (batch, nstep, nstate) of open-loop rollouts from the states ``init``, and the
        grip at every step (batch, nstep: :func:`sim.contacts.grip_forces`, N; NaN at a step
        with more contacts than the sensor reports); ``control`` is (batch, 1 or nstep, nctrl);
        ``models``: one for all or one per trajectory (same sizes as the scene's), default the
        scene's."""
        if models is None:
            models = self.scene.model
        state, sensordata = self.runner.rollout(
            models if isinstance(models, mujoco.MjModel) else list(models),
            list(self.datas),
            init,
            control,
            control_spec=CONTROL_SPEC,
            nstep=nstep,
            initial_warmstart=np.zeros((init.shape[0], self.scene.model.nv)),
        )
        grip, overflow = grip_forces(self.scene, sensordata)
        grip[overflow] = np.nan
        return state, grip

    @functools.cached_property
    def lever_arms(self) -> np.ndarray:
        """:func:`sim.kinematics.dof_lever_arms` of the scene's model, computed once a batch (the
        pushes check every segment)."""
        return dof_lever_arms(self.scene.model)

    def unstable(self, states: np.ndarray, t0: np.ndarray) -> np.ndarray:
        """:func:`sim.grading.unstable_trajectories` at the protocol's speed limit."""
        return unstable_trajectories(self.scene, states, t0, self.grasp_protocol.max_speed, self.lever_arms)

    def unstable_steps(self, states: np.ndarray, t0: np.ndarray) -> np.ndarray:
        """:func:`sim.grading.unstable_steps` at the protocol's speed limit."""
        return unstable_steps(self.scene, states, t0, self.grasp_protocol.max_speed, self.lever_arms)


def run_trials(
    scene: Scene,
    obj_p_hand: np.ndarray,
    obj_q_hand: np.ndarray,
    synergy: np.ndarray,
    *,
    seed: int = 0,
    n_threads: int = 1,
    chunk_postures: int = CHUNK_POSTURES,
    grasp_protocol: GraspProtocol = DEFAULT_PROTOCOL,
    record: bool = False,
) -> GraspResults:
    """Grasp test on an already compiled :class:`~sim.scene.Scene` with validated inputs.

    :func:`evaluate_postures` is the public entry point; this one exists so that tests and
    benchmarks can run the protocol on a modified scene (e.g. absurd gains, to check that an
    unstable trial is reported rather than raised). The hand is the scene's
    (``load_scene(object_name, hand)``).
    """
    n = obj_p_hand.shape[0]
    scene = protocol_scene(scene, grasp_protocol)
    model = scene.model
    steps = PhaseSteps.of(grasp_protocol, model.opt.timestep)
    datas = tuple(mujoco.MjData(model) for _ in range(n_threads))
    order = np.random.default_rng(seed).permutation(n)

    p = obj_p_hand.copy()
    outcomes = [_Outcome() for _ in range(n)]
    for i in range(n):
        out = outcomes[i]
        out.penetration, out.n_contact = placement_report(scene, datas[0], p[i], obj_q_hand[i])
        if out.penetration > grasp_protocol.penetration_limit and grasp_protocol.approach:
            p[i], out.approach_offset, depth = approach(scene, datas[0], p[i], obj_q_hand[i], grasp_protocol)
            out.n_contact = placement_report(scene, datas[0], p[i], obj_q_hand[i])[1]
            if depth > 0.0:
                out.reason = "penetration"
        elif out.penetration > grasp_protocol.penetration_limit:
            out.reason = "penetration"
        out.palm_clearance = palm_clearance_in(scene, datas[0])
    closed_with = np.array([_resolve_synergy(s, o.palm_clearance, scene.hand) for s, o in zip(synergy, outcomes)],
                           dtype=object)

    runner = rollout.Rollout(nthread=n_threads if n_threads > 1 else 0)
    try:
        batch = _BatchContext(scene, runner, datas, grasp_protocol, steps, record)
        live = order[[outcomes[i].reason == "ok" for i in order]]
        for start in range(0, live.size, chunk_postures):
            idx = live[start : start + chunk_postures]
            init = initial_states(scene, p[idx], obj_q_hand[idx], datas[0])
            for k, out in _run_chunk(batch, init, p[idx], obj_q_hand[idx], closed_with[idx]).items():
                out.penetration = outcomes[idx[k]].penetration
                out.approach_offset = outcomes[idx[k]].approach_offset
                out.palm_clearance = outcomes[idx[k]].palm_clearance
                outcomes[idx[k]] = out
    finally:
        runner.close()
    return _results(scene, outcomes, synergy, closed_with, grasp_protocol, steps, seed, n_threads, record)


def _results(
    scene: Scene,
    outcomes: list[_Outcome],
    synergy: np.ndarray,
    closed_with: np.ndarray,
    grasp_protocol: GraspProtocol,
    steps: PhaseSteps,
    seed: int,
    n_threads: int,
    record: bool,
) -> GraspResults:
    reason = np.array([o.reason for o in outcomes], dtype=str)
    settle = np.array([o.settle_motion for o in outcomes], dtype=np.float64).reshape(-1, 2)
    push = np.array([o.push_motion for o in outcomes], dtype=np.float64).reshape(-1, len(PUSH_DIRECTIONS), 2)
    worst = worst_motion(settle, push, grasp_protocol)
    worst[~np.isin(reason, GRADED)] = np.nan
    records = None
    if record:
        records = tuple(
            TrialRecord(
                time=np.concatenate([s[0] for s in o.samples]) if o.samples else np.zeros(0),
                phase=np.array([ph for s in o.samples for ph in s[1]], dtype=str),
                hand_p_obj=np.concatenate([s[2][:, :3] for s in o.samples]) if o.samples else np.zeros((0, 3)),
                hand_q_obj=np.concatenate([s[2][:, 3:] for s in o.samples]) if o.samples else np.zeros((0, 4)),
            )
            for o in outcomes
        )
    dt = float(scene.model.opt.timestep)
    return GraspResults(
        object_name=scene.name,
        success=reason == "ok",
        reason=reason,
        displacement=worst[:, 0],
        rotation=worst[:, 1],
        n_contact_bodies=np.array([o.n_contact for o in outcomes], dtype=np.int64),
        penetration=np.array([o.penetration for o in outcomes], dtype=np.float64),
        synergy=synergy.astype(str),
        closed_with=closed_with.astype(str),
        palm_clearance=np.array([o.palm_clearance for o in outcomes], dtype=np.float64),
        close_displacement=np.array([o.close_motion[0] for o in outcomes], dtype=np.float64),
        close_rotation=np.array([o.close_motion[1] for o in outcomes], dtype=np.float64),
        settle_displacement=settle[:, 0],
        settle_rotation=settle[:, 1],
        push_displacement=push[:, :, 0],
        push_rotation=push[:, :, 1],
        push_time=np.array([o.push_time for o in outcomes], dtype=np.float64).reshape(-1, len(PUSH_DIRECTIONS)),
        push_grip_force=np.array([np.where(np.isneginf(o.push_grip), np.nan, o.push_grip) for o in outcomes],
                                 dtype=np.float64).reshape(-1, len(PUSH_DIRECTIONS)),
        grip_force=np.array([o.grip_force for o in outcomes], dtype=np.float64),
        grip_force_target=np.array([o.grip_target for o in outcomes], dtype=np.float64),
        contact_set=tuple(o.contact_set for o in outcomes),
        contact_class=np.array([contact_class(o.contact_set, scene.hand) for o in outcomes], dtype=str),
        approach_offset=np.array([o.approach_offset for o in outcomes], dtype=np.float64),
        records=records,
        meta={
            "object": scene.object_argument,
            "protocol": dataclasses.asdict(grasp_protocol),
            "steps": dataclasses.asdict(steps),
            "timestep": dt,
            "obj_com": scene.obj_com.tolist(),
            "obj_mass": scene.obj_mass,
            "n_threads": n_threads,
            "seed": seed,
        },
    )


def protocol_scene(scene: Scene, grasp_protocol: GraspProtocol) -> Scene:
    """The scene as ``grasp_protocol`` runs it: ``scene`` itself, or a copy with the protocol's
    friction scale, time step (:meth:`GraspProtocol.step_on`), contact model and hold."""
    p = grasp_protocol
    step = p.step_on(scene.model.opt.timestep, scene.name)
    options = (p.contact_timeconst, p.contact_dampratio, p.impratio, p.noslip_iterations,
               p.hold_stiffness, p.hold_damping, p.hold_turn_damping)
    if p.friction_scale == 1.0 and step == scene.model.opt.timestep and all(option is None for option in options):
        return scene
    model = scene.model.__copy__()
    model.geom_friction[:, 0] *= p.friction_scale
    model.opt.timestep = step
    if p.contact_timeconst is not None:
        model.geom_solref[:, 0] = p.contact_timeconst
    if p.contact_dampratio is not None:
        model.geom_solref[:, 1] = p.contact_dampratio
    if p.impratio is not None:
        model.opt.impratio = p.impratio
    if p.noslip_iterations is not None:
        model.opt.noslip_iterations = p.noslip_iterations
    if any(x is not None for x in (p.hold_stiffness, p.hold_damping, p.hold_turn_damping)):
        model.actuator_gainprm[scene.hold_act, :3] = hold_gains(scene.hold_inertia, p.hold_stiffness,
                                                                p.hold_turn_stiffness, p.hold_damping,
                                                                p.hold_turn_damping)
    return dataclasses.replace(scene, model=model)


def _resolve_synergy(name: str, palm_clearance: float, hand: HandSpec) -> str:
    """The synergy a posture closes with: ``name``, or for ``"auto"`` the one its palm clearance
    chooses (:func:`sim.hand.auto_synergy`)."""
    return auto_synergy(palm_clearance, hand) if name == "auto" else name


def as_auto(results: GraspResults, obj_p_hand: ArrayLike, obj_q_hand: ArrayLike, *,
            n_threads: int | None = None, hand: HandSpec | str = DEFAULT_HAND) -> GraspResults:
    """The results ``"auto"`` gives on the postures ``results`` were run on, from those results.

    An ``"auto"`` trial that closes with the synergy a posture was run with is that trial,
    bitwise (``auto`` chooses from the palm clearance at placement, which ``results`` holds):
    only the postures for which :func:`sim.hand.auto_synergy` chooses otherwise are simulated,
    with the protocol and seed recorded in ``results.meta``. Every field then equals a full
    ``"auto"`` run's (``synergy`` reads ``"auto"``). ``hand`` is the hand ``results`` were run
    with (default the human-like hand).
    """
    hand = get_hand(hand)
    p, q = check_postures(obj_p_hand, obj_q_hand)
    if p.shape[0] != len(results):
        raise ValueError(f"obj_p_hand: expected the {len(results)} postures of results, got {p.shape[0]}")
    auto = np.array([_resolve_synergy("auto", c, hand) for c in results.palm_clearance], dtype=str)
    other = auto != results.closed_with
    merged = results
    if other.any():
        # an imported object is named by its folder (results of before the key: by its name)
        rerun = evaluate_postures(results.meta.get("object", results.object_name), p[other], q[other], synergy="auto",
                                  seed=results.meta["seed"],
                                  n_threads=n_threads, grasp_protocol=GraspProtocol.from_dict(results.meta["protocol"]),
                                  hand=hand)  # fmt: skip
        merged = results.with_rows(other, rerun)
    return dataclasses.replace(merged, synergy=np.full(len(results), "auto"))


def _close(
    batch: _BatchContext,
    init: np.ndarray,
    obj_p_hand: np.ndarray,
    obj_q_hand: np.ndarray,
    synergy: np.ndarray,
    *,
    through_settle: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[mujoco.MjModel]]:
    """Close the fingers on the held object (postures with initial states ``init``), each with
    its synergy's constant targets (``synergy``: ``"precision"`` or ``"power"``, ``"auto"``
    already resolved).

    With ``close_strength < 1`` or a guarded close the close runs in rollouts of
    ``steps.touch_check`` steps, after each of which every servo whose joint moves a body
    touching the object keeps ``close_strength`` of its force limit from then on
    (:func:`sim.controls.touch_model`), or with ``touch_response="stop"`` stops there,
    pressing with that fraction of its force limit at the full stiffness of its servo
    (:func:`sim.controls.press_posture`).

    Returns (the synergy's servo targets (n, n_servos), the states of the rollout (n, steps,
    state), unstable flags, per trial the model the grip starts from: the one the close ended
    with, or after a guarded close every servo at ``close_strength`` of its force limits, so
    that the grip scales every digit alike, including one that joins only as the object moves).
    With ``through_settle`` the rollout goes on, with the synergy's targets and those models,
    through the grip, release and settle (the grip is then not reset, so the trajectory is not
    cut), and its last states are the post-settle ones.
    """
    scene, steps, grasp_protocol = batch.scene, batch.steps, batch.grasp_protocol
    p, q, release, n = obj_p_hand, obj_q_hand, grasp_protocol.release, len(synergy)
    final = np.stack([closing_targets(scene, s) for s in synergy])
    ctrl = np.stack([hold_control(scene, final[j], 1.0, p[j], q[j], release) for j in range(n)])
    ctrl = np.repeat(ctrl[:, None], steps.close, axis=1)
    if through_settle:
        tail = np.stack([release_control(scene, final[j], p[j], q[j], steps, release) for j in range(n)])
        ctrl = np.concatenate([ctrl, tail], axis=1)
    models = [scene.model] * n
    if grasp_protocol.close_strength == 1.0 and grasp_protocol.touch_response == "yield":
        states, _ = batch.rollout(init, ctrl, ctrl.shape[1])
    else:
        strength, stop = grasp_protocol.close_strength, grasp_protocol.touch_response == "stop"
        moved = actuated_bodies(scene)
        touched = np.zeros((n, scene.hand_act.size), dtype=bool)
        data, pieces, start = batch.datas[0], [], init
        for first in range(0, steps.close, steps.touch_check):
            nstep = min(steps.touch_check, steps.close - first)
            piece, _ = batch.rollout(start, ctrl[:, first : first + nstep], nstep, models=None if stop else models)
            pieces.append(piece)
            start = piece[:, -1]
            for k in range(n):
                set_state(scene, data, start[k], ctrl[k, first + nstep - 1])  # contacts depend on positions only
                bodies = scene.model.geom_bodyid[hand_object_contacts(scene, data)[1]]
                now = touched[k] | moved[:, bodies].any(axis=1)
                if (now != touched[k]).any():
                    if stop:
                        new = now & ~touched[k]
                        ctrl[k, first + nstep : steps.close][:, scene.hand_act[new]] = press_posture(
                            scene, data, new, final[k], strength)[new]
                    else:
                        models[k] = touch_model(scene, now, strength)
                    touched[k] = now
        if stop:
            models = [touch_model(scene, np.ones(scene.hand_act.size, dtype=bool), strength)] * n
        if through_settle:
            pieces.append(batch.rollout(start, ctrl[:, steps.close :], ctrl.shape[1] - steps.close, models=models)[0])
        states = np.concatenate(pieces, axis=1)
    return final, states, batch.unstable(states, init[:, 0]), models


def _grip_and_release(
    batch: _BatchContext, closed: np.ndarray, targets: np.ndarray, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray,
    closing: Sequence[mujoco.MjModel],
) -> tuple[list[mujoco.MjModel], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Grip, release and settle with the human-range grip, from end-of-close states (reached with
    the models ``closing``, one per trial).

    Returns (per trial the grip's model, :func:`sim.controls.grip_model`, for the grip, release
    and settle, with ``grip_hold="damper"`` rolled out with its hold yielding
    (:func:`sim.controls.yielding_hold`), and with ``grip_control="follow"`` its force limits as
    the settle left them; states of every step (n, steps, nstate); unstable flags; per trial the
    grip force target, N, and the grasp's lever ratio, :func:`sim.contacts.grasp_lever_ratio`).
    """
    scene, data, grasp_protocol = batch.scene, batch.datas[0], batch.grasp_protocol
    p, q, release = obj_p_hand, obj_q_hand, grasp_protocol.release
    follow = grasp_protocol.grip_control == "follow"
    models, wanted, levers = [], [], []
    for k in range(closed.shape[0]):
        set_state(dataclasses.replace(scene, model=closing[k]), data, closed[k],
                  hold_control(scene, targets[k], 1.0, p[k], q[k], release))
        levers.append(grasp_lever_ratio(scene, data))
        wanted.append(grasp_protocol.grip_force_target(scene.obj_mass, scene.obj_friction, levers[-1]))
        models.append(grip_model(scene, closing[k], data, wanted[-1]))
        if follow and models[-1] is scene.model:  # its force limits will change
            models[-1] = scene.model.__copy__()
    control = np.stack([release_control(scene, targets[k], p[k], q[k], batch.steps, release)
                        for k in range(len(models))])  # fmt: skip
    held = [yielding_hold(scene, m) for m in models] if grasp_protocol.grip_hold == "damper" else models
    if follow:
        states = _followed_grip(batch, closed, control, held, np.array(wanted))
        for model, rolled in zip(models, held):
            model.actuator_forcerange[:] = rolled.actuator_forcerange
    else:
        states, _ = batch.rollout(closed, control, control.shape[1], models=held)
    return models, states, batch.unstable(states, closed[:, 0]), np.array(wanted), np.array(levers)


def _followed_grip(batch: _BatchContext, init: np.ndarray, control: np.ndarray, models: Sequence[mujoco.MjModel],
                   wanted: np.ndarray) -> np.ndarray:
    """States (n, steps, nstate) of the grip, release and settle (``control``) of a grip that
    follows its target ``wanted`` (n,: N): rollouts of ``steps.grip_check`` steps, after each of
    which a trial's finger force limits in its own model (``models``, changed in place) are
    scaled by :func:`sim.controls.grip_correction` of its mean grip over those steps, at most to
    the hand's full strength."""
    scene, check, band = batch.scene, batch.steps.grip_check, batch.grasp_protocol.grip_band
    full = scene.model.actuator_forcerange[scene.hand_act]
    pieces, start = [], init
    for first in range(0, control.shape[1], check):
        nstep = min(check, control.shape[1] - first)
        piece, grips = batch.rollout(start, control[:, first : first + nstep], nstep, models=models)
        pieces.append(piece)
        start = piece[:, -1]
        for k, factor in enumerate(grip_correction(_mean_grip(grips), wanted, band)):
            if factor != 1.0:
                limits = models[k].actuator_forcerange
                limits[scene.hand_act] = np.clip(limits[scene.hand_act] * factor, full[:, :1], full[:, 1:])
    return np.concatenate(pieces, axis=1)


def _mean_grip(grips: np.ndarray) -> np.ndarray:
    """Mean over its steps (the last axis) of each row's grip, NaN steps left out (all NaN: NaN)."""
    read = np.isfinite(grips)
    with np.errstate(invalid="ignore"):
        return np.where(read, grips, 0.0).sum(axis=-1) / read.sum(axis=-1)


def _phase_labels(first: int, nstep: int, steps: PhaseSteps) -> list[str]:
    """Phase label of each step ``first + 1 .. first + nstep`` of the close/grip/release/settle."""
    bounds = np.cumsum([steps.close, steps.grip, steps.release, steps.settle])
    k = np.searchsorted(bounds, np.arange(first + 1, first + nstep + 1), side="left")
    return [PHASES[min(int(j), 3)] for j in k]


def _run_chunk(
    batch: _BatchContext, init: np.ndarray, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, synergy: np.ndarray
) -> dict[int, _Outcome]:
    """Close, grip, release, settle and push the postures of one chunk; outcome per row."""
    scene, steps, grasp_protocol, record = batch.scene, batch.steps, batch.grasp_protocol, batch.record
    p, q = obj_p_hand, obj_q_hand
    model = scene.model
    nq = model.nq
    n = len(synergy)
    out = {k: _Outcome() for k in range(n)}
    placed = hand_pose_of_object(scene, init[:, 1 : 1 + nq])
    dt = model.opt.timestep

    def sample(k: int, first: int, states: np.ndarray, labels: list[str] | str) -> None:
        """Keep every ``stride``-th step of ``states`` (steps ``first + 1 ..``) for the record."""
        if not record:
            return
        step = np.arange(first + 1, first + 1 + states.shape[0])
        keep = step % steps.stride == 0
        names = [labels] * int(keep.sum()) if isinstance(labels, str) else [x for x, kk in zip(labels, keep) if kk]
        out[k].samples.append((step[keep] * dt, names, hand_pose_of_object(scene, states[keep, 1 : 1 + nq])))

    if record:
        for k in range(n):
            out[k].samples.append((np.zeros(1), ["close"], placed[k : k + 1]))
    grip, closing, bad, models = _close(batch, init, p, q, synergy, through_settle=not grasp_protocol.human_grip)
    settled = closing[:, -1].copy()  # a copy: the grip writes the settled state here, not into the close's record
    parts = [[(0, traj)] for traj in closing]
    del closing
    ok = np.flatnonzero(~bad)
    push_targets: dict[int, float] = {}  # per trial: the followed grip's target in the pushes, N
    reaction = push_force(scene, grasp_protocol.push_load)
    if grasp_protocol.human_grip and ok.size:
        grip_models, trajs, bad_grip, wanted, levers = _grip_and_release(batch, settled[ok], grip[ok], p[ok], q[ok],
                                                                         [models[k] for k in ok])
        bad[ok] |= bad_grip
        for j, k in enumerate(ok):
            models[k] = grip_models[j]
            out[k].grip_target = float(wanted[j])
            # the contact sensor sums the squeeze and the push's reaction: the squeeze is what follows
            push_targets[k] = grasp_protocol.grip_force_target(scene.obj_mass, scene.obj_friction, levers[j],
                                                               grasp_protocol.push_load) + reaction
            parts[k].append((steps.close, trajs[j]))
            settled[k] = trajs[j, -1]
        del trajs
    release_start = steps.close + steps.grip
    reference = _judged_reference(scene, placed, parts, release_start, grasp_protocol)
    for k in range(n):
        if not bad[k]:
            close_pose = hand_pose_of_object(scene, parts[k][0][1][: steps.close, 1 : 1 + nq])
            out[k].close_motion = tuple(float(m.max()) for m in motion_from(scene, placed[k], close_pose))
        motion = []
        for first, traj in parts[k]:
            sample(k, first, traj, _phase_labels(first, traj.shape[0], steps))
            after = np.arange(first + 1, first + 1 + traj.shape[0]) > release_start
            if after.any() and not bad[k]:
                motion.append(motion_from(scene, reference[k], hand_pose_of_object(scene, traj[after, 1 : 1 + nq])))
        if motion:
            out[k].settle_motion = (
                float(max(m[0].max() for m in motion)),
                float(max(m[1].max() for m in motion)),
            )
    del parts

    held = []
    data = batch.datas[0]
    for k in range(n):
        if bad[k]:
            out[k].reason = "unstable"
            continue
        gripping = scene if models[k] is model else dataclasses.replace(scene, model=models[k])
        set_state(gripping, data, settled[k], hold_control(scene, grip[k], 0.0, p[k], q[k], grasp_protocol.release))
        out[k].contact_set = touching_parts(scene, data)
        out[k].n_contact = len(out[k].contact_set)
        out[k].grip_force = normal_force(gripping, data)
        if gripping is not scene:
            grip[k] = hold_posture(scene, data)
        if out[k].n_contact < grasp_protocol.min_contact_bodies:
            out[k].reason = "no_contact"
        elif grasp_protocol.stop_failed and grasp_protocol.reference != "settle" and beyond_limits(
                out[k].settle_motion, grasp_protocol):
            out[k].reason = "slip"
        else:
            held.append(k)
    if held:
        _push(batch, np.array(held), settled, grip, p, q, reference, push_targets, out, sample)
    return _drop_unstable_motion(out)


def _judged_reference(
    scene: Scene, placed: np.ndarray, parts: list[list[tuple[int, np.ndarray]]], release_start: int,
    grasp_protocol: GraspProtocol,
) -> np.ndarray:
    """Per trial the object's pose in the hand frame (n, 7) that the release, settle and pushes are
    judged from: the placement (``placed``), or with ``reference="release"`` the pose after
    ``release_start`` steps, found in the trial's rollouts ``parts`` (first step, states)."""
    if grasp_protocol.reference != "release":
        return placed
    nq = scene.model.nq
    reference = placed.copy()
    for k, trial in enumerate(parts):
        for first, traj in trial:
            if first < release_start <= first + traj.shape[0]:
                reference[k] = hand_pose_of_object(scene, traj[release_start - first - 1, 1 : 1 + nq])
    return reference


def _push(
    batch: _BatchContext,
    held: np.ndarray,
    settled: np.ndarray,
    grip: np.ndarray,
    obj_p_hand: np.ndarray,
    obj_q_hand: np.ndarray,
    reference: np.ndarray,
    push_targets: dict[int, float],
    out: dict[int, _Outcome],
    sample: Callable[[int, int, np.ndarray, list[str] | str], None],
) -> None:
    """The six pushes of the trials ``held`` (rows of the chunk) from their post-settle states,
    in segments of ``steps.segment``; grades each trial into ``out``.

    With ``grip_control="follow"`` the segments are at most ``steps.grip_check`` long, and after
    each the servo targets of a push whose mean grip over it strayed from its target
    (``push_targets``, per trial, N) are changed by :func:`sim.controls.regrip` with
    :func:`sim.controls.grip_correction`.

    With ``grasp_protocol.stop_failed`` a trial leaves after the segment in which a push broke
    the motion limits or went unstable; with ``stop_at_rest`` a push ends at the step at which
    it is decided (:func:`sim.rest.rest_stops`); the others run every segment to the end.
    """
    scene, steps, grasp_protocol, record = batch.scene, batch.steps, batch.grasp_protocol, batch.record
    p, q = obj_p_hand, obj_q_hand
    model = scene.model
    nq = model.nq
    n6 = len(PUSH_DIRECTIONS)
    push_ctrl = {int(k): push_control(scene, grip[k], p[k], q[k], grasp_protocol.push_load) for k in held}
    push_ref = reference
    if grasp_protocol.reference == "settle":
        push_ref = hand_pose_of_object(scene, settled[:, 1 : 1 + nq])
    state = {int(k): np.repeat(settled[k][None], n6, axis=0) for k in held}
    pose = {int(k): np.repeat(hand_pose_of_object(scene, settled[k, 1 : 1 + nq])[None], n6, axis=0) for k in held}
    rested = {int(k): np.zeros(n6, dtype=np.int64) for k in held}
    t_push = steps.close + steps.grip + steps.release + steps.settle
    live = [(int(k), d) for k in held for d in range(n6)]  # pushes still running
    pieces = {int(k): [[] for _ in range(n6)] for k in held} if record else {}
    follow = grasp_protocol.grip_control == "follow"
    segment = min(steps.segment, steps.grip_check) if follow else steps.segment
    for start in range(0, steps.push, segment):
        nstep = min(segment, steps.push - start)
        init = np.stack([state[k][d] for k, d in live])
        trajs, grips = batch.rollout(init, np.stack([push_ctrl[k][d] for k, d in live])[:, None], nstep)
        poses = hand_pose_of_object(scene, trajs[:, :, 1 : 1 + nq])
        with np.errstate(invalid="ignore"):
            disp, ang = motion_from(scene, push_ref[[k for k, _ in live]][:, None], poses)
        kept, decided = np.full(len(live), nstep), np.zeros(len(live), dtype=bool)
        if grasp_protocol.stop_at_rest:
            moved, turned = step_increments(scene, np.stack([pose[k][d] for k, d in live]), poses)
            kept, run, decided = rest_stops(moved, turned, disp, ang, np.array([rested[k][d] for k, d in live]), start,
                                            steps, grasp_protocol, model.opt.timestep)  # fmt: skip
        bad_steps = batch.unstable_steps(trajs, init[:, 0])
        ended = set()
        for j, (k, d) in enumerate(live):
            o, last = out[k], kept[j] - 1
            if record:
                pieces[k][d].append(trajs[j, : kept[j]])
            state[k][d], pose[k][d] = trajs[j, last], poses[j, last]
            o.push_time[d] = (start + kept[j]) * model.opt.timestep
            if bad_steps[j, : kept[j]].any():
                o.reason = "unstable"
                continue
            o.push_motion[d] = np.fmax(o.push_motion[d], [disp[j, : kept[j]].max(), ang[j, : kept[j]].max()])
            o.push_grip[d] = np.maximum(o.push_grip[d], grips[j, : kept[j]].max())  # a step's NaN (unknown) stays
            if grasp_protocol.stop_at_rest:
                rested[k][d] = run[j]
                if decided[j]:
                    ended.add((k, d))
        if follow:
            wanted = np.array([push_targets[k] for k, _ in live])
            kept_grips = np.where(np.arange(nstep) < kept[:, None], grips, np.nan)
            factors = grip_correction(_mean_grip(kept_grips), wanted, grasp_protocol.grip_band)
            for j in np.flatnonzero(factors != 1.0):
                k, d = live[j]
                row = push_ctrl[k][d]
                row[scene.hand_act] = regrip(scene, state[k][d][1 + scene.finger_qpos_adr], row[scene.hand_act],
                                             float(factors[j]))
        if grasp_protocol.stop_failed:
            for k in {k for k, _ in live}:
                if out[k].reason == "ok" and beyond_limits(
                        worst_motion(out[k].settle_motion, out[k].push_motion, grasp_protocol), grasp_protocol):
                    out[k].reason = "slip"
        # an unstable trial's verdict is final; with stop_failed so is a slip
        live = [(k, d) for k, d in live if out[k].reason == "ok" and (k, d) not in ended]
        del trajs, poses
        if not live:
            break
    for k, per_push in pieces.items():
        for d in range(n6):
            if per_push[d]:
                sample(k, t_push, np.concatenate(per_push[d]), PUSH_PHASES[d])
    data = batch.datas[0]
    for k in (int(k) for k in held):
        o = out[k]
        if o.reason != "ok":
            continue
        counts = []
        for d in range(n6):
            set_state(scene, data, state[k][d], push_ctrl[k][d])
            counts.append(len(touching_parts(scene, data)))
        o.reason = grade(o.settle_motion, o.push_motion, counts, grasp_protocol)


def _drop_unstable_motion(out: dict[int, _Outcome]) -> dict[int, _Outcome]:
    """An unstable trial's motion measures are meaningless: NaN."""
    for o in out.values():
        if o.reason == "unstable":
            o.close_motion = o.settle_motion = (float("nan"), float("nan"))
            o.push_motion[:] = np.nan
            o.push_grip[:] = np.nan
    return out


def close_hand(
    object_name: str,
    obj_p_hand: ArrayLike,
    obj_q_hand: ArrayLike,
    synergy: str,
    grasp_protocol: GraspProtocol | str = DEFAULT_PROTOCOL,
    hand: HandSpec | str = DEFAULT_HAND,
) -> tuple[Scene, mujoco.MjData]:
    """Scene and data after the close, grip, release and settle of one posture, as the test
    runs them, with ``hand`` (default the human-like hand).

    For inspection and rendering (``scripts/show_grasp.py``); the grasp test itself batches
    these phases inside :func:`run_trials`.
    """
    p, q = check_postures(obj_p_hand, obj_q_hand)
    grasp_protocol = get_protocol(grasp_protocol)
    scene = protocol_scene(load_scene(object_name, hand), grasp_protocol)
    steps = PhaseSteps.of(grasp_protocol, scene.model.opt.timestep)
    data = mujoco.MjData(scene.model)
    (name,) = _check_synergy(synergy, 1)
    placement_report(scene, data, p[0], q[0])
    name = _resolve_synergy(name, palm_clearance_in(scene, data), scene.hand)
    init = initial_states(scene, p, q, data)
    runner = rollout.Rollout(nthread=0)
    try:
        batch = _BatchContext(scene, runner, (data,), grasp_protocol, steps)
        targets, states, _, (closing,) = _close(batch, init, p, q, np.array([name]),
                                                through_settle=not grasp_protocol.human_grip)
        last = states[:, -1]
        if grasp_protocol.human_grip:
            (closing,), states, _, _, _ = _grip_and_release(batch, last, targets, p, q, [closing])
            last = states[:, -1]
        scene = dataclasses.replace(scene, model=closing)
    finally:
        runner.close()
    set_state(scene, data, last[0], hold_control(scene, targets[0], 0.0, p[0], q[0], grasp_protocol.release))
    return scene, data
