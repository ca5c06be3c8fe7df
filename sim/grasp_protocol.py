"""The grasp protocol: the durations, limits and loads of the physical grasp test as a value.

A :class:`GraspProtocol` says how long each phase of the test lasts, how far the object may
move, how hard it is pushed and how the hand grips and lets go (the steps themselves are
described in :mod:`sim.grasp_test`, which runs them); the defaults are the module constants
below, docs/spec.md §7 made precise. Three protocols are named (:data:`PROTOCOLS`):

* :data:`REFERENCE_PROTOCOL` (``"reference"``) runs every step to its end;
* :data:`DEFAULT_PROTOCOL` (``"default"``) establishes the same criteria more cheaply, stopping
  a trial once it has failed and a push once it is decided: every figure of the project rests on it;
* :data:`FORMER_PROTOCOL` (``"former"``) is the test the project used before the reference,
  kept for comparison: weld hold dropped at once after the close, no grip phase, the actuators'
  full squeeze, motion judged from the post-settle pose.

:func:`parse_protocol` reads a protocol from a command line (``NAME`` or
``NAME:field=value,...``). This module imports no simulator (an import-linter contract keeps
it so): configurations and command lines can name and check a protocol without MuJoCo.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

PENETRATION_LIMIT = 0.002
MAX_DISPLACEMENT = 0.02
MAX_ROTATION = float(np.deg2rad(15.0))
PUSH_LOAD = 1.0  # push force in units of the object's weight m g
MIN_CONTACT_BODIES = 2
GRIP_MARGIN = 1.5  # safety factor of the grip over the least that holds the push (10-40 % in people, plus the floor)
GRIP_MIN_SPREAD = 0.01  # m: the least lever of a grasp's contacts against a turning load
GRIP_FLOOR = 5.0  # N: the least a person squeezes even a featherweight object with
CLOSE_TIME = 0.8
CLOSE_STRENGTH = 0.05  # fraction of its servos' force limits a touching digit presses with (the guarded close, docs/sim.md)
TOUCH_CHECK_TIME = 0.005  # s between two looks at which digits touch, while the fingers close
GRIP_CHECK_TIME = 0.005  # s between two readings of a followed grip (10 ms is at the edge, docs/sim.md)
GRIP_BAND = 0.1  # fraction of its target the followed grip may stray before it is corrected (people: 10-40 % margins)
GRIP_TIME = 0.2  # of the placement protocol; the former protocol has no grip phase
RELEASE_TIME = 0.2  # of the placement protocol's ramp
SETTLE_TIME = 0.2
PUSH_TIME = 1.0
RECORD_RATE = 50.0  # Hz of the recorded hand_p_obj / hand_q_obj
APPROACH_STEP = 0.001
APPROACH_MAX = 0.05
MAX_SPEED = 50.0  # m/s of any material point: far beyond any grasping motion (a flung spoon: 3 m/s)
# A push is decided once the object has rested in the hand for REST_TIME and its motion, carried on at
# the rest rates to the end of the push, stays within REST_MARGIN of the limits; the values are those
# of the sweep in docs/sim.md ("Ending a push that is decided") that keep the verdicts
REST_SPEED = 0.001  # m/s of the centre of mass relative to the hand
REST_TURN_RATE = 0.01  # rad/s relative to the hand: the binding one (held grasps turn slowly to the end)
REST_TIME = 0.1
REST_MARGIN = 0.75
GRAVITY = 9.81
# s: the step at which the verdicts are converged (1 ms against 0.25 ms, docs/sim.md "A verdict converged in
# the time step"); the scenes' own 2 ms is not
TIMESTEP = 0.001
# Objects whose verdicts converge only at a finer step, run at TIMESTEP divided by their divisor. The
# spray bottle: on 300 mixed postures its verdicts agree with those at 0.0625 ms on 95.0 % at 1 ms, 96.3 % at
# 0.5 ms and 97.3 % at 0.25 ms (the criterion's 97 % against a step 4x finer): its centre of mass hangs 17 cm
# below the grip, so a push's step error in the turn of the grip carries it across the 2 cm limit
# (docs/sim.md, "The spray bottle's own step"). The other objects converge at TIMESTEP.
STEP_DIVISORS = (("spray_bottle", 4),)
# The other hand's hold while the fingers close: a person's relaxed arm, whose endpoint stiffness is a few
# hundred to about a thousand N/m with a damping of the order of 10 N s/m (Mussa-Ivaldi, Hogan & Bizzi 1985;
# Tsuji et al. 1995; Dolan, Friedman & Nagurka 1993; docs/sim.md "A hold in SI units"), the same for every object
HOLD_STIFFNESS = 1000.0  # N/m
HOLD_DAMPING = 10.0  # N s/m

PUSH_DIRECTIONS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64
)
PUSH_PHASES = ("push_+x", "push_-x", "push_+y", "push_-y", "push_+z", "push_-z")
PHASES = ("close", "grip", "release", "settle", *PUSH_PHASES)
"""Phase labels of the recorded samples, in protocol order."""
RELEASE_MODES = ("ramp", "drop")
REFERENCES = ("placement", "release", "settle")
TOUCH_RESPONSES = ("yield", "stop")
GRIP_HOLDS = ("spring", "damper")
GRIP_CONTROLS = ("set", "follow")


@dataclass(frozen=True)
class GraspProtocol:
    """Durations (s), limits and loads of the grasp test; the defaults are docs/spec.md §7.

    Attributes
    ----------
    close_time, grip_time, release_time, settle_time, push_time : float
        Phase durations (s), rounded to whole time steps of the scene (``release_time`` may
        be 0: the hold is then dropped at once).
    close_strength : float
        Fraction, in (0, 1], of its servos' force limits a digit keeps once it touches the object
        during the close (default :data:`CLOSE_STRENGTH`, with ``touch_response="stop"`` the
        guarded close of docs/sim.md: a person closes gently on what the other hand holds
        loosely): the fingers move at the hand's full strength (its joints' damping
        needs it for a close in ``close_time``) and squeeze the held object, and push it against
        the hold, with this fraction of it. 1: the servos keep their full strength throughout
        the close. The grip phase then sets the squeeze from the one found at the end of the
        close (:func:`sim.controls.grip_model`); without ``human_grip`` the rest of the trial
        runs at the close's.
    touch_check_time : float
        With ``close_strength < 1`` or a guarded close, the close runs in rollouts of this
        length (s), after each of which the digits that touch the object are found; a digit's
        servos are the ones whose joint moves a body that touches
        (:func:`sim.controls.touch_model`).
    touch_response : str
        What a digit's servos do once it touches during the close. ``"yield"`` (with
        ``close_strength < 1``, the preload close): they keep moving towards the synergy's
        targets with ``close_strength`` of their force limits, so a push on the digit moves it,
        and the grip phase starts from those limits. ``"stop"`` (the guarded close): they stop
        where the digit touched and press there with ``close_strength`` of their force limits,
        at the servo's full stiffness (:func:`sim.controls.press_posture`), so the digit neither
        pushes the held object on nor gives way to it; the grip phase starts from every servo
        at ``close_strength`` of its limits. The default.
    grip_hold : str
        The hold from the start of the grip until it is released: ``"spring"`` holds the object
        at its placed pose as during the close; ``"damper"`` lets go of the pose and keeps the
        damping (the springs' stiffness set to zero, :func:`sim.controls.yielding_hold`), as the
        other hand follows the object once the fingers are on it, so the grip finds its own
        equilibrium while the motion is still damped. ``"damper"`` needs ``human_grip`` and
        ``release="ramp"``.
    grip_control : str
        How the grip is held to its target (``grip_margin`` etc. below). ``"set"``: once, from the
        contacts at the end of the close (:func:`sim.controls.grip_model`); through the pushes the
        servos then hold the settled posture with the hand's full strength behind it, so a push
        raises the grip as far as the posture's stiffness asks. ``"follow"`` (grip–load coupling,
        Westling & Johansson 1984): the grip is read every ``grip_check_time`` and, once it strays
        beyond ``grip_band`` of its target, scaled back to it (:func:`sim.controls.grip_correction`):
        through the grip, release and settle the digits' strength (force limits), with the target
        set for the expected load (``grip_load``); through each push the servos' set torques at
        the posture's stiffness (:func:`sim.controls.regrip`), with the target set for the push's
        load (``push_load``: the object's weight is the push, gravity is off) plus the push's
        force: the contacts carry the push, so the sum of their normal forces is the squeeze plus
        as much as the push's reaction (when a digit or the palm bears it), and the squeeze is held
        to its target, not relaxed by the reaction. ``"follow"`` (the default) needs ``human_grip``.
    grip_check_time : float
        Seconds between two readings of a followed grip (the rollouts are cut there), rounded to
        whole time steps, at least one: at the 1 ms step 0.001 reads at every step.
    grip_band : float
        Fraction in (0, 1) of its target by which a followed grip may stray uncorrected.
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
    human_grip : bool
        After the close, set the squeeze to a human range for the rest of the trial (the grip
        phase); False: the fingers keep the actuators' full squeeze.
    reference : str
        ``"placement"``: motion is judged from the object's pose relative to the hand at
        placement, from the start of the release on; ``"release"``: from its pose at the start
        of the release (still held: the close has put the object where the fingers hold it),
        from then on; ``"settle"``: from the post-settle pose,
        over the pushes only.
    approach : bool
        Back a posture that penetrates deeper than the limit off along the hand's −z until it
        is clear, then close (the approach mode of docs/spec.md §7).
    approach_step, approach_max : float
        Step and largest total back-off of the approach (m).
    record_rate : float
        Sampling rate (Hz) of the recorded motion (``record=True``); at most one per step.
    max_speed : float
        Material-point speed (m/s) above which a simulation counts as diverged.
    timestep : float or None
        Simulation time step (s), default :data:`TIMESTEP`, the step at which the verdicts are
        converged; None: the scene's own (``models/mjcf/common/options.xml``, 2 ms).
    step_divisors : tuple of (str, int)
        Objects that run at a finer step: ``(object name, divisor)`` pairs, each object at
        ``timestep`` (or the scene's own) divided by its divisor (default :data:`STEP_DIVISORS`,
        the spray bottle at a quarter). A protocol at a finer ``timestep`` keeps the divisors,
        so "the same test at a step 4x finer" is 4x finer for every object.
    contact_timeconst, contact_dampratio : float or None
        The contacts' ``solref`` (time constant in s, damping ratio) on every geom of the
        scene; None: each geom's own (``models/mjcf/common/defaults.xml``). MuJoCo holds the
        time constant to at least two time steps.
    hold_stiffness, hold_turn_stiffness : float or None
        The hold's springs along and about each world axis, N/m and N·m/rad, the same for every
        object (default :data:`HOLD_STIFFNESS`, a person's relaxed arm); None: the scene's own
        (a natural frequency of ``sim.scene.HOLD_FREQUENCY`` for the object's mass and inertia,
        the hold before issue 20). ``hold_turn_stiffness`` None with a ``hold_stiffness``:
        a grip over the object's extent, ``hold_stiffness`` times the object's squared radius of
        gyration about each axis (:func:`sim.scene.hold_gains`).
    hold_damping, hold_turn_damping : float or None
        The hold's dampers, N·s/m and N·m·s/rad (the actuators' velocity terms, which the
        ``implicitfast`` integrator treats implicitly; default :data:`HOLD_DAMPING` and, about
        the axes, that times the squared radius of gyration); None: critical for the springs and the
        object's mass and inertia, or, for ``hold_turn_damping`` with a ``hold_damping``, that
        times the squared radius of gyration.
    impratio : float or None
        Ratio of frictional to normal constraint impedance (``mjOption.impratio``); None: the
        scene's own.
    noslip_iterations : int or None
        Iterations of MuJoCo's noslip post-processor (``mjOption.noslip_iterations``, 0: off);
        None: the scene's own.
    segment_time : float
        The pushes run in segments of this length (s), each a rollout from where the last one
        ended (the solver's warm start zero at each start); 0: each push is one rollout.
    stop_failed : bool
        Stop a trial as soon as its verdict is a failure: after the settle when the release
        and settle already moved the object beyond the limits, and after any push segment in
        which a push did or the simulation went unstable. The verdict is that of the trial
        run to its end (the motion limits are over the running maximum, so a trial that broke
        one cannot pass later); its motion measures cover the steps run.
    stop_at_rest : bool
        End a push at the first step at which the object has been at rest relative to the
        hand for ``rest_time`` (every step's centre-of-mass speed at most ``rest_speed`` and
        turn rate at most ``rest_turn_rate``) and its motion, carried on at those rates for the
        rest of the push, stays within ``rest_margin`` times both motion limits
        (:func:`sim.rest.rest_stops`). The push is judged on the steps run; its contacts are
        counted where it ended.
    rest_speed, rest_turn_rate, rest_time, rest_margin : float
        The rest criterion of ``stop_at_rest``: m/s, rad/s, s, and a fraction in (0, 1].
    """

    close_time: float = CLOSE_TIME
    close_strength: float = CLOSE_STRENGTH
    touch_check_time: float = TOUCH_CHECK_TIME
    touch_response: str = "stop"
    grip_hold: str = "spring"
    grip_control: str = "follow"
    grip_check_time: float = GRIP_CHECK_TIME
    grip_band: float = GRIP_BAND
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
    timestep: float | None = TIMESTEP
    step_divisors: tuple[tuple[str, int], ...] = STEP_DIVISORS
    contact_timeconst: float | None = None
    contact_dampratio: float | None = None
    hold_stiffness: float | None = HOLD_STIFFNESS
    hold_turn_stiffness: float | None = None
    hold_damping: float | None = HOLD_DAMPING
    hold_turn_damping: float | None = None
    impratio: float | None = None
    noslip_iterations: int | None = None
    segment_time: float = 0.0
    stop_failed: bool = False
    stop_at_rest: bool = False
    rest_speed: float = REST_SPEED
    rest_turn_rate: float = REST_TURN_RATE
    rest_time: float = REST_TIME
    rest_margin: float = REST_MARGIN

    def __post_init__(self) -> None:
        for name in ("close_time", "settle_time", "push_time", "max_displacement", "max_rotation",
                     "friction_scale", "approach_step", "record_rate", "max_speed", "rest_speed", "rest_turn_rate",
                     "rest_time", "rest_margin", "close_strength", "touch_check_time", "grip_check_time",
                     "grip_band"):  # fmt: skip
            _check_number(self, name, positive=True)
        for name in ("grip_time", "release_time", "penetration_limit", "push_load", "grip_margin", "grip_floor",
                     "grip_load", "approach_max", "segment_time"):  # fmt: skip
            _check_number(self, name, positive=False)
        for name in ("timestep", "contact_timeconst", "contact_dampratio", "impratio", "hold_stiffness",
                     "hold_turn_stiffness", "hold_damping", "hold_turn_damping"):
            if getattr(self, name) is not None:
                _check_number(self, name, positive=True)
        if self.hold_stiffness is None and self.hold_turn_stiffness is not None:
            raise ValueError(f"hold_turn_stiffness needs a hold_stiffness, got {self.hold_turn_stiffness!r} "
                             "and None")
        _check_step_divisors(self.step_divisors)
        k = self.noslip_iterations
        if k is not None and (isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0):
            raise ValueError(f"noslip_iterations must be None or a non-negative integer, got {k!r}")
        n = self.min_contact_bodies
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"min_contact_bodies must be a positive integer, got {n!r}")
        if self.release not in RELEASE_MODES:
            raise ValueError(f"release must be one of {list(RELEASE_MODES)}, got {self.release!r}")
        if self.release == "ramp" and self.release_time == 0:
            raise ValueError("release_time must be positive for the 'ramp' release")
        if self.touch_response not in TOUCH_RESPONSES:
            raise ValueError(f"touch_response must be one of {list(TOUCH_RESPONSES)}, got {self.touch_response!r}")
        if self.grip_hold not in GRIP_HOLDS:
            raise ValueError(f"grip_hold must be one of {list(GRIP_HOLDS)}, got {self.grip_hold!r}")
        if self.grip_hold == "damper" and (self.release != "ramp" or not self.human_grip):
            raise ValueError("grip_hold='damper' needs a grip phase (human_grip) and the 'ramp' release (the "
                             f"drop's weld has no damper), got human_grip={self.human_grip!r}, "
                             f"release={self.release!r}")
        if self.grip_control not in GRIP_CONTROLS:
            raise ValueError(f"grip_control must be one of {list(GRIP_CONTROLS)}, got {self.grip_control!r}")
        if self.grip_control == "follow" and not self.human_grip:
            raise ValueError("grip_control='follow' needs a grip phase (human_grip), got human_grip=False")
        if self.grip_band >= 1:
            raise ValueError(f"grip_band must be a fraction of the grip's target in (0, 1), got {self.grip_band!r}")
        if self.reference not in REFERENCES:
            raise ValueError(f"reference must be one of {list(REFERENCES)}, got {self.reference!r}")
        if self.close_strength > 1:
            raise ValueError("close_strength must be a fraction of the force limits in (0, 1], "
                             f"got {self.close_strength!r}")
        if self.rest_margin > 1:
            raise ValueError(f"rest_margin must be a fraction of the limits in (0, 1], got {self.rest_margin!r}")
        for name in ("human_grip", "approach", "stop_failed", "stop_at_rest"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")

    @classmethod
    def from_dict(cls, fields: dict) -> GraspProtocol:
        """The protocol of ``dataclasses.asdict(protocol)``, also after a JSON round trip (which
        turns the ``step_divisors`` pairs into lists)."""
        pairs = fields.get("step_divisors", ())  # a record made before the field ran every object at one step
        return cls(**{**fields, "step_divisors": tuple(tuple(pair) for pair in pairs)})

    def step_on(self, scene_timestep: float, object_name: str | None = None) -> float:
        """The time step (s) the test runs ``object_name`` at on a scene whose own is
        ``scene_timestep``: ``timestep`` (or the scene's), divided by the object's step divisor.
        ``object_name`` None: the protocol's step before any divisor."""
        step = scene_timestep if self.timestep is None else self.timestep
        return step / dict(self.step_divisors).get(object_name, 1)

    def grip_force_target(self, mass: float, friction: float, lever_ratio: float = 0.0,
                          load: float | None = None) -> float:
        """Total normal force (N) the grip is set to for an object of ``mass`` (kg) and
        documented sliding ``friction``, held ``lever_ratio`` times the grasp's spread away from
        its centre of mass (:func:`sim.contacts.grasp_lever_ratio`), against a ``load`` in units
        of the object's weight (default ``grip_load``, the load a person expects)."""
        load = self.grip_load if load is None else load
        need = load * mass * GRAVITY / friction * (1.0 + lever_ratio)
        return self.grip_margin * need + self.grip_floor



def _check_step_divisors(step_divisors: object) -> None:
    if not isinstance(step_divisors, tuple):
        raise ValueError(f"step_divisors must be a tuple of (object name, divisor) pairs, got {step_divisors!r}")
    for pair in step_divisors:
        if not (isinstance(pair, tuple) and len(pair) == 2 and _is_step_divisor(*pair)):
            raise ValueError(f"step_divisors: each item must be (object name, integer >= 1), got {pair!r}")
    names = [name for name, _ in step_divisors]
    if len(set(names)) < len(names):
        raise ValueError(f"step_divisors: an object is named twice in {step_divisors!r}")


def _is_step_divisor(name: object, divisor: object) -> bool:
    integer = isinstance(divisor, (int, np.integer)) and not isinstance(divisor, bool)
    return isinstance(name, str) and bool(name) and integer and divisor >= 1


def _parse_step_divisors(value: str) -> tuple[tuple[str, int], ...]:
    """``step_divisors`` from a command line: ``NAME:DIVISOR;...``, or empty / ``none`` for none."""
    if value.lower() in ("", "none"):
        return ()
    pairs = []
    for item in value.split(";"):
        name, sep, divisor = item.partition(":")
        if not sep or not divisor.strip().isdigit():
            raise ValueError(f"step_divisors={value!r}: each item must be OBJECT:DIVISOR (an integer), got {item!r}")
        pairs.append((name.strip(), int(divisor)))
    return tuple(pairs)


def _check_number(grasp_protocol: GraspProtocol, name: str, *, positive: bool) -> None:
    value = getattr(grasp_protocol, name)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        kind = "positive" if positive else "non-negative"
        raise ValueError(f"{name} must be finite and {kind}, got {value!r}")


REFERENCE_PROTOCOL = GraspProtocol()
"""docs/spec.md §7 made precise, every step run to its end: the object held as a person's relaxed
other hand holds it (:data:`HOLD_STIFFNESS`), the fingers closed gently on it (the guarded
close), a human-range grip that follows its load, the hold ramped down, motion judged from the
pose at placement, so that the test judges the grasp that was placed (the former test let the
jump at the release and a squeeze of 30-400 x m g pass), at the converged step :data:`TIMESTEP`. The
verdicts of :data:`DEFAULT_PROTOCOL` are judged against it (``scripts/verdict_agreement.py``)."""

# s: the pushes run in rollouts this long, after each of which the trials that failed and the pushes that
# are decided leave; each boundary restarts the solver's warm start (docs/sim.md, "Ending a push that is
# decided": the segment sweep)
PUSH_SEGMENT_TIME = 0.05

DEFAULT_PROTOCOL = dataclasses.replace(REFERENCE_PROTOCOL, segment_time=PUSH_SEGMENT_TIME, stop_failed=True,
                                       stop_at_rest=True)
"""The reference's criteria, its durations and its physics, with what is decided not simulated
further: a trial that failed stops (after the settle when the release already moved the object
too far, after the push segment that moved it too far), and a push ends at the step at which
the object has rested in the hand for :data:`REST_TIME` with its remaining motion bounded well
inside the limits (:func:`sim.rest.rest_stops`). Every figure of the project rests on it;
``docs/sim.md`` reports its verdict agreement with the reference."""

FORMER_PROTOCOL = GraspProtocol(
    grip_time=0.0, release_time=0.0, release="drop", human_grip=False, reference="settle", close_strength=1.0,
    touch_response="yield", grip_control="set", timestep=None, step_divisors=(), hold_stiffness=None,
    hold_damping=None
)
"""The test the project used before the reference, for comparison only (``docs/sim.md``): the
weld dropped at once after the close, the fingers' full squeeze, motion judged from the
post-settle pose, so the jump at the release and a grip of 30-400 x m g go unnoticed."""

PROTOCOLS = MappingProxyType(
    {"default": DEFAULT_PROTOCOL, "reference": REFERENCE_PROTOCOL, "former": FORMER_PROTOCOL}
)
"""The named protocols ``evaluate_postures(..., grasp_protocol=NAME)`` accepts."""


def get_protocol(grasp_protocol: GraspProtocol | str) -> GraspProtocol:
    """A :class:`GraspProtocol` itself, or the one of :data:`PROTOCOLS` named ``grasp_protocol``."""
    if isinstance(grasp_protocol, GraspProtocol):
        return grasp_protocol
    if isinstance(grasp_protocol, str) and grasp_protocol in PROTOCOLS:
        return PROTOCOLS[grasp_protocol]
    raise ValueError(
        f"grasp_protocol must be a sim.GraspProtocol or one of {list(PROTOCOLS)}, got {grasp_protocol!r}"
    )


def parse_protocol(text: str) -> GraspProtocol:
    """The protocol a command line names: ``NAME`` (a key of :data:`PROTOCOLS`) or
    ``NAME:field=value,...``, that protocol with some fields of :class:`GraspProtocol` replaced.

    A boolean field reads ``1``/``true``/``yes`` as true and anything else as false, a string
    field takes the text as it is, a number field the number (converted to the field's type), a
    field that may be None (``timestep``, the hold's, ...) reads ``none`` as None: the scene's own,
    and ``step_divisors`` reads ``OBJECT:DIVISOR;...`` (empty or ``none``: no object runs finer).

    Raises
    ------
    ValueError
        Unknown protocol name, an item that is not ``field=value`` of a field of
        :class:`GraspProtocol` (the message names the item and lists the fields), a field
        given twice, a value that is not a number where the field holds one, or a value the
        protocol refuses.
    """
    name, _, overrides = text.partition(":")
    grasp_protocol = get_protocol(name)
    if not overrides:
        return grasp_protocol
    fields = sorted(f.name for f in dataclasses.fields(GraspProtocol))
    changes: dict[str, object] = {}
    for item in overrides.split(","):
        key, sep, value = item.partition("=")
        if not sep or key not in fields:
            raise ValueError(f"{item!r} is not field=value of sim.GraspProtocol (fields: {fields})")
        if key in changes:  # which one was meant is not ours to guess
            raise ValueError(f"{text!r} gives the field {key} twice")
        current = getattr(grasp_protocol, key)
        if key == "step_divisors":
            changes[key] = _parse_step_divisors(value)
        elif value.lower() == "none" and "None" in str(_annotation(key)):
            changes[key] = None
        elif isinstance(current, bool):
            changes[key] = value.lower() in ("1", "true", "yes")
        elif isinstance(current, str):
            changes[key] = value
        else:
            kind = type(current) if current is not None else _optional_type(key)
            try:
                changes[key] = kind(float(value))
            except ValueError:
                raise ValueError(f"{item!r}: {key} takes a number, got {value!r}") from None
    return dataclasses.replace(grasp_protocol, **changes)


def _annotation(name: str) -> object:
    """The declared type of the field ``name`` of :class:`GraspProtocol` (``float | None`` etc.)."""
    return {f.name: f.type for f in dataclasses.fields(GraspProtocol)}[name]


def _optional_type(name: str) -> type:
    """The number type of a field whose value is None (``int | None`` or ``float | None``)."""
    return int if str(_annotation(name)).startswith("int") else float


@dataclass(frozen=True)
class PhaseSteps:
    """Whole time steps of each phase of a protocol on a scene's time step.

    Attributes
    ----------
    close, grip, release, settle, push : int
        Steps of each phase (settle and push at least one).
    touch_check : int
        Steps between two looks at the touching digits during the close
        (:attr:`GraspProtocol.touch_check_time`).
    grip_check : int
        Steps between two readings of a followed grip (:attr:`GraspProtocol.grip_check_time`).
    segment : int
        Steps of one push segment (:attr:`GraspProtocol.segment_time`; the whole push when 0).
    rest : int
        Steps the object must rest before a push may end (:attr:`GraspProtocol.rest_time`).
    stride : int
        Steps between two recorded samples (:attr:`GraspProtocol.record_rate`).
    """

    close: int
    grip: int
    release: int
    settle: int
    push: int
    touch_check: int
    grip_check: int
    segment: int
    rest: int
    stride: int

    @classmethod
    def of(cls, grasp_protocol: GraspProtocol, dt: float) -> PhaseSteps:
        """The phases of ``grasp_protocol`` at a time step of ``dt`` seconds."""

        def n(t: float) -> int:
            return int(round(t / dt))

        return cls(
            close=n(grasp_protocol.close_time),
            grip=n(grasp_protocol.grip_time),
            release=n(grasp_protocol.release_time),
            settle=max(1, n(grasp_protocol.settle_time)),
            push=max(1, n(grasp_protocol.push_time)),
            touch_check=max(1, n(grasp_protocol.touch_check_time)),
            grip_check=max(1, n(grasp_protocol.grip_check_time)),
            segment=max(1, n(grasp_protocol.segment_time)) if grasp_protocol.segment_time > 0
            else max(1, n(grasp_protocol.push_time)),
            rest=max(1, n(grasp_protocol.rest_time)),
            stride=max(1, n(1.0 / grasp_protocol.record_rate)),
        )
