"""A Polhemus-FASTRAK-like recording: two sensors and their noise.

The teacher's true hand postures are turned into what the tracker would have written: one
sensor (station 1) on the back of the hand at the fixed mount transform ``HAND_T_SENSOR``, one
(station 2) on the object at ``object_mount(name)``, both measured in the transmitter's frame
at 120 Hz shared between the stations (60 frames per second), each reading disturbed by the
device's published accuracy, applied to each sensor separately:

* position: 0.03 in = 0.76 mm RMS on each of x, y and z;
* orientation: 0.15 deg RMS about each sensor axis (a rotation vector with independent
  N(0, 0.15 deg^2) components, composed on the sensor side).

The object-frame posture is then computed from the two readings the way the original study
did: ``obj_T_hand = (tx_T_objsensor objsensor_T_obj)^-1 tx_T_handsensor handsensor_T_hand``.

The ASCII log the device writes, and its reader, are :mod:`sim.teacher.tracker_log`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from graspaff.rotations import as_positions, as_unit_quaternions, canonicalize, quat_multiply
from sim.objects import get_object

__all__ = [
    "TRACKER_RATE_HZ",
    "POSITION_NOISE_M",
    "ORIENTATION_NOISE_DEG",
    "HAND_STATION",
    "OBJECT_STATION",
    "HAND_T_SENSOR",
    "TrackerNoise",
    "CableArtefact",
    "Recording",
    "object_mount",
    "simulate_recording",
    "postures_from_readings",
]

TRACKER_RATE_HZ = 120.0
"""Update rate of the device, shared between the active stations."""
POSITION_NOISE_M = 0.03 * 0.0254
"""Published static accuracy, RMS on each of x, y, z (0.03 in = 0.762 mm)."""
ORIENTATION_NOISE_DEG = 0.15
"""Published static accuracy of the sensor orientation, RMS per axis."""
HAND_STATION = 1
OBJECT_STATION = 2

#: Hand sensor mount (position in m, quaternion), hand frame -> sensor frame: on the back of
#: the hand over the middle of the palm (x = 45 mm from the wrist end, z = -28 mm: the back of
#: the hand's skin, 25 mm behind the palm surface, plus the sensor's half thickness), rotated
#: 180 deg about the hand's x axis so that the sensor's z points out of the back of the hand
#: and its cable leaves toward the wrist.  The reader undoes exactly this transform.
HAND_T_SENSOR: tuple[tuple[float, float, float], tuple[float, float, float, float]] = (
    (0.045, 0.0, -0.028),
    (0.0, 1.0, 0.0, 0.0),
)

# Where the object sensor sits (object frame), per object: taped to a surface the hand does
# not use, rotated 90 deg about the object's z so that sensor and object axes differ.
_YAW90 = (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))


def object_mount(object_name: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Mount transform ``obj_T_sensor`` (position in m, quaternion) of the object's sensor.

    hammer: on the butt cap of the handle (5 mm below the handle's end); spray bottle and plate:
    under the base's centre (5 mm below); spoon: on the back of the handle's end.
    """
    spec = get_object(object_name)
    d = spec.dims
    if spec.name == "spoon":
        return ((-0.5 * d["handle_thickness"] - 0.005, 0.0, 0.01), _YAW90)
    return ((0.0, 0.0, -0.005), _YAW90)


