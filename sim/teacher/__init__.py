"""The synthetic teacher: noisy precision and power demonstrations, recorded like a FASTRAK.

``demonstrate(object_name, n_per_type=None, *, seed=0, noise=True, validate_in_sim=False)``
returns a :class:`Demonstrations` data set (postures in the object frame, ground-truth grasp
type, reference point and hand offset per sample, the fixed-offset calibration); see
``docs/teacher.md`` for the model, the file formats and the physics calibration.
"""

from graspaff.demonstrations import FORMAT, Demonstrations
from sim.teacher.calibration import physics_calibration
from sim.teacher.fixed_offset import FixedOffsetCalibration, calibrate_fixed_offset
from sim.teacher.generate import demonstrate, demonstrate_with_recording
from sim.teacher.grasps import GraspFamily, grasp_families, grasp_family
from sim.teacher.tracker import (
    CableArtefact,
    Recording,
    TrackerNoise,
    postures_from_readings,
    simulate_recording,
)
from sim.teacher.tracker_log import TrackerLog, read_log, write_log
from sim.teacher.variability import Variability

__all__ = [
    "FORMAT",
    "CableArtefact",
    "Demonstrations",
    "FixedOffsetCalibration",
    "GraspFamily",
    "Recording",
    "TrackerLog",
    "TrackerNoise",
    "Variability",
    "calibrate_fixed_offset",
    "demonstrate",
    "demonstrate_with_recording",
    "grasp_families",
    "grasp_family",
    "physics_calibration",
    "postures_from_readings",
    "read_log",
    "simulate_recording",
    "write_log",
]
