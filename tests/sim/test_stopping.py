"""The default protocol stops trials that failed, to save their simulation: same verdicts and
reasons as the trials run to their end, fewer steps, and the reference left exactly as it was."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from sim.grasp_protocol import DEFAULT_PROTOCOL, PROTOCOLS, PUSH_PHASES, REFERENCE_PROTOCOL
from sim.grasp_test import evaluate_postures

FIXTURE = Path(__file__).parent / "fixtures" / "stopping_hammer.json"
# failed trials stopped after the segment of a push in which they failed, every step recorded; decided
# pushes: test_rest.py
DT = DEFAULT_PROTOCOL.timestep
STOPPED = dataclasses.replace(DEFAULT_PROTOCOL, stop_at_rest=False, segment_time=0.25, record_rate=1 / DT)
RUN_TO_END = dataclasses.replace(STOPPED, stop_failed=False)
# a followed grip is read, and its pushes cut, every grip_check_time: there the failed trials leave
SEGMENT = min(STOPPED.segment_time, STOPPED.grip_check_time)


@pytest.fixture(scope="module")
def postures():
    data = json.loads(FIXTURE.read_text())["postures"]
    p = np.array([x["obj_p_hand"] for x in data])
    q = np.array([x["obj_q_hand"] for x in data])
    return p, q, [x["synergy"] for x in data], [x["reference"] for x in data], [x["when"] for x in data]


@pytest.fixture(scope="module")
def runs(postures):
    p, q, synergy, _, _ = postures
    return {name: evaluate_postures("hammer", p, q, synergy=synergy, grasp_protocol=proto, n_threads=2, record=True)
            for name, proto in (("stopped", STOPPED), ("to_end", RUN_TO_END),
                                ("reference", dataclasses.replace(REFERENCE_PROTOCOL, record_rate=1 / DT)))}  # fmt: skip


def test_the_default_is_the_reference_with_failed_trials_stopped_in_segments():
    assert PROTOCOLS["default"] is DEFAULT_PROTOCOL and PROTOCOLS["reference"] is REFERENCE_PROTOCOL
    assert DEFAULT_PROTOCOL.stop_failed and 0 < DEFAULT_PROTOCOL.segment_time < DEFAULT_PROTOCOL.push_time
    assert dataclasses.replace(DEFAULT_PROTOCOL, stop_failed=False, stop_at_rest=False,
                               segment_time=0.0) == REFERENCE_PROTOCOL
    assert not REFERENCE_PROTOCOL.stop_failed and REFERENCE_PROTOCOL.segment_time == 0.0


def test_a_trial_stopped_early_has_the_verdict_and_reason_of_the_trial_run_to_its_end(postures, runs):
    _, _, _, reference, _ = postures
    stopped, to_end = runs["stopped"], runs["to_end"]
    np.testing.assert_array_equal(stopped.reason, to_end.reason)
    np.testing.assert_array_equal(stopped.reason, reference)
    ok = stopped.success
    assert ok.sum() == 3
    # a trial that passes runs every step in both: the very same numbers
    for field in ("displacement", "rotation", "settle_displacement", "push_displacement", "push_rotation",
                  "grip_force"):  # fmt: skip
        np.testing.assert_array_equal(getattr(stopped, field)[ok], getattr(to_end, field)[ok])


def _first_break(scene, record, t_push: float) -> float:
    """Seconds into the pushes at which the first step of any push of a trial run to its end
    moved the object beyond a limit from its placement (the record holds every step)."""
    from sim.kinematics import motion_from

    pose = np.concatenate([record.hand_p_obj, record.hand_q_obj], axis=1)
    first = np.inf
    for phase in PUSH_PHASES:
        mine = record.phase == phase
        disp, rot = motion_from(scene, pose[0], pose[mine])
        broken = np.flatnonzero((disp > DEFAULT_PROTOCOL.max_displacement) | (rot > DEFAULT_PROTOCOL.max_rotation))
        if broken.size:
            first = min(first, record.time[mine][broken[0]] - t_push)
    return first


def test_stopped_trials_end_where_they_failed_and_pay_no_further_steps(postures, runs):
    from sim.scene import load_scene

    _, _, _, _, when = postures
    stopped, to_end = runs["stopped"], runs["to_end"]
    scene = load_scene("hammer")
    stride = DT  # every step recorded
    full_end = max(r.time.max() for r in to_end.records)
    pushed = stopped.meta["steps"]
    t_push = (pushed["close"] + pushed["grip"] + pushed["release"] + pushed["settle"]) * stopped.meta["timestep"]
    for k, w in enumerate(when):
        end = stopped.records[k].time.max()
        if w == "ok":
            assert end == pytest.approx(full_end)
        elif w == "slip in the release/settle":
            assert end == pytest.approx(t_push, abs=stride)  # no push at all
            assert np.isnan(stopped.push_displacement[k]).all()
            assert stopped.displacement[k] > 0.02 or stopped.rotation[k] > np.deg2rad(15)
        elif w.startswith("slip in a push"):
            # the segment in which the first push broke a limit is the last one run
            failed = _first_break(scene, to_end.records[k], t_push)
            assert end == pytest.approx(t_push + np.ceil(failed / SEGMENT - 1e-9) * SEGMENT, abs=stride)
            assert end < full_end - 0.1
            # the worst motion so far already breaks a limit, and is at most the full push's
            assert stopped.displacement[k] > 0.02 or stopped.rotation[k] > np.deg2rad(15)
            assert stopped.displacement[k] <= to_end.displacement[k]


def test_segmenting_changes_the_reference_by_no_more_than_the_warm_start(postures, runs):
    """Each segment starts with the solver's warm start at zero, as every rollout does: the
    trajectories move off the unsegmented ones by far less than the limits."""
    stopped, reference = runs["stopped"], runs["reference"]
    np.testing.assert_array_equal(stopped.success, reference.success)
    ok = reference.success
    np.testing.assert_allclose(stopped.displacement[ok], reference.displacement[ok], atol=1e-4)
    np.testing.assert_allclose(stopped.rotation[ok], reference.rotation[ok], atol=np.deg2rad(0.1))
    # the release and settle are not segmented: bitwise the reference's
    np.testing.assert_array_equal(stopped.settle_displacement, reference.settle_displacement)