@dataclass(frozen=True)
class TrackerNoise:
    """Per-sensor measurement noise (RMS per axis); both default to the published accuracy."""

    position_sd_m: float = POSITION_NOISE_M
    orientation_sd_deg: float = ORIENTATION_NOISE_DEG

    def __post_init__(self) -> None:
        for name in ("position_sd_m", "orientation_sd_deg"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {v!r}")


@dataclass(frozen=True)
class CableArtefact:
    """A cable catching on something and pulling the hand sensor off its mount.

    In the takes it affects (each take independently with probability ``take_probability``),
    whenever the hand's azimuth about the object's z axis, ``atan2(y, x)`` of ``obj_p_hand``,
    is inside the sector ``center_deg +- width_deg / 2``, the sensor is displaced relative to
    the hand by ``shift_m`` (hand-frame metres) and turned by ``tilt_deg`` about the hand's y
    axis, with a raised-cosine ramp over the sector so the recording stays continuous.  The
    reader does not know about it, so those frames come out shifted: the plate recordings of
    the original study showed such a pulled-away sector.
    """

    center_deg: float = 90.0
    width_deg: float = 60.0
    shift_m: tuple[float, float, float] = (-0.02, 0.0, -0.01)
    tilt_deg: float = 8.0
    take_probability: float = 0.5

    def __post_init__(self) -> None:
        if not (0.0 < self.width_deg <= 360.0):
            raise ValueError(f"width_deg: must be in (0, 360], got {self.width_deg!r}")
        if not (0.0 <= self.take_probability <= 1.0):
            raise ValueError(f"take_probability: must be in [0, 1], got {self.take_probability!r}")
        s = np.asarray(self.shift_m, dtype=float)
        if s.shape != (3,) or not np.all(np.isfinite(s)):
            raise ValueError(f"shift_m: must be three finite numbers, got {self.shift_m!r}")
        object.__setattr__(self, "shift_m", tuple(float(x) for x in s))

    def weight(self, azimuth: np.ndarray) -> np.ndarray:
        """Strength in [0, 1] of the pull at each hand azimuth (rad)."""
        half = math.radians(self.width_deg) / 2.0
        d = np.angle(np.exp(1j * (azimuth - math.radians(self.center_deg))))
        w = 0.5 * (1.0 + np.cos(np.pi * d / half))
        return np.where(np.abs(d) < half, w, 0.0)


def _compose(p1, q1, p2, q2):
    """(p1, q1) * (p2, q2) for rigid transforms; broadcasting over rows."""
    R1 = Rotation.from_quat(q1, scalar_first=True)
    return p1 + R1.apply(p2), quat_multiply(q1, q2)


def _invert(p, q):
    R = Rotation.from_quat(q, scalar_first=True).inv()
    return -R.apply(p), R.as_quat(scalar_first=True)


@dataclass
class Recording:
    """Sensor readings in the transmitter frame (SI units), one row per record.

    Attributes
    ----------
    time : (M,) seconds; station : (M,) int (1 = hand, 2 = object);
    tx_p_sensor : (M, 3) metres; tx_q_sensor : (M, 4) scalar-first;
    hand_T_sensor, obj_T_sensor : the mounts ((3,), (4,)) or None when unknown;
    object_name : str or None.
    """

    time: np.ndarray
    station: np.ndarray
    tx_p_sensor: np.ndarray
    tx_q_sensor: np.ndarray
    hand_T_sensor: tuple | None = None
    obj_T_sensor: tuple | None = None
    object_name: str | None = None

    def __len__(self) -> int:
        return int(self.time.shape[0])


def simulate_recording(
    obj_p_hand: np.ndarray,
    obj_q_hand: np.ndarray,
    time: np.ndarray,
    take: np.ndarray,
    *,
    object_name: str,
    rng: np.random.Generator,
    noise: TrackerNoise | None = TrackerNoise(),
    artefact: CableArtefact | None = None,
) -> Recording:
    """Turn true object-frame postures into the two stations' readings.

    Each take puts the object at a new place in the transmitter frame (upright, random yaw,
    26-38 cm from the transmitter, well inside the range of the published accuracy).  Frame
    ``k`` gives the hand record at ``time[k]`` and the object record half a device period
    later.

    Parameters
    ----------
    obj_p_hand, obj_q_hand
        True postures (N, 3), (N, 4).
    time, take
        Time stamps (s, increasing) and take index per frame.
    object_name
        Selects the object sensor's mount.
    rng
        Source of the placements and noise.
    noise
        Per-sensor noise, or None for exact readings.
    artefact
        Optional cable artefact (off when None).

    Returns
    -------
    Recording
        2N records, interleaved hand, object, hand, object, ...
    """
    p = as_positions(obj_p_hand, "obj_p_hand")
    q = as_unit_quaternions(obj_q_hand, "obj_q_hand")
    n = p.shape[0]
    time = np.asarray(time, dtype=float)
    take = np.asarray(take)
    if time.shape != (n,) or take.shape != (n,):
        raise ValueError(f"time, take: must have shape ({n},), got {time.shape}, {take.shape}")
    if n > 1 and np.any(np.diff(time) <= 0):
        raise ValueError("time: must be strictly increasing")
    hand_p_s, hand_q_s = (np.asarray(v, float) for v in HAND_T_SENSOR)
    obj_p_os, obj_q_os = (np.asarray(v, float) for v in object_mount(object_name))

    takes, inverse = np.unique(take, return_inverse=True)
    k = takes.size
    yaw = rng.uniform(-np.pi, np.pi, k)
    tx_p_obj_take = np.column_stack(
        [rng.uniform(0.25, 0.35, k), rng.uniform(-0.08, 0.08, k), rng.uniform(0.05, 0.12, k)]
    )
    tx_q_obj_take = np.column_stack([np.cos(yaw / 2), np.zeros(k), np.zeros(k), np.sin(yaw / 2)])
    tx_p_obj, tx_q_obj = tx_p_obj_take[inverse], tx_q_obj_take[inverse]

    # True sensor poses; the cable pull moves the hand sensor relative to the hand.
    hs_p, hs_q = np.broadcast_to(hand_p_s, (n, 3)).copy(), np.broadcast_to(hand_q_s, (n, 4)).copy()
    if artefact is not None:
        hit = rng.random(k) < artefact.take_probability
        w = artefact.weight(np.arctan2(p[:, 1], p[:, 0])) * hit[inverse]
        hs_p = hs_p + w[:, None] * np.asarray(artefact.shift_m)
        tilt = Rotation.from_rotvec(np.outer(w * math.radians(artefact.tilt_deg), [0.0, 1.0, 0.0]))
        hs_q = (tilt * Rotation.from_quat(hs_q, scalar_first=True)).as_quat(scalar_first=True)
    tx_p_hand, tx_q_hand = _compose(tx_p_obj, tx_q_obj, p, q)
    tx_p_hs, tx_q_hs = _compose(tx_p_hand, tx_q_hand, hs_p, hs_q)
    tx_p_os, tx_q_os = _compose(tx_p_obj, tx_q_obj, obj_p_os, obj_q_os)

    tx_p = np.empty((2 * n, 3))
    tx_q = np.empty((2 * n, 4))
    tx_p[0::2], tx_q[0::2] = tx_p_hs, tx_q_hs
    tx_p[1::2], tx_q[1::2] = tx_p_os, tx_q_os
    if noise is not None:
        tx_p = tx_p + rng.normal(0.0, noise.position_sd_m, tx_p.shape)
        dR = Rotation.from_rotvec(rng.normal(0.0, math.radians(noise.orientation_sd_deg), (2 * n, 3)))
        tx_q = (Rotation.from_quat(tx_q, scalar_first=True) * dR).as_quat(scalar_first=True)
    times = np.empty(2 * n)
    times[0::2] = time
    times[1::2] = time + 1.0 / TRACKER_RATE_HZ
    station = np.tile([HAND_STATION, OBJECT_STATION], n)
    return Recording(
        time=times,
        station=station,
        tx_p_sensor=tx_p,
        tx_q_sensor=canonicalize(tx_q),
        hand_T_sensor=(tuple(hand_p_s), tuple(hand_q_s)),
        obj_T_sensor=(tuple(obj_p_os), tuple(obj_q_os)),
        object_name=object_name,
    )


def postures_from_readings(
    recording: Recording,
    *,
    hand_T_sensor: tuple | None = None,
    obj_T_sensor: tuple | None = None,
    max_pair_dt: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Object-frame hand postures from a recording, undoing both mount transforms.

    Every hand record is paired with the object record nearest in time; hand records with no
    object record within ``max_pair_dt`` (default: one full device cycle over both stations,
    2 / 120 s) are dropped and counted.

    Parameters
    ----------
    recording
        The readings.
    hand_T_sensor, obj_T_sensor
        Mounts ((3,) m, (4,) quaternion); default: those stored in the recording.
    max_pair_dt
        Pairing tolerance in seconds.

    Returns
    -------
    time : (K,) hand-record times
    obj_p_hand : (K, 3)
    obj_q_hand : (K, 4), canonical sign (w >= 0)
    n_unpaired : int
    """
    hand_T_sensor = hand_T_sensor if hand_T_sensor is not None else recording.hand_T_sensor
    obj_T_sensor = obj_T_sensor if obj_T_sensor is not None else recording.obj_T_sensor
    if hand_T_sensor is None:
        raise ValueError("hand_T_sensor: the hand sensor's mount is unknown; pass it")
    if obj_T_sensor is None:
        raise ValueError("obj_T_sensor: the object sensor's mount is unknown; pass it")
    if max_pair_dt is None:
        max_pair_dt = 2.0 / TRACKER_RATE_HZ
    hand = np.flatnonzero(recording.station == HAND_STATION)
    obj = np.flatnonzero(recording.station == OBJECT_STATION)
    if hand.size == 0 or obj.size == 0:
        raise ValueError(
            f"recording: needs records of station {HAND_STATION} (hand) and {OBJECT_STATION} "
            f"(object), got {hand.size} and {obj.size}"
        )
    # A device cycle writes station 1 then station 2: pair each hand record with the object
    # record that follows it, else the one before it (a skipped line), within max_pair_dt.
    t_obj = recording.time[obj]
    order = np.argsort(t_obj, kind="stable")
    t_sorted = t_obj[order]
    t_hand = recording.time[hand]
    nxt = np.searchsorted(t_sorted, t_hand, side="left")
    prv = nxt - 1
    nxt_c, prv_c = np.minimum(nxt, t_sorted.size - 1), np.maximum(prv, 0)
    nxt_ok = (nxt < t_sorted.size) & (t_sorted[nxt_c] - t_hand <= max_pair_dt)
    prv_ok = (prv >= 0) & (t_hand - t_sorted[prv_c] <= max_pair_dt)
    j = np.where(nxt_ok, nxt_c, prv_c)
    ok = nxt_ok | prv_ok
    h = hand[ok]
    o = obj[order[j[ok]]]

    hp, hq = (np.asarray(v, float) for v in hand_T_sensor)
    op, oq = (np.asarray(v, float) for v in obj_T_sensor)
    sensor_p_hand, sensor_q_hand = _invert(hp, hq)
    tx_p_obj, tx_q_obj = _compose(recording.tx_p_sensor[o], recording.tx_q_sensor[o], *_invert(op, oq))
    tx_p_hand, tx_q_hand = _compose(
        recording.tx_p_sensor[h], recording.tx_q_sensor[h], sensor_p_hand, sensor_q_hand
    )
    obj_p_tx, obj_q_tx = _invert(tx_p_obj, tx_q_obj)
    obj_p_hand, obj_q_hand = _compose(obj_p_tx, obj_q_tx, tx_p_hand, tx_q_hand)
    return recording.time[h], obj_p_hand, canonicalize(obj_q_hand), int(hand.size - h.size)
