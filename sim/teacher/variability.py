"""Human variability of a demonstrating teacher, as continuous sweeps sampled at the tracker rate.

A person demonstrating a grasp does not hold one pose: the hand moves around the object in
*takes* (continuous recordings), the approach angle and the position along the grasped part
drift, the wrist rolls and tilts by a few degrees, and the hand's aperture moves it by
millimetres relative to the grasp reference point.  Every one of these is modelled here as a
smooth path sampled at the tracker's frame rate, so neighbouring frames are correlated the way
consecutive frames of a real recording are:

* wobbles (wrist roll, tilt, the approach angle of Watson-family grasps, the aperture shift)
  are stationary Ornstein–Uhlenbeck processes with standard deviation ``*_sd`` and correlation
  time ``correlation_time_s``;
* the approach angle of a girdle-family grasp is a sweep around the axis: every take covers a
  whole number of revolutions (about one per ``revolution_period_s``) at a speed modulated by
  an OU process, so over a take every angle is visited;
* the position along the grasped part is the integral of an OU velocity folded back into the
  band (a reflected smooth walk), which visits the band roughly uniformly.

Everything draws from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

__all__ = ["Variability", "Sweep", "sample_sweep", "ou_process"]


@dataclass(frozen=True)
class Variability:
    """Parameters of the teacher's variability; override with ``dataclasses.replace``.

    Attributes
    ----------
    frame_rate_hz
        Frames per second of one recording: the tracker's 120 Hz shared between its two
        stations (hand and object sensor) gives 60 frames per second.
    take_duration_s
        Length of one continuous take; a type's frames are split into takes of this length.
    take_gap_s
        Pause between takes (only moves the time stamps).
    revolution_period_s
        Girdle-family types: the time the hand takes to go once around the axis.
    speed_variation
        Girdle sweeps: relative standard deviation of the sweep speed (OU-modulated).
    approach_sd_deg
        Watson-family types: standard deviation of the approach angle about the type's axis.
    roll_sd_deg, tilt_sd_deg
        Wrist roll (about the hand's x axis, the forearm direction) and tilt (about the hand's
        y axis), both pivoting about the wrist (``sim.teacher.grasps``).
    aperture_sd_m
        Hand-frame (x, y, z) standard deviation of the hand's shift relative to the reference
        point: where along the object the fingers land (x, y: 1.5 mm) and how far the palm
        sits from it (z: 1 mm; the palm rests on the object). With the wrist's 2 deg the
        fingertips land within a few millimetres (s.d. ~4 mm at 11 cm from the wrist), as a
        person's do on a familiar tool.
    band_speed
        Standard deviation of the speed along the grasped part, in band widths per second.
    correlation_time_s
        Correlation time of the OU wobbles and of the speed processes.
    """

    frame_rate_hz: float = 60.0
    take_duration_s: float = 12.0
    take_gap_s: float = 1.0
    revolution_period_s: float = 6.0
    speed_variation: float = 0.3
    approach_sd_deg: float = 4.0
    roll_sd_deg: float = 2.0
    tilt_sd_deg: float = 2.0
    aperture_sd_m: tuple[float, float, float] = (0.0015, 0.0015, 0.001)
    band_speed: float = 0.3
    correlation_time_s: float = 0.8

    def __post_init__(self) -> None:
        positive = ("frame_rate_hz", "take_duration_s", "revolution_period_s", "correlation_time_s")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
        non_negative = (
            "take_gap_s",
            "speed_variation",
            "approach_sd_deg",
            "roll_sd_deg",
            "tilt_sd_deg",
            "band_speed",
        )
        for name in non_negative:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
        ap = np.asarray(self.aperture_sd_m, dtype=float)
        if ap.shape != (3,) or not np.all(np.isfinite(ap)) or np.any(ap < 0):
            raise ValueError(
                f"aperture_sd_m: must be three finite numbers >= 0, got {self.aperture_sd_m!r}"
            )
        object.__setattr__(self, "aperture_sd_m", tuple(float(a) for a in ap))

    def to_dict(self) -> dict:
        """Plain-JSON form (stored in every data set's ``params``)."""
        d = dataclasses.asdict(self)
        d["aperture_sd_m"] = list(self.aperture_sd_m)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Variability":
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError``."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"variability: unknown parameters {sorted(unknown)}")
        kw = dict(d)
        if "aperture_sd_m" in kw:
            kw["aperture_sd_m"] = tuple(kw["aperture_sd_m"])
        return cls(**kw)


@dataclass(frozen=True)
class Sweep:
    """Per-frame parameters of a grasp family along a demonstration (all arrays length N).

    ``theta`` is the approach angle about the family's axis (rad), ``u`` the position along the
    grasped part (m), ``roll``/``tilt`` the wrist angles (rad), ``aperture`` (N, 3) the
    hand-frame shift of the hand relative to the reference point (m), ``time`` the time stamp
    (s) and ``take`` the index of the continuous take each frame belongs to.
    """

    theta: np.ndarray
    u: np.ndarray
    roll: np.ndarray
    tilt: np.ndarray
    aperture: np.ndarray
    time: np.ndarray
    take: np.ndarray

    def __len__(self) -> int:
        return int(self.theta.shape[0])

    def frames(self, index: np.ndarray) -> Sweep:
        """The frames at ``index`` (an integer index array), in that order."""
        return Sweep(*(getattr(self, f.name)[index] for f in dataclasses.fields(self)))


def ou_process(n: int, sd: float, tau: float, dt: float, rng: np.random.Generator) -> np.ndarray:
    """Stationary Ornstein–Uhlenbeck path of ``n`` samples, spacing ``dt``, correlation time ``tau``.

    Exact discretisation ``x[k+1] = a x[k] + sd sqrt(1 - a^2) e[k]`` with ``a = exp(-dt/tau)``,
    started from the stationary law N(0, sd^2), so the lag-k autocorrelation is ``a**k``.
    """
    if n < 0:
        raise ValueError(f"n: must be >= 0, got {n}")
    if sd < 0 or tau <= 0 or dt <= 0:
        raise ValueError(f"ou_process: need sd >= 0, tau > 0, dt > 0, got {sd}, {tau}, {dt}")
    e = rng.standard_normal(n)
    if n == 0 or sd == 0.0:
        return np.zeros(n)
    a = math.exp(-dt / tau)
    b = math.sqrt(1.0 - a * a)
    # The initial state makes x[0] = e[0] exactly: a stationary N(0, 1) start.
    x, _ = lfilter([b], [1.0, -a], e, zi=[(1.0 - b) * e[0]])
    return sd * x


def _fold(u: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Reflect a path into [lo, hi] (triangle-wave folding, continuous in u)."""
    w = hi - lo
    x = np.mod(u - lo, 2.0 * w)
    return lo + w - np.abs(x - w)


def _take_lengths(n: int, per_take: int) -> list[int]:
    """Split n frames into takes of ``per_take`` frames; a short remainder joins the last take."""
    if n <= per_take:
        return [n]
    k, rest = divmod(n, per_take)
    lengths = [per_take] * k
    if rest >= per_take // 2:
        lengths.append(rest)
    else:
        lengths[-1] += rest
    return lengths


def sample_sweep(
    n: int,
    *,
    girdle: bool,
    band: tuple[float, float],
    variability: Variability,
    rng: np.random.Generator,
    time_offset: float = 0.0,
    take_offset: int = 0,
) -> Sweep:
    """Sample ``n`` frames of continuous demonstration of one grasp type.

    Parameters
    ----------
    n
        Number of frames (>= 1).
    girdle
        True for a girdle-family type: the approach angle sweeps whole revolutions.
        False: it wobbles about 0 with ``variability.approach_sd_deg``.
    band
        (lo, hi) range of the position along the grasped part, in metres (lo == hi: fixed).
    variability
        The parameters.
    rng
        Source of every random number.
    time_offset, take_offset
        Start time and first take index, so several types can share one continuous clock.

    Returns
    -------
    Sweep
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: must be an integer >= 1, got {n!r}")
    lo, hi = (float(band[0]), float(band[1]))
    if not (math.isfinite(lo) and math.isfinite(hi) and hi >= lo):
        raise ValueError(f"band: must be finite (lo, hi) with hi >= lo, got {band!r}")
    v = variability
    dt = 1.0 / v.frame_rate_hz
    per_take = max(2, int(round(v.take_duration_s * v.frame_rate_hz)))
    tau = v.correlation_time_s
    thetas, us, rolls, tilts, aps, times, takes = [], [], [], [], [], [], []
    t0 = time_offset
    for i, m in enumerate(_take_lengths(int(n), per_take)):
        if girdle:
            speed = np.maximum(0.2, 1.0 + ou_process(m, v.speed_variation, tau, dt, rng))
            phase = (np.cumsum(speed) - speed[0]) / np.sum(speed)
            n_rev = max(1, int(round(m * dt / v.revolution_period_s)))
            direction = 1.0 if rng.random() < 0.5 else -1.0
            theta = rng.uniform(0.0, 2.0 * np.pi) + direction * 2.0 * np.pi * n_rev * phase
            thetas.append(np.mod(theta, 2.0 * np.pi))
        else:
            thetas.append(ou_process(m, math.radians(v.approach_sd_deg), tau, dt, rng))
        if hi > lo:
            vel = ou_process(m, v.band_speed * (hi - lo), tau, dt, rng)
            u = rng.uniform(lo, hi) + np.concatenate(([0.0], np.cumsum(vel[:-1]) * dt))
            us.append(_fold(u, lo, hi))
        else:
            us.append(np.full(m, lo))
        rolls.append(ou_process(m, math.radians(v.roll_sd_deg), tau, dt, rng))
        tilts.append(ou_process(m, math.radians(v.tilt_sd_deg), tau, dt, rng))
        aps.append(np.stack([ou_process(m, s, tau, dt, rng) for s in v.aperture_sd_m], axis=1))
        times.append(t0 + dt * np.arange(m))
        takes.append(np.full(m, take_offset + i, dtype=np.int64))
        t0 = times[-1][-1] + dt + v.take_gap_s
    return Sweep(
        theta=np.concatenate(thetas),
        u=np.concatenate(us),
        roll=np.concatenate(rolls),
        tilt=np.concatenate(tilts),
        aperture=np.concatenate(aps, axis=0),
        time=np.concatenate(times),
        take=np.concatenate(takes),
    )
