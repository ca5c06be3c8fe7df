"""Synthetic teacher: counts, labels, orientation kinds, orientation structure, ground truth, files."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspaff.demonstrations import FORMAT
from graspaff.exceptions import InputError
from graspaff.pipeline.commands import demonstrate as demonstrate_command
from sim.objects import OBJECTS
from sim.teacher import Demonstrations, Variability, demonstrate, grasp_families
from sim.teacher.grasps import rest_on_object


@pytest.fixture(scope="module")
def demos() -> dict[str, Demonstrations]:
    return {name: demonstrate(name, seed=3) for name in OBJECTS}


def _scatter_eigs(q: np.ndarray) -> np.ndarray:
    return np.sort(np.linalg.eigvalsh(q.T @ q / len(q)))[::-1]


@pytest.mark.parametrize("name", list(OBJECTS))
def test_counts_labels_kinds(demos, name):
    spec = OBJECTS[name]
    d = demos[name]
    assert d.object_name == name
    assert d.grasp_names == spec.grasp_names
    assert d.kinds == spec.kinds
    assert d.counts() == {g.name: g.n_samples for g in spec.grasp_types}
    assert len(d) == sum(g.n_samples for g in spec.grasp_types)
    assert set(d.synergies) <= {"precision", "power"}
    # each type is one contiguous block of the session, in spec order
    assert np.all(np.diff(d.labels) >= 0)
    assert np.all(np.diff(d.time) > 0)
    assert d.params["seed"] == 3 and d.params["format"] == FORMAT


@pytest.mark.parametrize("name", list(OBJECTS))
def test_ground_truth_is_consistent(demos, name):
    d = demos[name]
    R = Rotation.from_quat(d.obj_q_hand_true, scalar_first=True)
    np.testing.assert_allclose(d.obj_p_hand_true + R.apply(d.hand_s_true), d.obj_ref_points, atol=1e-12)
    # each sample's offset is its family's nominal offset moved by millimetres to centimetres:
    # the aperture, the wrist turning about the wrist (2 deg x up to 15 cm), and the hand
    # resting on the object (a nominal pose whose palm lies in the soft contact backs off)
    for k, fam in enumerate(grasp_families(name).values()):
        dev = np.abs(d.hand_s_true[d.labels == k] - fam.hand_s0)
        assert dev.max() < 0.05
        assert dev.std() > 1e-4


def test_girdle_types_cover_every_approach_angle(demos):
    for name in ("hammer", "plate"):
        d = demos[name]
        for k, fam in enumerate(grasp_families(name).values()):
            assert fam.kind == "girdle"
            m = d.labels == k
            # approach angle: azimuth of the hand about the object's (vertical / handle) z axis
            az = np.arctan2(d.obj_p_hand[m, 1], d.obj_p_hand[m, 0])
            hist, _ = np.histogram(az, bins=12, range=(-np.pi, np.pi))
            frac = hist / m.sum()
            assert frac.min() > 0.4 / 12 and frac.max() < 2.0 / 12, (name, fam.name, frac)
            # orientations lie on one great circle, spread around it (a girdle, not a mode)
            lam = _scatter_eigs(d.obj_q_hand[m])
            assert lam[0] + lam[1] > 0.98
            assert lam[1] > 0.3


def test_watson_types_stay_tight_in_orientation(demos):
    for name in ("spray_bottle", "spoon"):
        d = demos[name]
        for k, fam in enumerate(grasp_families(name).values()):
            assert fam.kind == "watson"
            q = d.obj_q_hand[d.labels == k]
            lam = _scatter_eigs(q)
            assert lam[0] > 0.99
            mode = Rotation.from_matrix(fam.obj_R_hand0)
            ang = (Rotation.from_quat(q, scalar_first=True) * mode.inv()).magnitude()
            assert np.degrees(np.median(ang)) < 10.0
            assert np.degrees(ang.max()) < 25.0


def test_girdle_reference_points_compact_hand_positions_not(demos):
    for name in ("hammer", "plate"):
        d = demos[name]
        for k, fam in enumerate(grasp_families(name).values()):
            m = d.labels == k
            ref, hand = d.obj_ref_points[m], d.obj_p_hand[m]
            axis = fam.axis
            # across the axis: reference points within millimetres, hands spread in a ring
            perp_ref = ref - np.outer(ref @ axis, axis)
            perp_hand = hand - np.outer(hand @ axis, axis)
            assert np.sqrt(np.trace(np.cov(perp_ref.T))) < 0.005
            assert np.sqrt(np.trace(np.cov(perp_hand.T))) > 0.04
            # overall a compact set: at most centimetres, far tighter than the hand positions
            assert np.sqrt(np.trace(np.cov(ref.T))) < 0.07
            assert np.sqrt(np.trace(np.cov(ref.T))) < 0.7 * np.sqrt(np.trace(np.cov(hand.T)))


def test_tracker_noise_level_matches_two_sensors(demos):
    d = demos["spoon"]
    err = d.obj_p_hand - d.obj_p_hand_true
    rms = np.sqrt(np.mean(err**2, axis=0))
    # two sensors of 0.76 mm each give >= sqrt(2) * 0.76 mm per axis; lever arms add a little
    assert np.all(rms > 1.0e-3) and np.all(rms < 1.5e-3)
    ang = (
        Rotation.from_quat(d.obj_q_hand, scalar_first=True).inv()
        * Rotation.from_quat(d.obj_q_hand_true, scalar_first=True)
    ).magnitude()
    # relative rotation of two sensors with N(0, 0.15 deg^2) per axis: RMS sqrt(6) * 0.15 deg
    assert np.degrees(np.sqrt(np.mean(ang**2))) == pytest.approx(math.sqrt(6) * 0.15, rel=0.08)
    # the noise is white while the sweep is smooth
    e = err[:, 0]
    assert abs(np.corrcoef(e[:-1], e[1:])[0, 1]) < 0.1


def test_sweeps_are_continuous_in_time(demos):
    d = demos["spray_bottle"]
    for k in range(len(d.grasp_names)):
        for take in np.unique(d.take[d.labels == k]):
            m = (d.take == take) & (d.labels == k)
            s = d.hand_s_true[m, 0]
            assert np.corrcoef(s[:-1], s[1:])[0, 1] > 0.95
            step = np.linalg.norm(np.diff(d.obj_p_hand_true[m], axis=0), axis=1)
            assert step.max() < 0.01  # < 1 cm between frames 1/60 s apart
            assert np.allclose(np.diff(d.time[m]), 1.0 / Variability().frame_rate_hz)


def test_noise_off_gives_true_postures_and_sweeps_are_shared():
    a = demonstrate("hammer", 200, seed=5, noise=False)
    b = demonstrate("hammer", 200, seed=5, noise=True)
    np.testing.assert_allclose(a.obj_p_hand, a.obj_p_hand_true, atol=1e-12)
    np.testing.assert_array_equal(a.obj_p_hand_true, b.obj_p_hand_true)
    assert not np.allclose(b.obj_p_hand, b.obj_p_hand_true, atol=1e-4)


def test_counts_per_type_are_independent_streams():
    a = demonstrate("spoon", {"side": 50, "behind": 60, "tip": 70}, seed=1)
    b = demonstrate("spoon", {"side": 50, "tip": 70}, seed=1)
    assert b.counts() == {"side": 50, "behind": 0, "tip": 70}
    np.testing.assert_array_equal(a.hand_s_true[a.labels == 2], b.hand_s_true[b.labels == 2])


def test_fixed_offset_averages_the_calibration_session(demos):
    for name, d in demos.items():
        cal = d.params["fixed_offset_calibration"]
        assert cal["n_grasps"] == 5 * len(d.grasp_names)
        np.testing.assert_allclose(cal["offset"], d.fixed_offset)
        # the average of the types' offsets as the hand rests on the object (a nominal posture that
        # starts inside it is backed off along the palm normal, up to 15 mm for the bottle's base),
        # to the measurement error and the wobble of 10-30 grasps (measured: 1.4-4.1 mm)
        type_mean = np.mean([rest_on_object(name, f.nominal()).hand_s[0] for f in grasp_families(name).values()], axis=0)
        assert np.linalg.norm(d.fixed_offset - type_mean) < 0.006
        assert np.linalg.norm(d.fixed_offset - type_mean) > 0.0


def test_same_seed_identical_file_other_seed_not(tmp_path):
    paths = []
    for i, seed in enumerate((11, 11, 12)):
        paths.append(demonstrate("plate", 120, seed=seed).save(tmp_path / f"d{i}.npz"))
    raw = [p.read_bytes() for p in paths]
    assert raw[0] == raw[1]
    assert raw[0] != raw[2]


def test_file_readable_with_plain_numpy_and_round_trips(tmp_path, demos):
    d = demos["spray_bottle"]
    path = d.save(tmp_path / "bottle")  # suffix added
    assert path.name == "bottle.npz"
    with np.load(path, allow_pickle=False) as z:
        assert str(z["format"][()]) == FORMAT
        assert z["obj_p_hand"].shape == (len(d), 3) and z["labels"].dtype == np.int64
        assert list(z["grasp_names"]) == list(d.grasp_names)
    e = Demonstrations.load(path)
    for key in ("obj_p_hand", "obj_q_hand", "labels", "obj_ref_points", "hand_s_true", "time", "take", "fixed_offset"):
        np.testing.assert_array_equal(getattr(e, key), getattr(d, key))
    assert e.params == d.params and e.synergies == d.synergies and e.kinds == d.kinds
    np.testing.assert_array_equal(np.isnan(e.sim_success_rate), np.ones(len(d.grasp_names), bool))


def test_format_1_files_are_read_with_their_families_member(tmp_path, demos):
    d = demos["spray_bottle"]
    with np.load(d.save(tmp_path / "v2.npz"), allow_pickle=False) as z:
        members = {k: z[k] for k in z.files}
    kinds = members.pop("kinds")
    v1 = tmp_path / "v1.npz"
    np.savez(v1, **{**members, "families": kinds, "format": np.array("graspaff-demonstrations/1")})
    e = Demonstrations.load(v1)
    assert e.kinds == d.kinds == OBJECTS["spray_bottle"].kinds
    np.testing.assert_array_equal(e.obj_q_hand, d.obj_q_hand)
    # each format with its own member name only
    np.savez(v1, **{**members, "families": kinds, "format": np.array(FORMAT)})
    with pytest.raises(InputError, match="format: a 'graspaff-demonstrations/2' file stores the kinds as 'kinds'"):
        Demonstrations.load(v1)


def test_bad_input_raises_value_error(tmp_path):
    with pytest.raises(ValueError, match="object_name"):
        demonstrate("teapot")
    with pytest.raises(ValueError, match="n_per_type"):
        demonstrate("hammer", -1)
    with pytest.raises(ValueError, match="n_per_type"):
        demonstrate("hammer", {"claw": 3})
    with pytest.raises(ValueError, match="seed"):
        demonstrate("hammer", 5, seed=-2)
    with pytest.raises(ValueError, match="approach_sd_deg"):
        Variability(approach_sd_deg=-1.0)
    bad = tmp_path / "x.npz"
    np.savez(bad, a=np.zeros(3))
    with pytest.raises(ValueError, match="missing"):
        Demonstrations.load(bad)


def test_cli_writes_data_set_and_log(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    demonstrate_command.add_parser(parser.add_subparsers(dest="command"))
    out, log = tmp_path / "h.npz", tmp_path / "h.log"
    args = parser.parse_args(
        ["demonstrate", "--object", "hammer", "--out", str(out), "--n-per-type", "30", "--seed", "4", "--log", str(log)]
    )
    assert args.func(args) == 0 and args.func is demonstrate_command.run
    assert '"n": 60' in capsys.readouterr().out
    d = Demonstrations.load(out)
    assert d.counts() == {"precision": 30, "power": 30} and d.seed == 4
    assert log.read_text().startswith("# graspaff tracker log")
