"""The tracker's ASCII log: the writer and the validating reader (device model: :mod:`sim.teacher.tracker`).

Log format (ASCII, one record per line, see ``docs/teacher.md``)::

    # graspaff tracker log 1
    # units: cm
    # orientation: quaternion
    # rate_hz: 120
    # station 1: hand, mount hand_T_sensor p_m 0.045 0 -0.028 q 0 1 0 0
    # station 2: object, mount obj_T_sensor p_m 0 0 -0.01 q 0.707107 0 0 0.707107
    # columns: time_s record x y z qw qx qy qz
        0.000000 01   31.2040   -3.1177   12.8110  0.512345 -0.104832  0.831234 -0.183111

``record`` is the device's record header: ``0`` followed by the station number. With
``orientation: euler`` the last three columns are the device's azimuth, elevation and roll in
degrees (R = Rz(azimuth) Ry(elevation) Rx(roll), the sensor's axes in the transmitter
frame).  ``units`` is ``cm`` or ``in``.  The reader accepts both orientation forms and both
units, and ``station`` lines may be absent when the mounts are passed to the reader.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from graspaff.exceptions import InputError
from graspaff.files import atomic_write_text
from graspaff.rotations import canonicalize
from sim.teacher.tracker import (
    HAND_STATION,
    OBJECT_STATION,
    TRACKER_RATE_HZ,
    Recording,
    postures_from_readings,
)

__all__ = ["MAX_RANGE_M", "MAX_MOUNT_M", "TrackerLog", "write_log", "read_log"]

#: A reading farther than this from the transmitter is refused: the device works within about
#: 3 m (FASTRAK with the long-range transmitter), so a larger value is a corrupt line or a
#: wrong unit, never a posture.
MAX_RANGE_M = 10.0
#: A sensor mount farther than this from its frame's origin is refused (mounts are on the hand
#: or the object, centimetres away).
MAX_MOUNT_M = 1.0
_LOG_VERSION = re.compile(r"^graspaff tracker log\s+(\S+)$", re.IGNORECASE)

_UNITS = {"cm": 0.01, "in": 0.0254, "inch": 0.0254, "inches": 0.0254}
_ORIENTATIONS = ("quaternion", "euler")
_RECORD = re.compile(r"^0?([1-4])$")


def _mount_text(p, q) -> str:
    return "p_m " + " ".join(f"{v:.6f}" for v in p) + " q " + " ".join(f"{v:.6f}" for v in q)


def write_log(
    path: str | os.PathLike,
    recording: Recording,
    *,
    units: str = "cm",
    orientation: str = "quaternion",
) -> None:
    """Write ``recording`` as a FASTRAK-like ASCII log, atomically.

    Parameters
    ----------
    path
        Destination file.
    recording
        The readings (SI units).
    units
        ``"cm"`` (default) or ``"in"``.
    orientation
        ``"quaternion"`` (default: qw qx qy qz) or ``"euler"`` (azimuth elevation roll, deg).
    """
    if units not in ("cm", "in"):
        raise ValueError(f"units: must be 'cm' or 'in', got {units!r}")
    if orientation not in _ORIENTATIONS:
        raise ValueError(f"orientation: must be one of {_ORIENTATIONS}, got {orientation!r}")
    scale = 1.0 / _UNITS[units]
    lines = [
        "# graspaff tracker log 1",
        f"# units: {units}",
        f"# orientation: {orientation}",
        f"# rate_hz: {TRACKER_RATE_HZ:g}",
    ]
    if recording.object_name is not None:
        lines.append(f"# object: {recording.object_name}")
    if recording.hand_T_sensor is not None:
        lines.append(f"# station {HAND_STATION}: hand, mount hand_T_sensor {_mount_text(*recording.hand_T_sensor)}")
    if recording.obj_T_sensor is not None:
        lines.append(f"# station {OBJECT_STATION}: object, mount obj_T_sensor {_mount_text(*recording.obj_T_sensor)}")
    if orientation == "quaternion":
        lines.append("# columns: time_s record x y z qw qx qy qz")
        ori = recording.tx_q_sensor
        ori_fmt = "{:10.6f}"
    else:
        lines.append("# columns: time_s record x y z azimuth_deg elevation_deg roll_deg")
        ori = Rotation.from_quat(recording.tx_q_sensor, scalar_first=True).as_euler("ZYX", degrees=True)
        ori_fmt = "{:10.4f}"
    pos = recording.tx_p_sensor * scale
    for t, s, x, o in zip(recording.time, recording.station, pos, ori):
        lines.append(
            f"{t:12.6f} 0{int(s)} {x[0]:10.4f} {x[1]:10.4f} {x[2]:10.4f} "
            + " ".join(ori_fmt.format(v) for v in o)
        )
    atomic_write_text(path, "\n".join(lines) + "\n")


@dataclass
class TrackerLog:
    """A log read back: the recording plus what the reader met on the way.

    ``skipped`` lists ``(line_number, reason)`` of malformed lines skipped under
    ``on_error="skip"``; ``header`` holds the ``key: value`` comment lines.
    """

    recording: Recording
    header: dict[str, str]
    units: str
    orientation: str
    skipped: list[tuple[int, str]] = field(default_factory=list)

    @property
    def n_skipped(self) -> int:
        return len(self.skipped)

    def object_postures(self, **kwargs) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """:func:`postures_from_readings` of the recording (same keyword arguments)."""
        return postures_from_readings(self.recording, **kwargs)


_MOUNT = re.compile(
    r"mount\s+(\w+)\s+p_m\s+(\S+)\s+(\S+)\s+(\S+)\s+q\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s*$"
)


def _parse_mount(text: str, lineno: int) -> tuple[str, tuple, tuple] | None:
    m = _MOUNT.search(text)
    if m is None:
        return None
    try:
        vals = [float(v) for v in m.groups()[1:]]
    except ValueError:
        raise ValueError(f"line {lineno}: mount transform is not numeric: {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"line {lineno}: mount transform holds NaN or inf: {text!r}")
    if np.linalg.norm(vals[:3]) > MAX_MOUNT_M:
        raise ValueError(f"line {lineno}: mount position {np.linalg.norm(vals[:3]):.6g} m from the origin "
                         f"is beyond {MAX_MOUNT_M:g} m")
    q = np.asarray(vals[3:])
    if abs(np.linalg.norm(q) - 1.0) > 1e-3:
        raise ValueError(f"line {lineno}: mount quaternion norm {np.linalg.norm(q):.6g} is not 1")
    return m.group(1).lower(), tuple(vals[:3]), tuple(q / np.linalg.norm(q))


def read_log(
    path: str | os.PathLike,
    *,
    on_error: str = "raise",
    units: str | None = None,
    orientation: str | None = None,
    hand_T_sensor: tuple | None = None,
    obj_T_sensor: tuple | None = None,
) -> TrackerLog:
    """Read a tracker log (synthetic or a real device's, in the format above).

    Parameters
    ----------
    path
        The log file.
    on_error
        ``"raise"``: a malformed data line raises ``ValueError`` naming its line number and
        what is wrong; ``"skip"``: such lines are skipped and listed in ``TrackerLog.skipped``.
    units, orientation
        Override or supply the header's ``units`` (``cm``/``in``) and ``orientation``
        (``quaternion``/``euler``); one of header or argument is required.
    hand_T_sensor, obj_T_sensor
        Mounts, overriding those in the header.

    Returns
    -------
    TrackerLog
    """
    if on_error not in ("raise", "skip"):
        raise ValueError(f"on_error: must be 'raise' or 'skip', got {on_error!r}")
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file" if not path.exists() else "is not a file", path=path)
    try:
        return _read_log(path, on_error, units, orientation, hand_T_sensor, obj_T_sensor)
    except InputError:
        raise
    except ValueError as exc:  # the header's and mounts' checks: their message names the line
        raise InputError(str(exc), path=path) from None


def _read_log(path: Path, on_error: str, units: str | None, orientation: str | None,
              hand_T_sensor: tuple | None, obj_T_sensor: tuple | None) -> TrackerLog:
    header: dict[str, str] = {}
    mounts: dict[str, tuple] = {}
    skipped: list[tuple[int, str]] = []
    times, stations, poss, oris = [], [], [], []
    scale = None
    ncols = None
    last_time = -math.inf
    last_by_station: dict[int, float] = {}

    def resolve() -> None:
        nonlocal scale, ncols, units, orientation
        u = units if units is not None else header.get("units")
        o = orientation if orientation is not None else header.get("orientation")
        if u is None:
            raise ValueError(f"units: {path} has no '# units:' header before its data; pass units=")
        if u.lower() not in _UNITS:
            raise ValueError(f"units: unknown unit {u!r} (expected cm or in)")
        if o is None:
            raise ValueError(
                f"orientation: {path} has no '# orientation:' header before its data; pass orientation="
            )
        if o.lower() not in _ORIENTATIONS:
            raise ValueError(f"orientation: unknown form {o!r} (expected quaternion or euler)")
        units, orientation = u.lower(), o.lower()
        scale = _UNITS[units]
        ncols = 9 if orientation == "quaternion" else 8

    with open(path, encoding="ascii", errors="replace") as fh:
        for lineno, raw in enumerate(fh, start=1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#"):
                body = line[1:].strip()
                version = _LOG_VERSION.match(body)
                if version is not None and version.group(1) != "1":
                    raise ValueError(f"line {lineno}: tracker log version {version.group(1)!r} is unknown "
                                     "(this reader knows 1)")
                if ":" in body:
                    key, _, value = body.partition(":")
                    key = key.strip().lower()
                    header[key] = value.strip()
                    if key.startswith("station"):
                        mount = _parse_mount(value, lineno)
                        if mount is not None:
                            mounts[mount[0]] = mount[1:]
                continue
            if scale is None:
                resolve()
            try:
                fields = line.split()
                if len(fields) != ncols:
                    raise ValueError(f"expected {ncols} fields for {orientation} records, got {len(fields)}")
                rec = _RECORD.match(fields[1])
                if rec is None:
                    raise ValueError(f"record header {fields[1]!r} is not a station number (01..04)")
                try:
                    vals = np.array([float(v) for v in [fields[0]] + fields[2:]])
                except ValueError:
                    bad = next(v for v in [fields[0]] + fields[2:] if not _is_float(v))
                    raise ValueError(f"field {bad!r} is not a number") from None
                if not np.all(np.isfinite(vals)):
                    raise ValueError("non-finite value")
                if vals[0] < last_time:
                    raise ValueError(f"time {vals[0]:g} s goes back (previous record {last_time:g} s)")
                station = int(rec.group(1))
                if vals[0] <= last_by_station.get(station, -math.inf):
                    raise ValueError(f"time {vals[0]:g} s repeats station {station}'s previous record "
                                     f"({last_by_station[station]:g} s)")
                reach = math.hypot(*vals[1:4]) * scale  # hypot: no overflow to inf
                if reach > MAX_RANGE_M:
                    raise ValueError(f"position {reach:.6g} m from the transmitter is beyond the "
                                     f"tracker's range ({MAX_RANGE_M:g} m)")
                if orientation == "quaternion":
                    qn = np.linalg.norm(vals[4:8])
                    if abs(qn - 1.0) > 1e-3:
                        raise ValueError(f"quaternion norm {qn:.6g} is not 1")
            except ValueError as exc:
                if on_error == "raise":
                    raise InputError(str(exc), path=path, field=f"line {lineno}") from None
                skipped.append((lineno, str(exc)))
                continue
            last_time = vals[0]
            last_by_station[station] = vals[0]
            times.append(vals[0])
            stations.append(station)
            poss.append(vals[1:4] * scale)
            oris.append(vals[4:])
    if scale is None:
        raise InputError("holds no data records", path=path)
    if not times:
        raise InputError(f"every data record was malformed ({len(skipped)} skipped)", path=path)
    ori = np.asarray(oris)
    if orientation == "quaternion":
        q = ori / np.linalg.norm(ori, axis=1, keepdims=True)
    else:
        q = Rotation.from_euler("ZYX", ori, degrees=True).as_quat(scalar_first=True)
    recording = Recording(
        time=np.asarray(times),
        station=np.asarray(stations, dtype=np.int64),
        tx_p_sensor=np.asarray(poss),
        tx_q_sensor=canonicalize(q),
        hand_T_sensor=hand_T_sensor if hand_T_sensor is not None else mounts.get("hand_t_sensor"),
        obj_T_sensor=obj_T_sensor if obj_T_sensor is not None else mounts.get("obj_t_sensor"),
        object_name=header.get("object"),
    )
    return TrackerLog(recording=recording, header=header, units=units, orientation=orientation, skipped=skipped)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
