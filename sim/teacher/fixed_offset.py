"""The fixed-offset algorithm's one hand offset, from a simulated calibration session.

The earlier method's ``s``: the original study measured one hand-to-grasp-centre offset by hand
and used it for every grasp.  :func:`calibrate_fixed_offset` reproduces that session: the
teacher holds a few grasps of every type of the object (mixed), the offset from the hand to the
grasped reference point is measured for each with a ruler-grade error (``measurement_sd_m`` per
axis) and the measurements are averaged.  The result is the same for every component, so it is
wrong for every grasp type by that type's distance from the average: exactly the handicap the
learned offset removes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.teacher.grasps import grasp_families
from sim.teacher.variability import Variability, sample_sweep

__all__ = [
    "MEASUREMENT_SD_M",
    "CALIBRATION_GRASPS_PER_TYPE",
    "FixedOffsetCalibration",
    "calibrate_fixed_offset",
]

MEASUREMENT_SD_M = 0.003
"""Per-axis error of measuring a grasp centre relative to the hand by hand (ruler, eye)."""
CALIBRATION_GRASPS_PER_TYPE = 5
"""Grasps of each type held in the calibration session."""


@dataclass(frozen=True)
class FixedOffsetCalibration:
    """Outcome of a calibration session.

    Attributes
    ----------
    offset : (3,) the averaged hand-frame offset (m): the fixed-offset algorithm's ``hand_s``.
    measured : (M, 3) the individual measurements; labels : (M,) grasp type index of each.
    measurement_sd_m : per-axis measurement error used.
    """

    offset: np.ndarray
    measured: np.ndarray
    labels: np.ndarray
    measurement_sd_m: float

    def to_dict(self) -> dict:
        """Plain-JSON summary (stored in every data set's ``params``)."""
        return {
            "offset": self.offset.tolist(),
            "n_grasps": int(self.labels.size),
            "grasps_per_type": np.bincount(self.labels).tolist(),
            "measurement_sd_m": self.measurement_sd_m,
        }


def calibrate_fixed_offset(
    object_name: str,
    rng: np.random.Generator,
    *,
    grasps_per_type: int = CALIBRATION_GRASPS_PER_TYPE,
    measurement_sd_m: float = MEASUREMENT_SD_M,
    variability: Variability = Variability(),
) -> FixedOffsetCalibration:
    """Run a calibration session of mixed grasps and average their measured offsets.

    Parameters
    ----------
    object_name
        The object whose grasp types make up the session.
    rng
        Source of the grasps and the measurement errors.
    grasps_per_type
        Independent grasps held per type (>= 1).
    measurement_sd_m
        Per-axis measurement error (>= 0).
    variability
        The teacher's variability (each held grasp is one independent draw of it).

    Returns
    -------
    FixedOffsetCalibration
    """
    if not isinstance(grasps_per_type, (int, np.integer)) or grasps_per_type < 1:
        raise ValueError(f"grasps_per_type: must be an integer >= 1, got {grasps_per_type!r}")
    if not (math.isfinite(measurement_sd_m) and measurement_sd_m >= 0):
        raise ValueError(f"measurement_sd_m: must be a finite number >= 0, got {measurement_sd_m!r}")
    fams = list(grasp_families(object_name).values())
    measured, labels = [], []
    for i, fam in enumerate(fams):
        for _ in range(int(grasps_per_type)):
            sweep = sample_sweep(1, girdle=fam.girdle, band=fam.band, variability=variability, rng=rng)
            true = fam.sweep_poses(sweep).hand_s[0]
            measured.append(true + rng.normal(0.0, measurement_sd_m, 3))
            labels.append(i)
    measured = np.asarray(measured)
    return FixedOffsetCalibration(
        offset=measured.mean(axis=0),
        measured=measured,
        labels=np.asarray(labels, dtype=np.int64),
        measurement_sd_m=float(measurement_sd_m),
    )
