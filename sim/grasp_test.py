"""The physical grasp test of SPEC §7, batched with ``mujoco.rollout``.

Protocol for one posture (``obj_p_hand``, ``obj_q_hand``: the hand frame in the object frame),
with the durations, limits and loads of a :class:`GraspProtocol` (defaults: the module
constants below). :data:`REFERENCE_PROTOCOL` (by name ``"reference"``) runs all the steps below,
SPEC §7 made precise (issue 9); :data:`DEFAULT_PROTOCOL` (``"default"``) establishes the same
criteria more cheaply, stopping a trial once it has failed (issue 12); :data:`FORMER_PROTOCOL` (``"former"``) is the test the project
used before it, kept for comparison: weld hold dropped at once after the close, no grip phase,
the actuators' full squeeze, motion judged from the post-settle pose.

0. *Placement* (t = 0): the object sits at rest at the world origin (world frame = object
   frame) on a free joint; the hand's free joint and its mocap body are put at the posture;
   fingers at the ``open`` synergy; global gravity 0 (object gravity off, the hand hangs on its
   weld). The object's pose relative to the hand now is the *reference* of every motion
   measure.
1. ``penetration`` if the deepest hand–object contact is deeper than
   :data:`PENETRATION_LIMIT` (2 mm). With ``approach=True`` such a posture is first backed off
   along the hand's −z in steps of ``approach_step`` until it penetrates no more (at most
   ``approach_max``), and that placement is tested (``GraspResults.approach_offset``).
2. *Close* (:data:`CLOSE_TIME`): the finger servos get the closing strategy's targets
   (``sim.hand``; ``"auto"`` picks the pinch or the wrap from the object's
   :func:`palm_clearance` at placement) while the hold
   (``sim.scene``: the weld ``object_hold`` for ``release="drop"``, six spring-dampers for
   ``"ramp"``) keeps the object at its placed pose, as the other hand of a person would; force
   limits make the fingers stop on contact.
3. *Grip* (:data:`GRIP_TIME`, still held; ``human_grip``): the squeeze is set to a human
   range. At the end of the close the fingers press with their force limits; the total normal
   force ``N_close`` is read and the rest of the trial runs on a copy of the model whose
   finger-servo force limits are ``N_grip / N_close`` times lower, so the fingers keep closing
   onto the object and press with about ``N_grip``:
   ``grip_margin * grip_load * m g / friction * (1 + lever_ratio) + grip_floor`` — what the
   expected push (``grip_load``, default the test's m g) needs through friction, as a force and as a moment about the contacts
   (:func:`grasp_lever_ratio`), times a safety margin, plus a floor (:data:`GRIP_MARGIN`,
   :data:`GRIP_FLOOR`).
4. *Release* (:data:`RELEASE_TIME`): the hold's strength is ramped linearly from 1 to 0, so a
   balanced grasp takes the object over without a jolt (``release="drop"``: the weld is
   switched off at once). *Settle* (:data:`SETTLE_TIME`): the hand alone holds it.
   ``no_contact`` if then fewer than :data:`MIN_CONTACT_BODIES` hand bodies touch it.
5. *Push*: six rollouts from the post-settle state, each pushing the object's centre of mass
   with ``push_load * m g`` (:data:`PUSH_LOAD`) along world +x, −x, +y, −y, +z, −z for
   :data:`PUSH_TIME` while the servos keep their targets; after a human-range grip these hold
   the settled posture with the set grip as preload (:func:`_hold_posture`).
6. ``ok`` (:func:`grade`) when, at every step from the start of the release through the end
   of each push, the object's centre of mass stays within :data:`MAX_DISPLACEMENT` (2 cm,
   inclusive) and its orientation within :data:`MAX_ROTATION` (15°, inclusive; angle
   ``2 acos|w|``) of its pose relative to the hand at placement (``reference="placement"``;
   with ``"settle"``, at every push step from the post-settle pose), and at the end of every
   push at least
   :data:`MIN_CONTACT_BODIES` hand bodies touch it; else ``slip`` (motion) or
   ``lost_contact`` (contacts).

*Stopping failed trials* (``stop_failed``, the default protocol): a trial whose release and
settle already broke a motion limit is graded ``slip`` without pushes, and the pushes run in
segments of ``segment_time`` (each a rollout from where the last ended) after each of which a
trial that broke a limit in any push leaves (``slip``). The motion limits hold over the running
maximum, so such a trial could not have passed; only its failure reason can differ from the
reference's, when it would have gone ``unstable`` later. Its motion measures cover the steps run.

Per trial the results also hold the motion of the release + settle and of each push
separately, the total normal force after the settle (``grip_force``), the final contact set
(after the settle) as digits and pads and its class (:func:`contact_class`), and with
``record=True`` the object's pose in the hand frame over time at :data:`RECORD_RATE`.

A trial whose simulation produces a non-finite number, a MuJoCo reset (the simulation time
jumps back, which is how MuJoCo reacts to a diverging solver) or a material point faster than
:data:`MAX_SPEED` (m/s) fails ``unstable``; the others in the batch are unaffected. Speeds are
compared as point speeds, not raw ``qvel``: an angular rate is multiplied by the distance of the
farthest geometry from its axis (:func:`dof_lever_arms`).

Every trajectory starts from a complete state (the full physics state, zero solver warm start)
and runs alone on one ``MjData``, so a posture's result does not depend on its position in a
batch, on the chunking or on the number of threads (tests check bitwise equality).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import ArrayLike

from graspaff.rotations import as_positions, as_unit_quaternions
from sim.hand import (
    CLOSING_STRATEGIES,
    auto_synergy,
    synergy_vector,
)
from sim.objects import get_object
from sim.results import CONTACT_PARTS, GraspResults, TrialRecord
from sim.scene import Scene, load_scene

PENETRATION_LIMIT = 0.002
MAX_DISPLACEMENT = 0.02
MAX_ROTATION = float(np.deg2rad(15.0))
PUSH_LOAD = 1.0  # push force in units of the object's weight m g
MIN_CONTACT_BODIES = 2
GRIP_MARGIN = 1.5  # safety factor of the grip over the least that holds the push (10-40 % in people, plus the floor)
GRIP_MIN_SPREAD = 0.01  # m: the least lever of a grasp's contacts against a turning load
GRIP_FLOOR = 5.0  # N: the least a person squeezes even a featherweight object with
CLOSE_TIME = 0.8
GRIP_TIME = 0.2  # of the placement protocol; the former protocol has no grip phase
RELEASE_TIME = 0.2  # of the placement protocol's ramp
SETTLE_TIME = 0.2
PUSH_TIME = 1.0
RECORD_RATE = 50.0  # Hz of the recorded hand_p_obj / hand_q_obj
APPROACH_STEP = 0.001
APPROACH_MAX = 0.05
PALM_RAYS = 5  # per side of the palm clearance's ray grid: 2 cm apart along the palm, 1.25 cm across
# m from the palm's wrist and finger ends, and from its sides: a ray at a side edge meets what a
# pinch passes beside (the hammer's head, 1-6 mm from the palm's corner in 8-15 % of the hammer's
# pinches), while a wrapped handle or a plate lies across the middle of the palm
PALM_RAY_INSET = (0.005, 0.015)
MAX_SPEED = 50.0  # m/s of any material point: far beyond any grasping motion (a flung spoon: 3 m/s)
GRAVITY = 9.81
CHUNK_POSTURES = 32  # bounds rollout memory: 32 x 6 x 500 steps x 80 doubles ~ 61 MB

PUSH_DIRECTIONS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64
)
PUSH_PHASES = ("push_+x", "push_-x", "push_+y", "push_-y", "push_+z", "push_-z")
PHASES = ("close", "grip", "release", "settle", *PUSH_PHASES)
"""Phase labels of the recorded samples, in protocol order."""
RELEASE_MODES = ("ramp", "drop")
GRADED = ("ok", "slip", "lost_contact")  # the verdicts of trials whose motion was judged
REFERENCES = ("placement", "settle")

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CONTROL = (
    mujoco.mjtState.mjSTATE_CTRL.value
    | mujoco.mjtState.mjSTATE_EQ_ACTIVE.value
    | mujoco.mjtState.mjSTATE_MOCAP_POS.value
    | mujoco.mjtState.mjSTATE_MOCAP_QUAT.value
)


@dataclass(frozen=True)
class GraspProtocol:
    """Durations (s), limits and loads of the grasp test; the defaults are SPEC §7.

    Attributes
    ----------
    close_time, grip_time, release_time, settle_time, push_time : float
        Phase durations (s), rounded to whole time steps of the scene (``release_time`` may
        be 0: the hold is then dropped at once).
    penetration_limit : float
        Deepest initial hand–object penetration accepted (m).
    max_displacement, max_rotation : float
        Largest centre-of-mass displacement (m) and rotation (rad) relative to the hand, from
        the pose at placement, accepted at any step from the release on (inclusive).
    min_contact_bodies : int
        Hand bodies that must touch the object after the settle and at the end of each push.
    push_load : float
        Push force in units of the object's weight ``m g``.
    friction_scale : float
        Multiplies every geom's sliding friction (robustness sweeps). The grip is still set
        for the object's documented friction: the hand does not know the surface changed.
    grip_margin, grip_floor, grip_load : float
        The grip's total normal force target is ``grip_margin * grip_load * m g / friction *
        (1 + lever_ratio) + grip_floor`` (N): it is set for the load a person expects
        (``grip_load`` x m g, default :data:`PUSH_LOAD`), not told when a sweep pushes harder.
    release : str
        ``"ramp"`` (hold strength ramped 1 -> 0 over ``release_time``) or ``"drop"`` (off at
        the start of the release).
    approach : bool
        Back a posture that penetrates deeper than the limit off along the hand's −z until it
        is clear, then close (SPEC §7 approach mode).
    approach_step, approach_max : float
        Step and largest total back-off of the approach (m).
    record_rate : float
        Sampling rate (Hz) of the recorded motion (``record=True``); at most one per step.
    max_speed : float
        Material-point speed (m/s) above which a simulation counts as diverged.
    timestep : float or None
        Simulation time step (s); None: the scene's own (``models/mjcf/common/options.xml``).
    segment_time : float
        The pushes run in segments of this length (s), each a rollout from where the last one
        ended (the solver's warm start zero at each start); 0: each push is one rollout.
    stop_failed : bool
        Stop a trial as soon as its verdict is a failure: after the settle when the release
        and settle already moved the object beyond the limits, and after any push segment in
        which a push did or the simulation went unstable. The verdict is that of the trial
        run to its end (the motion limits are over the running maximum, so a trial that broke
        one cannot pass later); its motion measures cover the steps run.
    """

    close_time: float = CLOSE_TIME
    grip_time: float = GRIP_TIME
    release_time: float = RELEASE_TIME
    settle_time: float = SETTLE_TIME
    push_time: float = PUSH_TIME
    penetration_limit: float = PENETRATION_LIMIT
    max_displacement: float = MAX_DISPLACEMENT
    max_rotation: float = MAX_ROTATION
    min_contact_bodies: int = MIN_CONTACT_BODIES
    push_load: float = PUSH_LOAD
    friction_scale: float = 1.0
    grip_margin: float = GRIP_MARGIN
    grip_floor: float = GRIP_FLOOR
    grip_load: float = PUSH_LOAD
    release: str = "ramp"
    human_grip: bool = True
    reference: str = "placement"
    approach: bool = False
    approach_step: float = APPROACH_STEP
    approach_max: float = APPROACH_MAX
    record_rate: float = RECORD_RATE
    max_speed: float = MAX_SPEED
    timestep: float | None = None
    segment_time: float = 0.0
    stop_failed: bool = False

    def __post_init__(self) -> None:
        for name in ("close_time", "settle_time", "push_time", "max_displacement", "max_rotation",
                     "friction_scale", "approach_step", "record_rate", "max_speed"):  # fmt: skip
            _check_number(self, name, positive=True)
        for name in ("grip_time", "release_time", "penetration_limit", "push_load", "grip_margin", "grip_floor",
                     "grip_load", "approach_max", "segment_time"):  # fmt: skip
            _check_number(self, name, positive=False)
        if self.timestep is not None:
            _check_number(self, "timestep", positive=True)
        n = self.min_contact_bodies
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"min_contact_bodies must be a positive integer, got {n!r}")
        if self.release not in RELEASE_MODES:
            raise ValueError(f"release must be one of {list(RELEASE_MODES)}, got {self.release!r}")
        if self.release == "ramp" and self.release_time == 0:
            raise ValueError("release_time must be positive for the 'ramp' release")
        if self.reference not in REFERENCES:
            raise ValueError(f"reference must be one of {list(REFERENCES)}, got {self.reference!r}")
        for name in ("human_grip", "approach", "stop_failed"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")

    def grip_force_target(self, mass: float, friction: float, lever_ratio: float = 0.0) -> float:
        """Total normal force (N) the grip is set to for an object of ``mass`` (kg) and
        documented sliding ``friction``, held ``lever_ratio`` times the grasp's spread away from
        its centre of mass (:func:`grasp_lever_ratio`)."""
        need = self.grip_load * mass * GRAVITY / friction * (1.0 + lever_ratio)
        return self.grip_margin * need + self.grip_floor


def _check_number(protocol: GraspProtocol, name: str, *, positive: bool) -> None:
    value = getattr(protocol, name)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        kind = "positive" if positive else "non-negative"
        raise ValueError(f"{name} must be finite and {kind}, got {value!r}")


REFERENCE_PROTOCOL = GraspProtocol()
"""SPEC §7 made precise (issue 9), every step run to its end: a human-range grip, the hold
ramped down, motion judged from the pose at placement. The verdicts of
:data:`DEFAULT_PROTOCOL` are judged against it (``scripts/verdict_agreement.py``)."""

# s: a quarter of a push; each boundary restarts the solver's warm start, and shorter segments
# stop no sooner in CPU terms (0.1 s: 27.1 s against 27.5 s on 300 hammer postures)
PUSH_SEGMENT_TIME = 0.25

DEFAULT_PROTOCOL = dataclasses.replace(REFERENCE_PROTOCOL, segment_time=PUSH_SEGMENT_TIME, stop_failed=True)
"""The reference's criteria, its durations and its physics, with the trials that have failed
stopped: after the settle when the release already moved the object too far, and after each
quarter of a push that moved it too far. Every step a passing trial needs is still simulated
(the pushes may not be shortened: grasps creep out for up to a second, ``docs/sim.md``). Every
figure of the project rests on it; ``docs/sim.md`` reports its verdict agreement with the
reference."""

FORMER_PROTOCOL = GraspProtocol(
    grip_time=0.0, release_time=0.0, release="drop", human_grip=False, reference="settle"
)
"""The test the project used before issue 9, for comparison only (``docs/sim.md``): the weld
dropped at once after the close, the fingers' full squeeze, motion judged from the post-settle
pose, so the jump at the release and a grip of 30-400 x m g go unnoticed."""

PROTOCOLS = MappingProxyType(
    {"default": DEFAULT_PROTOCOL, "reference": REFERENCE_PROTOCOL, "former": FORMER_PROTOCOL}
)
"""The named protocols ``evaluate_postures(..., protocol=NAME)`` accepts."""


def get_protocol(protocol: GraspProtocol | str) -> GraspProtocol:
    """A :class:`GraspProtocol` itself, or the one of :data:`PROTOCOLS` named ``protocol``."""
    if isinstance(protocol, GraspProtocol):
        return protocol
    if isinstance(protocol, str) and protocol in PROTOCOLS:
        return PROTOCOLS[protocol]
    raise ValueError(
        f"protocol must be a sim.GraspProtocol or one of {list(PROTOCOLS)}, got {protocol!r}"
    )


@dataclass(frozen=True)
class _Steps:
    """Whole time steps of each phase of a protocol on a scene."""

    close: int
    grip: int
    release: int
    settle: int
    push: int
    segment: int
    stride: int

    @classmethod
    def of(cls, protocol: GraspProtocol, dt: float) -> _Steps:
        def n(t: float) -> int:
            return int(round(t / dt))

        return cls(
            close=n(protocol.close_time),
            grip=n(protocol.grip_time),
            release=n(protocol.release_time),
            settle=max(1, n(protocol.settle_time)),
            push=max(1, n(protocol.push_time)),
            segment=max(1, n(protocol.segment_time)) if protocol.segment_time > 0 else max(1, n(protocol.push_time)),
            stride=max(1, n(1.0 / protocol.record_rate)),
        )


def contact_class(contact_set: Collection[str]) -> str:
    """Grasp class of a set of touching hand parts (names of :data:`sim.results.CONTACT_PARTS`).

    ``"pinch"``: the thumb (its distal or proximal phalanx) and at least one fingertip (a
    finger's distal segment) touch, the palm does not; ``"wrap"``: the palm, at least one
    finger segment and the thumb touch; ``"other"`` otherwise. The thumb's metacarpal lies in
    the thenar eminence of the palm, so its contact counts as a palm contact here.
    """
    parts = set(contact_set)
    unknown = parts - set(CONTACT_PARTS)
    if unknown:
        raise ValueError(f"contact_set: not hand parts: {sorted(unknown)}")
    palm = bool(parts & {"palm", "thumb_metacarpal"})
    thumb = bool(parts & {"thumb_distal", "thumb_proximal"})
    tips = any(p.endswith("_distal") and not p.startswith("thumb") for p in parts)
    fingers = any(not p.startswith(("thumb", "palm")) for p in parts)
    if thumb and tips and not palm:
        return "pinch"
    if palm and fingers and thumb:
        return "wrap"
    return "other"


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
    protocol: GraspProtocol | str = DEFAULT_PROTOCOL,
    record: bool = False,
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
    protocol : GraspProtocol or str
        Durations, limits and loads (default :data:`DEFAULT_PROTOCOL`, SPEC §7), or a name of
        :data:`PROTOCOLS` (``"default"``, ``"reference"``, ``"former"``).
    record : bool
        Also return per trial the object's pose in the hand frame over time
        (``GraspResults.records``).

    Returns
    -------
    GraspResults

    Raises
    ------
    ValueError
        Unknown object (the message lists the known ones), bad shapes, non-finite or non-unit
        postures (the message names the argument and the offending indices), unknown or
        missing synergy, bad ``n_threads``, ``seed``, ``protocol`` or ``record``. All checks
        happen before any simulation.
    """
    get_object(object_name)
    p, q = _check_postures(obj_p_hand, obj_q_hand)
    names = _check_synergy(synergy, p.shape[0])
    threads = _check_n_threads(n_threads)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    protocol = get_protocol(protocol)
    if not isinstance(record, (bool, np.bool_)):
        raise ValueError(f"record must be a bool, got {record!r}")
    return run_trials(
        load_scene(object_name), p, q, names, seed=int(seed), n_threads=threads, protocol=protocol, record=bool(record)
    )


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
    settle_motion: tuple[float, float] = (float("nan"), float("nan"))
    push_motion: np.ndarray = dataclasses.field(default_factory=lambda: np.full((len(PUSH_DIRECTIONS), 2), np.nan))
    samples: list[tuple[np.ndarray, list[str], np.ndarray]] = dataclasses.field(default_factory=list)


def run_trials(
    scene: Scene,
    obj_p_hand: np.ndarray,
    obj_q_hand: np.ndarray,
    synergy: np.ndarray,
    *,
    seed: int = 0,
    n_threads: int = 1,
    chunk_postures: int = CHUNK_POSTURES,
    protocol: GraspProtocol = DEFAULT_PROTOCOL,
    record: bool = False,
) -> GraspResults:
    """Grasp test on an already compiled :class:`~sim.scene.Scene` with validated inputs.

    :func:`evaluate_postures` is the public entry point; this one exists so that tests and
    benchmarks can run the protocol on a modified scene (e.g. absurd gains, to check that an
    unstable trial is reported rather than raised).
    """
    n = obj_p_hand.shape[0]
    scene = _with_options(scene, protocol)
    model = scene.model
    steps = _Steps.of(protocol, model.opt.timestep)
    datas = [mujoco.MjData(model) for _ in range(n_threads)]
    order = np.random.default_rng(seed).permutation(n)

    p = obj_p_hand.copy()
    outcomes = [_Outcome() for _ in range(n)]
    for i in range(n):
        out = outcomes[i]
        out.penetration, out.n_contact = _placement_report(scene, datas[0], p[i], obj_q_hand[i])
        if out.penetration > protocol.penetration_limit and protocol.approach:
            p[i], out.approach_offset, depth = _approach(scene, datas[0], p[i], obj_q_hand[i], protocol)
            out.n_contact = _placement_report(scene, datas[0], p[i], obj_q_hand[i])[1]
            if depth > 0.0:
                out.reason = "penetration"
        elif out.penetration > protocol.penetration_limit:
            out.reason = "penetration"
        out.palm_clearance = _palm_clearance(scene, datas[0])
    closed_with = np.array([_resolve_synergy(s, o.palm_clearance) for s, o in zip(synergy, outcomes)], dtype=object)

    runner = rollout.Rollout(nthread=n_threads if n_threads > 1 else 0)
    try:
        live = order[[outcomes[i].reason == "ok" for i in order]]
        for start in range(0, live.size, chunk_postures):
            idx = live[start : start + chunk_postures]
            init = _initial_states(scene, p[idx], obj_q_hand[idx], datas[0])
            for k, out in _run_chunk(scene, runner, datas, init, p[idx], obj_q_hand[idx], closed_with[idx],
                                     protocol, steps, record).items():  # fmt: skip
                out.penetration = outcomes[idx[k]].penetration
                out.approach_offset = outcomes[idx[k]].approach_offset
                out.palm_clearance = outcomes[idx[k]].palm_clearance
                outcomes[idx[k]] = out
    finally:
        runner.close()
    return _results(scene, outcomes, synergy, closed_with, protocol, steps, seed, n_threads, record)


def _results(
    scene: Scene,
    outcomes: list[_Outcome],
    synergy: np.ndarray,
    closed_with: np.ndarray,
    protocol: GraspProtocol,
    steps: _Steps,
    seed: int,
    n_threads: int,
    record: bool,
) -> GraspResults:
    reason = np.array([o.reason for o in outcomes], dtype=str)
    settle = np.array([o.settle_motion for o in outcomes], dtype=np.float64).reshape(-1, 2)
    push = np.array([o.push_motion for o in outcomes], dtype=np.float64).reshape(-1, len(PUSH_DIRECTIONS), 2)
    worst = _worst_motion(settle, push, protocol)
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
        settle_displacement=settle[:, 0],
        settle_rotation=settle[:, 1],
        push_displacement=push[:, :, 0],
        push_rotation=push[:, :, 1],
        grip_force=np.array([o.grip_force for o in outcomes], dtype=np.float64),
        grip_force_target=np.array([o.grip_target for o in outcomes], dtype=np.float64),
        contact_set=tuple(o.contact_set for o in outcomes),
        contact_class=np.array([contact_class(o.contact_set) for o in outcomes], dtype=str),
        approach_offset=np.array([o.approach_offset for o in outcomes], dtype=np.float64),
        records=records,
        meta={
            "protocol": dataclasses.asdict(protocol),
            "steps": dataclasses.asdict(steps),
            "timestep": dt,
            "obj_com": scene.obj_com.tolist(),
            "obj_mass": scene.obj_mass,
            "n_threads": n_threads,
            "seed": seed,
        },
    )


def _with_options(scene: Scene, protocol: GraspProtocol) -> Scene:
    """The scene, or a copy with the protocol's friction scale and time step."""
    if protocol.friction_scale == 1.0 and protocol.timestep in (None, scene.model.opt.timestep):
        return scene
    model = scene.model.__copy__()
    model.geom_friction[:, 0] *= protocol.friction_scale
    if protocol.timestep is not None:
        model.opt.timestep = protocol.timestep
    return dataclasses.replace(scene, model=model)


def _closing_targets(scene: Scene, name: str) -> np.ndarray:
    """Servo targets of synergy ``name`` (``"precision"`` or ``"power"``; ``"auto"`` resolved
    by :func:`sim.hand.auto_synergy` first) in the scene's actuator order."""
    return synergy_vector(name, scene.hand_actuators)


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


def _set(scene: Scene, data: mujoco.MjData, state: np.ndarray, control: np.ndarray) -> None:
    """Put ``data`` at a full physics ``state`` under one rollout ``control`` row and run
    ``mj_forward``.

    Neither the controls nor the solver's warm start are part of the state: both are set here
    (warm start zero, as every rollout starts), or forces read afterwards would depend on
    whatever this ``MjData`` simulated before.
    """
    mujoco.mj_setState(scene.model, data, state, _STATE)
    mujoco.mj_setState(scene.model, data, control, _CONTROL)
    data.qacc_warmstart[:] = 0.0
    mujoco.mj_forward(scene.model, data)


def _hand_object_contacts(scene: Scene, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """(contact indices, hand geom of each) of the hand–object contacts in ``data``."""
    ncon = data.ncon
    g1 = data.contact.geom1[:ncon]
    g2 = data.contact.geom2[:ncon]
    hand1 = scene.hand_geom_mask[g1] & scene.obj_geom_mask[g2]
    hand2 = scene.hand_geom_mask[g2] & scene.obj_geom_mask[g1]
    sel = np.flatnonzero(hand1 | hand2)
    return sel, np.where(hand1, g1, g2)[sel]


def _placement_report(scene: Scene, data: mujoco.MjData, p: np.ndarray, q: np.ndarray) -> tuple[float, int]:
    """(deepest hand–object penetration in m, hand bodies touching the object) at placement."""
    open_hand = synergy_vector("open", scene.hand_actuators)
    _set(scene, data, _initial_states(scene, p[None], q[None], data)[0], _hold_control(scene, open_hand, 0.0, p, q, "drop"))
    sel, geoms = _hand_object_contacts(scene, data)
    if sel.size == 0:
        return 0.0, 0
    depth = float(max(0.0, -data.contact.dist[sel].min()))
    return depth, int(np.unique(scene.model.geom_bodyid[geoms]).size)


def _resolve_synergy(name: str, palm_clearance: float) -> str:
    """The synergy a posture closes with: ``name``, or for ``"auto"`` the one its palm clearance
    chooses (:func:`sim.hand.auto_synergy`)."""
    return auto_synergy(palm_clearance) if name == "auto" else name


def _palm_clearance(scene: Scene, data: mujoco.MjData) -> float:
    """Shortest distance (m) from the palm's skin to the object along the palm normal, over a
    grid of :data:`PALM_RAYS` x :data:`PALM_RAYS` points inset :data:`PALM_RAY_INSET` (along,
    across) from the palm's edges, in ``data`` (after ``mj_forward``); ``inf`` when no ray
    meets the object.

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
    along, across = PALM_RAY_INSET
    for x in np.linspace(-half[0] + along, half[0] - along, PALM_RAYS):
        for y in np.linspace(-half[1] + across, half[1] - across, PALM_RAYS):
            start = data.geom_xpos[g] + frame @ np.array([x, y, half[2]])
            dist = mujoco.mj_ray(model, data, start, normal, None, 1, body, hit)
            if dist >= 0.0 and scene.obj_geom_mask[hit[0]]:
                best = min(best, dist)
    return float(best)


def as_auto(results: GraspResults, obj_p_hand: ArrayLike, obj_q_hand: ArrayLike, *,
            n_threads: int | None = None) -> GraspResults:
    """The results ``"auto"`` gives on the postures ``results`` were run on, from those results.

    An ``"auto"`` trial that closes with the synergy a posture was run with is that trial,
    bitwise (``auto`` chooses from the palm clearance at placement, which ``results`` holds):
    only the postures for which :func:`sim.hand.auto_synergy` chooses otherwise are simulated,
    with the protocol and seed recorded in ``results.meta``. Every field then equals a full
    ``"auto"`` run's (``synergy`` reads ``"auto"``).
    """
    p, q = _check_postures(obj_p_hand, obj_q_hand)
    if p.shape[0] != len(results):
        raise ValueError(f"obj_p_hand: expected the {len(results)} postures of results, got {p.shape[0]}")
    other = np.array([_resolve_synergy("auto", c) for c in results.palm_clearance], dtype=str) != results.closed_with
    merged = results
    if other.any():
        rerun = evaluate_postures(results.object_name, p[other], q[other], synergy="auto", seed=results.meta["seed"],
                                  n_threads=n_threads, protocol=GraspProtocol(**results.meta["protocol"]))  # fmt: skip
        merged = results.with_rows(other, rerun)
    return dataclasses.replace(merged, synergy=np.full(len(results), "auto"))


def palm_clearance(object_name: str, obj_p_hand: ArrayLike, obj_q_hand: ArrayLike) -> np.ndarray:
    """Palm clearance (m, ``inf`` when nothing lies over the palm) of each posture at
    placement, fingers open: what ``"auto"`` chooses its synergy from
    (:func:`sim.hand.auto_synergy`)."""
    scene, data, p, q = _placement_inputs(object_name, obj_p_hand, obj_q_hand)
    clearance = np.empty(p.shape[0])
    for k in range(p.shape[0]):
        _placement_report(scene, data, p[k], q[k])
        clearance[k] = _palm_clearance(scene, data)
    return clearance


def placement_penetration(object_name: str, obj_p_hand: ArrayLike, obj_q_hand: ArrayLike) -> np.ndarray:
    """Deepest hand–object penetration (m, 0 when clear) of each posture at placement, with the
    fingers at the ``open`` synergy: step 1 of the test without running it."""
    scene, data, p, q = _placement_inputs(object_name, obj_p_hand, obj_q_hand)
    return np.array([_placement_report(scene, data, p[k], q[k])[0] for k in range(p.shape[0])])


def back_off(
    object_name: str,
    obj_p_hand: ArrayLike,
    obj_q_hand: ArrayLike,
    *,
    step: float = APPROACH_STEP,
    max_offset: float = APPROACH_MAX,
) -> tuple[np.ndarray, np.ndarray]:
    """Each posture moved back along the hand's −z in ``step`` increments until the open hand
    does not penetrate the object (at most ``max_offset``): the approach of step 1 as a function.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The placed ``obj_p_hand`` (N, 3) and the back-off distance of each posture (N,), m;
        postures that start clear are returned unchanged with distance 0.
    """
    scene, data, p, q = _placement_inputs(object_name, obj_p_hand, obj_q_hand)
    placed, offsets = p.copy(), np.zeros(p.shape[0])
    for k in range(p.shape[0]):
        if _placement_report(scene, data, p[k], q[k])[0] > 0.0:
            placed[k], offsets[k], _ = _clear(scene, data, p[k], q[k], step, max_offset)
    return placed, offsets


def _placement_inputs(object_name: str, obj_p_hand: ArrayLike, obj_q_hand: ArrayLike):
    scene = load_scene(get_object(object_name).name)
    return (scene, mujoco.MjData(scene.model), *_check_postures(obj_p_hand, obj_q_hand))


def _check_postures(obj_p_hand: ArrayLike, obj_q_hand: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    p = as_positions(obj_p_hand, "obj_p_hand")
    q = as_unit_quaternions(obj_q_hand, "obj_q_hand")
    if p.shape[0] != q.shape[0]:
        raise ValueError(
            f"obj_p_hand and obj_q_hand must have the same length, got {p.shape[0]} and {q.shape[0]}"
        )
    return p, q


def _approach(
    scene: Scene, data: mujoco.MjData, p: np.ndarray, q: np.ndarray, protocol: GraspProtocol
) -> tuple[np.ndarray, float, float]:
    """Back the hand off along its −z until it does not penetrate the object.

    Returns (placed ``obj_p_hand``, back-off distance in m, remaining penetration in m: 0 when
    cleared within ``protocol.approach_max``).
    """
    return _clear(scene, data, p, q, protocol.approach_step, protocol.approach_max)


def _clear(
    scene: Scene, data: mujoco.MjData, p: np.ndarray, q: np.ndarray, step: float, max_offset: float
) -> tuple[np.ndarray, float, float]:
    hand_z = _qrot(q, np.array([0.0, 0.0, 1.0]))
    n_steps = int(math.floor(max_offset / step + 1e-9))
    depth = float("inf")
    offset = 0.0
    for k in range(1, n_steps + 1):
        offset = k * step
        depth = _placement_report(scene, data, p - offset * hand_z, q)[0]
        if depth == 0.0:
            break
    return p - offset * hand_z, offset, depth


def _touching_parts(scene: Scene, data: mujoco.MjData) -> tuple[str, ...]:
    """Names (without the hand's attachment prefix) of the hand bodies touching the object in
    ``data`` (after ``mj_forward``), sorted."""
    _, geoms = _hand_object_contacts(scene, data)
    bodies = np.unique(scene.model.geom_bodyid[geoms])
    names = (mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies)
    return tuple(sorted(name.rsplit("/", 1)[-1] for name in names))


def _normal_force(scene: Scene, data: mujoco.MjData) -> float:
    """Total normal force (N) of the hand–object contacts in ``data`` (after ``mj_forward``)."""
    sel, _ = _hand_object_contacts(scene, data)
    force = np.zeros(6)
    total = 0.0
    for c in sel:
        mujoco.mj_contactForce(scene.model, data, int(c), force)
        total += force[0]
    return float(total)


def _rollout(
    scene: Scene,
    runner: rollout.Rollout,
    datas: list[mujoco.MjData],
    init: np.ndarray,
    control: np.ndarray,
    nstep: int,
    models: Sequence[mujoco.MjModel] | None = None,
) -> np.ndarray:
    """States (batch, nstep, nstate) of open-loop rollouts; ``control`` is (batch, 1 or nstep,
    nctrl); ``models``: one per trajectory (same sizes as the scene's), default the scene's."""
    state, _ = runner.rollout(
        scene.model if models is None else list(models),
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


def _unstable(scene: Scene, states: np.ndarray, t0: np.ndarray, max_speed: float = MAX_SPEED) -> np.ndarray:
    """Per-trajectory flag: non-finite values, a MuJoCo reset (time not advancing) or a material
    point faster than ``max_speed`` (``|qvel|`` times :func:`dof_lever_arms`)."""
    model = scene.model
    nstep = states.shape[1]
    expected = t0[:, None] + model.opt.timestep * np.arange(1, nstep + 1)[None, :]
    time_ok = np.abs(states[:, :, 0] - expected).max(axis=1) < 0.5 * model.opt.timestep
    finite = np.isfinite(states).all(axis=(1, 2))
    qvel = states[:, :, 1 + model.nq : 1 + model.nq + model.nv]
    with np.errstate(invalid="ignore"):
        slow = (np.abs(qvel) * dof_lever_arms(model)).max(axis=(1, 2)) < max_speed
    return ~(time_ok & finite & slow)


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products of scalar-first quaternions, broadcasting over leading axes (NaN-safe)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def _qconj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v`` rotated by the unit quaternions ``q`` (broadcasting)."""
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def hand_pose_of_object(scene: Scene, qpos: np.ndarray) -> np.ndarray:
    """Object frame in the hand frame, ``(..., 7)`` = ``hand_p_obj`` (3) and ``hand_q_obj`` (4,
    scalar first), from ``qpos`` rows ``(..., nq)`` of the scene."""
    a, o = scene.hand_qpos_adr, scene.obj_qpos_adr
    hand_q = qpos[..., a + 3 : a + 7]
    inv = _qconj(hand_q)
    p = _qrot(inv, qpos[..., o : o + 3] - qpos[..., a : a + 3])
    return np.concatenate([p, _qmul(inv, qpos[..., o + 3 : o + 7])], axis=-1)


def motion_from(scene: Scene, reference: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centre-of-mass displacement in m, rotation in rad) of object poses in the hand frame
    ``pose`` (..., 7) relative to ``reference`` (7,) or one per pose (broadcasting) (as
    :func:`hand_pose_of_object` gives them).

    The rotation is ``2 atan2(|v|, |w|)`` of the relative quaternion (= ``2 acos|w|``, so ``q``
    and ``-q`` agree, without the loss of precision of ``acos`` near 0).
    """
    com = pose[..., :3] + _qrot(pose[..., 3:], scene.obj_com)
    com0 = reference[..., :3] + _qrot(reference[..., 3:], scene.obj_com)
    rel = _qmul(_qconj(reference[..., 3:]), pose[..., 3:])
    angle = 2.0 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))
    return np.linalg.norm(com - com0, axis=-1), angle


def _hold_controls(
    scene: Scene, targets: np.ndarray, hold: np.ndarray, p: np.ndarray, q: np.ndarray, release: str
) -> np.ndarray:
    """Controls of ``mujoco.rollout``, one row per entry of ``hold``: [ctrl (nu), eq_active
    (neq), mocap_pos (3), mocap_quat (4)] with the finger servo ``targets``, the hold at
    strength ``hold`` (0..1: the springs for the ``"ramp"`` release, the weld on when
    ``hold > 0`` for ``"drop"``) and no push."""
    model = scene.model
    hold = np.asarray(hold, dtype=np.float64)
    row = np.zeros(model.nu + model.neq + 7)
    row[scene.hand_act] = targets
    row[model.nu : model.nu + model.neq] = 1.0
    row[model.nu + model.neq :] = np.concatenate([p, q])
    rows = np.repeat(row[None], hold.size, axis=0)
    eq_hold = model.nu + scene.eq_object_hold
    if release == "ramp":
        rows[:, scene.hold_act] = hold[:, None]
        rows[:, eq_hold] = 0.0
    else:
        rows[:, eq_hold] = hold > 0
    return rows


def _hold_control(
    scene: Scene, targets: np.ndarray, hold: float, p: np.ndarray, q: np.ndarray, release: str
) -> np.ndarray:
    """One row of :func:`_hold_controls`."""
    return _hold_controls(scene, targets, np.array([hold]), p, q, release)[0]


def _close(
    scene: Scene,
    runner: rollout.Rollout,
    datas: list[mujoco.MjData],
    init: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
    synergy: np.ndarray,
    steps: _Steps,
    protocol: GraspProtocol,
    through_settle: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Close the fingers on the held object (postures with initial states ``init``), each with
    its synergy's constant targets (``synergy``: ``"precision"`` or ``"power"``, ``"auto"``
    already resolved).

    Returns (servo targets (n, n_servos), the states of the rollout (n, steps, state), unstable
    flags). With ``through_settle`` the rollout goes on,
    with the same targets, through the grip, release and settle (the grip is then not reset,
    so the trajectory is not cut), and its last states are the post-settle ones.
    """
    final = np.stack([_closing_targets(scene, s) for s in synergy])
    ctrl = np.stack([_hold_control(scene, final[j], 1.0, p[j], q[j], protocol.release) for j in range(len(synergy))])
    ctrl = np.repeat(ctrl[:, None], steps.close, axis=1)
    if through_settle:
        tail = np.stack([_release_control(scene, final[j], p[j], q[j], steps, protocol.release) for j in range(len(synergy))])
        ctrl = np.concatenate([ctrl, tail], axis=1)
    states = _rollout(scene, runner, datas, init, ctrl, ctrl.shape[1])
    return final, states, _unstable(scene, states, init[:, 0], protocol.max_speed)


def _hold_schedule(steps: _Steps, release: str) -> np.ndarray:
    """Hold strength at each step of the grip, release and settle."""
    if release == "ramp":
        ramp = 1.0 - np.arange(1, steps.release + 1) / steps.release
    else:
        ramp = np.zeros(steps.release)
    return np.concatenate([np.ones(steps.grip), ramp, np.zeros(steps.settle)])


def _release_control(
    scene: Scene, targets: np.ndarray, p: np.ndarray, q: np.ndarray, steps: _Steps, release: str
) -> np.ndarray:
    """Per-step control (grip + release + settle steps, nctrl) of the grip, release and settle."""
    return _hold_controls(scene, targets, _hold_schedule(steps, release), p, q, release)


def grasp_lever_ratio(scene: Scene, data: mujoco.MjData) -> float:
    """How far the grasp in ``data`` (after ``mj_forward``) holds the object from its centre of
    mass, in units of the grasp's own spread: ``|COM - c| / max(r, GRIP_MIN_SPREAD)`` with
    ``c`` the centroid of the hand–object contact points and ``r`` their RMS distance from it.

    A push ``F`` at the centre of mass loads the grasp with ``F`` and a moment ``F |COM - c|``,
    which contacts ``r`` apart resist with friction forces ~ ``moment / r``: the grip a person
    sets grows with this ratio (0 without contacts).
    """
    sel, _ = _hand_object_contacts(scene, data)
    if sel.size == 0:
        return 0.0
    pts = data.contact.pos[sel]
    centre = pts.mean(axis=0)
    spread = max(float(np.sqrt(((pts - centre) ** 2).sum(axis=1).mean())), GRIP_MIN_SPREAD)
    com = data.subtree_com[scene.obj_body_id]
    return float(np.linalg.norm(com - centre)) / spread


def _grip_model(scene: Scene, data: mujoco.MjData, target_force: float) -> mujoco.MjModel:
    """The scene's model with the finger servos' force limits scaled to squeeze with about
    ``target_force`` (N, total normal force), from the end-of-close state in ``data`` (after
    ``mj_forward``).

    At the end of the close the fingers press on the object with their force limits (their
    targets lie beyond the contact); contact forces of a static grasp scale with the joint
    torques, so limits ``s`` times lower, ``s = min(1, target_force / N_close)``, squeeze
    with about ``target_force`` while the fingers still close onto the object as it moves.
    Without contact the model is returned unchanged.
    """
    found = _normal_force(scene, data)
    if found <= target_force:
        return scene.model
    model = scene.model.__copy__()
    model.actuator_forcerange[scene.hand_act] *= target_force / found
    return model


def _hold_posture(scene: Scene, data: mujoco.MjData) -> np.ndarray:
    """Servo targets that hold the fingers' posture in ``data`` (after ``mj_forward``) with the
    torques they exert there: ``q + tau / kp``.

    After the settle a person holds the grasp as it has settled: the preload is the set grip,
    and a load is resisted by the fingers' stiffness, up to their strength (the scene's force
    limits). Force limits alone would let a push move the fingers freely, and a pinch under
    constant finger torques has no equilibrium: it keeps rolling (measured: hammer pinch
    fixture 22-30° in every push, also at 0.3 m g).
    """
    model = scene.model
    lo, hi = model.actuator_ctrlrange[scene.hand_act].T
    tau = data.actuator_force[scene.hand_act]
    return np.clip(data.qpos[scene.finger_qpos_adr] + tau / model.actuator_gainprm[scene.hand_act, 0], lo, hi)


def _grip_and_release(
    scene: Scene,
    runner: rollout.Rollout,
    datas: list[mujoco.MjData],
    closed: np.ndarray,
    targets: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
    steps: _Steps,
    protocol: GraspProtocol,
) -> tuple[list[mujoco.MjModel], np.ndarray, np.ndarray, np.ndarray]:
    """Grip, release and settle with the human-range grip, from end-of-close states.

    Returns (per trial the grip's model, :func:`_grip_model`, for the grip, release and settle;
    states of every step (n, steps, nstate); unstable flags; per trial the grip force target,
    N).
    """
    models, wanted = [], []
    for k in range(closed.shape[0]):
        _set(scene, datas[0], closed[k], _hold_control(scene, targets[k], 1.0, p[k], q[k], protocol.release))
        wanted.append(protocol.grip_force_target(scene.obj_mass, scene.obj_friction, grasp_lever_ratio(scene, datas[0])))
        models.append(_grip_model(scene, datas[0], wanted[-1]))
    control = np.stack([_release_control(scene, targets[k], p[k], q[k], steps, protocol.release) for k in range(len(models))])
    states = _rollout(scene, runner, datas, closed, control, control.shape[1], models=models)
    return models, states, _unstable(scene, states, closed[:, 0], protocol.max_speed), np.array(wanted)


def push_control(scene: Scene, targets: np.ndarray, p: np.ndarray, q: np.ndarray, load: float) -> np.ndarray:
    """Controls (6, nctrl) of the six pushes: servo ``targets``, no hold, and ``load * m g``
    along world +x, −x, +y, −y, +z, −z on the perturbation actuators (a force at the centre of
    mass, N)."""
    base = _hold_control(scene, targets, 0.0, p, q, "drop")
    control = np.repeat(base[None], len(PUSH_DIRECTIONS), axis=0)
    control[:, scene.perturb_act] = load * scene.obj_mass * GRAVITY * PUSH_DIRECTIONS
    return control


def _phase_labels(first: int, nstep: int, steps: _Steps) -> list[str]:
    """Phase label of each step ``first + 1 .. first + nstep`` of the close/grip/release/settle."""
    bounds = np.cumsum([steps.close, steps.grip, steps.release, steps.settle])
    k = np.searchsorted(bounds, np.arange(first + 1, first + nstep + 1), side="left")
    return [PHASES[min(int(j), 3)] for j in k]


def _run_chunk(
    scene: Scene,
    runner: rollout.Rollout,
    datas: list[mujoco.MjData],
    init: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
    synergy: np.ndarray,
    protocol: GraspProtocol,
    steps: _Steps,
    record: bool,
) -> dict[int, _Outcome]:
    """Close, grip, release, settle and push the postures of one chunk; outcome per row."""
    model = scene.model
    nq = model.nq
    n = len(synergy)
    out = {k: _Outcome() for k in range(n)}
    reference = hand_pose_of_object(scene, init[:, 1 : 1 + nq])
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
            out[k].samples.append((np.zeros(1), ["close"], reference[k : k + 1]))
    grip, closing, bad = _close(
        scene, runner, datas, init, p, q, synergy, steps, protocol, through_settle=not protocol.human_grip
    )
    settled = closing[:, -1]
    parts = [[(0, traj)] for traj in closing]
    del closing
    ok = np.flatnonzero(~bad)
    models = [model] * n
    if protocol.human_grip and ok.size:
        grip_models, trajs, bad_grip, wanted = _grip_and_release(
            scene, runner, datas, settled[ok], grip[ok], p[ok], q[ok], steps, protocol
        )
        bad[ok] |= bad_grip
        for j, k in enumerate(ok):
            models[k] = grip_models[j]
            out[k].grip_target = float(wanted[j])
            parts[k].append((steps.close, trajs[j]))
            settled[k] = trajs[j, -1]
        del trajs
    release_start = steps.close + steps.grip
    for k in range(n):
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
    for k in range(n):
        if bad[k]:
            out[k].reason = "unstable"
            continue
        gripping = scene if models[k] is model else dataclasses.replace(scene, model=models[k])
        _set(gripping, datas[0], settled[k], _hold_control(scene, grip[k], 0.0, p[k], q[k], protocol.release))
        out[k].contact_set = _touching_parts(scene, datas[0])
        out[k].n_contact = len(out[k].contact_set)
        out[k].grip_force = _normal_force(gripping, datas[0])
        if gripping is not scene:
            grip[k] = _hold_posture(scene, datas[0])
        if out[k].n_contact < protocol.min_contact_bodies:
            out[k].reason = "no_contact"
        elif protocol.stop_failed and protocol.reference == "placement" and _beyond_limits(out[k].settle_motion, protocol):
            out[k].reason = "slip"
        else:
            held.append(k)
    if held:
        _push(scene, runner, datas, np.array(held), settled, grip, p, q, reference, out, protocol, steps, sample, record)
    return _drop_unstable_motion(out)


def _beyond_limits(motion: Sequence[float] | np.ndarray, protocol: GraspProtocol) -> bool:
    """Whether a worst (displacement, rotation) breaks :func:`grade`'s motion limits."""
    return bool(motion[0] > protocol.max_displacement or motion[1] > protocol.max_rotation)


def _push(
    scene: Scene,
    runner: rollout.Rollout,
    datas: list[mujoco.MjData],
    held: np.ndarray,
    settled: np.ndarray,
    grip: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
    reference: np.ndarray,
    out: dict[int, _Outcome],
    protocol: GraspProtocol,
    steps: _Steps,
    sample,
    record: bool,
) -> None:
    """The six pushes of the trials ``held`` (rows of the chunk) from their post-settle states,
    in segments of ``steps.segment``; grades each trial into ``out``.

    With ``protocol.stop_failed`` a trial leaves after the segment in which a push broke the
    motion limits or went unstable; the others run every segment to the end.
    """
    model = scene.model
    nq = model.nq
    n6 = len(PUSH_DIRECTIONS)
    push_ctrl = {int(k): push_control(scene, grip[k], p[k], q[k], protocol.push_load) for k in held}
    push_ref = reference
    if protocol.reference == "settle":
        push_ref = hand_pose_of_object(scene, settled[:, 1 : 1 + nq])
    state = {int(k): np.repeat(settled[k][None], n6, axis=0) for k in held}
    t_push = steps.close + steps.grip + steps.release + steps.settle
    live = [int(k) for k in held]
    pieces = {k: [[] for _ in range(n6)] for k in live} if record else {}
    for start in range(0, steps.push, steps.segment):
        nstep = min(steps.segment, steps.push - start)
        init = np.concatenate([state[k] for k in live])
        trajs = _rollout(scene, runner, datas, init, np.concatenate([push_ctrl[k] for k in live])[:, None], nstep)
        bad = _unstable(scene, trajs, init[:, 0], protocol.max_speed).reshape(len(live), n6)
        refs = np.repeat(push_ref[live], n6, axis=0)[:, None]
        with np.errstate(invalid="ignore"):
            disp, ang = motion_from(scene, refs, hand_pose_of_object(scene, trajs[:, :, 1 : 1 + nq]))
        worst = np.stack([disp.max(axis=1), ang.max(axis=1)], axis=-1).reshape(len(live), n6, 2)
        for j, k in enumerate(live):
            o = out[k]
            for d in range(n6):
                if record:
                    pieces[k][d].append(trajs[j * n6 + d])
                state[k][d] = trajs[j * n6 + d, -1]
            o.push_motion = np.where(bad[j][:, None], o.push_motion, np.fmax(o.push_motion, worst[j]))
            if bad[j].any():
                o.reason = "unstable"
        if protocol.stop_failed:
            for k in live:
                if out[k].reason == "ok" and _beyond_limits(
                        _worst_motion(out[k].settle_motion, out[k].push_motion, protocol), protocol):
                    out[k].reason = "slip"
        # an unstable trial's verdict is final; with stop_failed so is a slip
        live = [k for k in live if out[k].reason == "ok"]
        del trajs
        if not live:
            break
    for k, per_push in pieces.items():
        for d in range(n6):
            sample(k, t_push, np.concatenate(per_push[d]), PUSH_PHASES[d])
    for k in live:
        o = out[k]
        counts = []
        for d in range(n6):
            _set(scene, datas[0], state[k][d], push_ctrl[k][d])
            counts.append(len(_touching_parts(scene, datas[0])))
        o.reason = grade(o.settle_motion, o.push_motion, counts, protocol)


def grade(
    settle_motion: Sequence[float], push_motion: ArrayLike, push_contacts: Sequence[int], protocol: GraspProtocol
) -> str:
    """Verdict of a trial that ran all six pushes stably: ``"ok"``, ``"slip"`` or ``"lost_contact"``.

    Parameters
    ----------
    settle_motion : (displacement m, rotation rad)
        Worst motion over the release and settle, from the pose at placement; counted only
        when ``protocol.reference == "placement"``.
    push_motion : array_like, shape (6, 2)
        Worst (displacement, rotation) of each push from the protocol's reference pose.
    push_contacts : sequence of int
        Hand bodies touching the object at the end of each push.
    protocol : GraspProtocol
    """
    worst = _worst_motion(settle_motion, push_motion, protocol)
    if worst[0] > protocol.max_displacement or worst[1] > protocol.max_rotation:
        return "slip"
    if min(push_contacts) < protocol.min_contact_bodies:
        return "lost_contact"
    return "ok"


def _worst_motion(settle_motion: ArrayLike, push_motion: ArrayLike, protocol: GraspProtocol) -> np.ndarray:
    """Worst (displacement, rotation) over the pushes (axis -2 of ``push_motion``) and, with
    ``reference="placement"``, the release and settle: what :func:`grade` judges."""
    worst = np.fmax.reduce(np.asarray(push_motion, dtype=np.float64), axis=-2)
    if protocol.reference == "placement":
        worst = np.fmax(np.asarray(settle_motion, dtype=np.float64), worst)
    return worst


def _drop_unstable_motion(out: dict[int, _Outcome]) -> dict[int, _Outcome]:
    """An unstable trial's motion measures are meaningless: NaN."""
    for o in out.values():
        if o.reason == "unstable":
            o.settle_motion = (float("nan"), float("nan"))
            o.push_motion[:] = np.nan
    return out


def close_hand(
    object_name: str,
    obj_p_hand: np.ndarray,
    obj_q_hand: np.ndarray,
    synergy: str,
    protocol: GraspProtocol = DEFAULT_PROTOCOL,
) -> tuple[Scene, mujoco.MjData]:
    """Scene and data after the close, grip, release and settle of one posture, as the test
    runs them.

    For inspection and rendering (``scripts/show_grasp.py``); the grasp test itself batches
    these phases inside :func:`run_trials`.
    """
    p = as_positions(obj_p_hand, "obj_p_hand")
    q = as_unit_quaternions(obj_q_hand, "obj_q_hand")
    scene = _with_options(load_scene(object_name), protocol)
    steps = _Steps.of(protocol, scene.model.opt.timestep)
    data = mujoco.MjData(scene.model)
    (name,) = _check_synergy(synergy, 1)
    _placement_report(scene, data, p[0], q[0])
    name = _resolve_synergy(name, _palm_clearance(scene, data))
    init = _initial_states(scene, p, q, data)
    runner = rollout.Rollout(nthread=0)
    try:
        targets, states, _ = _close(scene, runner, [data], init, p, q, np.array([name]), steps,
                                    protocol, through_settle=not protocol.human_grip)  # fmt: skip
        last = states[:, -1]
        if protocol.human_grip:
            (grip_model,), states, _, _ = _grip_and_release(scene, runner, [data], last, targets, p, q, steps, protocol)
            last = states[:, -1]
            scene = dataclasses.replace(scene, model=grip_model)
    finally:
        runner.close()
    _set(scene, data, last[0], _hold_control(scene, targets[0], 0.0, p[0], q[0], protocol.release))
    return scene, data
