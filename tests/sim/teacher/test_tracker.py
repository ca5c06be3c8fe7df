"""Tracker stand-in: log round trips, both orientation forms and units, malformed lines, mounts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.teacher import (
    CableArtefact,
    demonstrate_with_recording,
    read_log,
    write_log,
)
from sim.teacher.tracker import HAND_T_SENSOR, object_mount


def _angles(q1, q2):
    return (Rotation.from_quat(q1, scalar_first=True).inv() * Rotation.from_quat(q2, scalar_first=True)).magnitude()


@pytest.fixture(scope="module")
def session():
    return demonstrate_with_recording("hammer", 150, seed=2)


@pytest.mark.parametrize("units,orientation", [("cm", "quaternion"), ("in", "euler"), ("cm", "euler")])
def test_log_round_trip_recovers_postures(tmp_path, session, units, orientation):
    demo, rec = session
    path = tmp_path / "s.log"
    write_log(path, rec, units=units, orientation=orientation)
    log = read_log(path)
    assert log.units == units and log.orientation == orientation and log.n_skipped == 0
    t, p, q, n_unpaired = log.object_postures()
    assert n_unpaired == 0 and p.shape == demo.obj_p_hand.shape
    np.testing.assert_allclose(t, demo.time, atol=1e-6)
    # exactly the data set's (noisy) postures, up to the log's printed precision (um, urad)
    np.testing.assert_allclose(p, demo.obj_p_hand, atol=2e-5)
    assert _angles(q, demo.obj_q_hand).max() < 2e-5
    # and the generating (true) postures within the noise of two sensors
    err = np.sqrt(np.mean((p - demo.obj_p_hand_true) ** 2, axis=0))
    assert np.all(err < 1.6e-3) and np.all(err > 0.9e-3)
    ang_rms = math.degrees(np.sqrt(np.mean(_angles(q, demo.obj_q_hand_true) ** 2)))
    assert 0.25 < ang_rms < 0.5


def test_header_carries_mounts_and_wrong_mount_is_visible(tmp_path, session):
    demo, rec = session
    path = tmp_path / "s.log"
    write_log(path, rec)
    log = read_log(path)
    np.testing.assert_allclose(log.recording.hand_T_sensor[0], HAND_T_SENSOR[0])
    np.testing.assert_allclose(log.recording.obj_T_sensor[0], object_mount("hammer")[0])
    # undoing the wrong hand mount (identity) moves every posture by the mount's lever arm
    _, p_wrong, _, _ = log.object_postures(hand_T_sensor=((0, 0, 0), (1, 0, 0, 0)))
    shift = np.linalg.norm(p_wrong - demo.obj_p_hand, axis=1)
    assert np.allclose(shift, np.linalg.norm(HAND_T_SENSOR[0]), atol=1e-4)


def test_reader_needs_mounts_and_units(tmp_path, session):
    _, rec = session
    path = tmp_path / "s.log"
    write_log(path, rec)
    text = path.read_text().splitlines()
    bare = [l for l in text if not l.startswith("# station") and not l.startswith("# units")]
    (tmp_path / "bare.log").write_text("\n".join(bare) + "\n")
    with pytest.raises(ValueError, match="units"):
        read_log(tmp_path / "bare.log")
    log = read_log(tmp_path / "bare.log", units="cm")
    with pytest.raises(ValueError, match="hand_T_sensor"):
        log.object_postures()
    _, p, _, _ = log.object_postures(hand_T_sensor=HAND_T_SENSOR, obj_T_sensor=object_mount("hammer"))
    _, p_ref, _, _ = read_log(path).object_postures()
    np.testing.assert_allclose(p, p_ref, atol=1e-6)


def test_inches_are_converted(tmp_path, session):
    _, rec = session
    write_log(tmp_path / "cm.log", rec, units="cm")
    write_log(tmp_path / "in.log", rec, units="in")
    a, b = read_log(tmp_path / "cm.log").recording, read_log(tmp_path / "in.log").recording
    np.testing.assert_allclose(a.tx_p_sensor, rec.tx_p_sensor, atol=1e-6)
    np.testing.assert_allclose(b.tx_p_sensor, rec.tx_p_sensor, atol=2e-6)
    line = next(l for l in (tmp_path / "in.log").read_text().splitlines() if not l.startswith("#"))
    x_in = float(line.split()[2])
    assert x_in == pytest.approx(rec.tx_p_sensor[0, 0] / 0.0254, abs=1e-4)


BAD_LINES = [
    ("0.5 01 1.0 2.0 3.0 1 0 0", "expected 9 fields"),
    ("0.5 07 1.0 2.0 3.0 1 0 0 0", "station"),
    ("0.5 01 1.0 abc 3.0 1 0 0 0", "'abc' is not a number"),
    ("0.5 01 1.0 2.0 3.0 0.5 0 0 0", "quaternion norm"),
    ("0.5 01 1.0 nan 3.0 1 0 0 0", "non-finite"),
    ("0.001 01 1.0 2.0 3.0 1 0 0 0", "goes back"),
]


@pytest.mark.parametrize("bad,reason", BAD_LINES)
def test_malformed_lines_give_line_numbers_or_are_skipped(tmp_path, session, bad, reason):
    _, rec = session
    path = tmp_path / "s.log"
    write_log(path, rec)
    lines = path.read_text().splitlines()
    first_data = next(i for i, l in enumerate(lines) if not l.startswith("#"))
    insert_at = first_data + 40  # after the record at t = 0.3375 s
    lines.insert(insert_at, bad)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=rf"line {insert_at + 1}: .*{reason}"):
        read_log(path)
    log = read_log(path, on_error="skip")
    assert log.n_skipped == 1 and log.skipped[0][0] == insert_at + 1 and reason.split()[0] in log.skipped[0][1]
    _, p, _, n_unpaired = log.object_postures()
    assert n_unpaired == 0 and len(p) == len(session[0])


def test_skipped_object_record_pairs_with_previous_cycle(tmp_path, session):
    demo, rec = session
    path = tmp_path / "s.log"
    write_log(path, rec)
    lines = path.read_text().splitlines()
    first_data = next(i for i, l in enumerate(lines) if not l.startswith("#"))
    lines[first_data + 11] = lines[first_data + 11].replace(" 02 ", " 02 x ")  # frame 5's object record
    path.write_text("\n".join(lines) + "\n")
    log = read_log(path, on_error="skip")
    assert log.n_skipped == 1
    _, p, _, n_unpaired = log.object_postures()
    assert n_unpaired == 0
    # frame 5 now uses frame 4's object reading: same object, different noise (sub-mm change)
    d = np.linalg.norm(p - demo.obj_p_hand, axis=1)
    assert d[5] > 1e-6 and d[5] < 5e-3 and np.delete(d, 5).max() < 2e-5


def test_bad_arguments(tmp_path, session):
    _, rec = session
    with pytest.raises(ValueError, match="units"):
        write_log(tmp_path / "x.log", rec, units="mm")
    with pytest.raises(ValueError, match="orientation"):
        write_log(tmp_path / "x.log", rec, orientation="matrix")
    with pytest.raises(ValueError, match="on_error"):
        read_log(tmp_path / "x.log", on_error="ignore")
    with pytest.raises(ValueError, match="no such file"):
        read_log(tmp_path / "missing.log")


def test_cable_artefact_pulls_one_sector_only():
    art = CableArtefact(center_deg=90.0, width_deg=60.0, take_probability=1.0)
    demo, _ = demonstrate_with_recording("plate", 600, seed=4, noise=False, artefact=art)
    clean, _ = demonstrate_with_recording("plate", 600, seed=4, noise=False)
    np.testing.assert_array_equal(demo.obj_p_hand_true, clean.obj_p_hand_true)
    az = np.degrees(np.arctan2(demo.obj_p_hand_true[:, 1], demo.obj_p_hand_true[:, 0]))
    moved = np.linalg.norm(demo.obj_p_hand - clean.obj_p_hand, axis=1)
    inside = np.abs(az - 90.0) < 10.0  # raised-cosine weight >= 0.75 there
    outside = np.abs((az - 90.0 + 180.0) % 360.0 - 180.0) > 30.0
    assert moved[inside].min() > 0.01
    assert moved[outside].max() < 1e-9
    assert demo.params["artefact"]["center_deg"] == 90.0 and clean.params["artefact"] is None
