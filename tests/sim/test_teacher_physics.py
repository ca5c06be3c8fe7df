"""The teacher against the physical grasp test (small samples; the full table is
``scripts/calibrate_teacher.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.objects import OBJECTS
from sim.teacher import Variability, demonstrate, physics_calibration

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

N_PER_TYPE = 5


@pytest.fixture(scope="module")
def calibration():
    return {name: physics_calibration(name, N_PER_TYPE, noise=False, seed=1, n_threads=2) for name in OBJECTS}


def test_every_grasp_type_holds_with_its_synergy(calibration):
    total = sum(c["overall"]["n_success"] for c in calibration.values())
    n = sum(c["overall"]["n"] for c in calibration.values())
    assert n == N_PER_TYPE * sum(len(s.grasp_types) for s in OBJECTS.values())
    # the criterion is >= 90 % overall, >= 80 % per type on 100 postures per type; on 5 per
    # type the suite asks for >= 85 % overall and no type below 3 of 5
    assert total / n >= 0.85, {k: c["overall"]["success_fraction"] for k, c in calibration.items()}
    for name, c in calibration.items():
        for t, r in c["types"].items():
            assert r["n"] == N_PER_TYPE
            assert r["n_success"] >= 3, (name, t, r)
            assert 0 <= r["n_type_true"] <= r["n_success"]
            assert sum(r["contact_classes"].values()) == r["n_success"]


def test_validate_in_sim_keeps_only_holding_postures():
    # a teacher whose aperture jumps by centimetres from frame to frame: many postures
    # penetrate or miss
    clumsy = Variability(aperture_sd_m=(0.0, 0.0, 0.015), correlation_time_s=0.001)
    d = demonstrate("hammer", 6, seed=2, noise=False, validate_in_sim=True, variability=clumsy, n_threads=2)
    tested = d.params["sim_validation"]
    kept = d.counts()
    for k, name in enumerate(d.grasp_names):
        assert tested[name]["n"] == 6
        assert kept[name] == tested[name]["n_success"]
        assert d.sim_success_rate[k] == pytest.approx(tested[name]["n_success"] / 6)
    assert 0 < len(d) < 12  # the filter removed the clumsy ones
    assert np.all(np.isfinite(d.sim_success_rate))


def test_calibration_takes_a_protocol():
    """The calibration (and the tuning) judge by the protocol they are given (issue 9)."""
    from sim.grasp_test import PLACEMENT_PROTOCOL

    a = physics_calibration("hammer", 2, noise=False, seed=1, n_threads=2)
    b = physics_calibration("hammer", 2, noise=False, seed=1, n_threads=2, protocol=PLACEMENT_PROTOCOL)
    assert a["index"] == b["index"]  # the same postures
    assert a["displacement"] != b["displacement"]
