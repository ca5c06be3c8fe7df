"""Grasp families: structure, parameter recovery, and the known-good fixtures lie inside them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.objects import OBJECTS
from sim.teacher import Variability, grasp_families, grasp_family
from sim.teacher.variability import ou_process, sample_sweep

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "known_good"


@pytest.mark.parametrize("name", list(OBJECTS))
def test_one_family_per_grasp_type(name):
    spec = OBJECTS[name]
    fams = grasp_families(name)
    assert tuple(fams) == spec.grasp_names
    for g in spec.grasp_types:
        f = fams[g.name]
        assert f.kind == g.kind and f.synergy in ("precision", "power")
        R = f.obj_R_hand0
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        assert f.band[0] <= f.band[1]
        assert np.linalg.norm(f.hand_s0) < 0.3


def test_hammer_bands_come_from_the_object_spec():
    d = OBJECTS["hammer"].dims
    assert grasp_family("hammer", "precision").band == (d["precision_band_min"], d["precision_band_max"])
    assert grasp_family("hammer", "power").band == (d["power_band_min"], d["power_band_max"])
    # precision: a ring of hand positions at a larger radius than power, same kind of orientation
    r = {}
    for t in ("precision", "power"):
        p = grasp_family("hammer", t).nominal(n_theta=8).obj_p_hand
        r[t] = np.linalg.norm(p[:, :2], axis=1)
        assert np.ptp(r[t]) < 1e-9  # a ring about the handle axis
    assert r["precision"][0] > r["power"][0] + 0.02


def test_hammer_handle_types_share_one_region_and_differ_in_offset():
    """The original study's case (the bare handle it demonstrated on): precision and power over one shared region of the
    bare handle, from every approach direction, told apart only by the hand's distance from it."""
    from sim.teacher import demonstrate

    bands = [grasp_family("hammer_handle", t).band for t in ("precision", "power")]
    overlap = min(b[1] for b in bands) - max(b[0] for b in bands)
    assert overlap >= 0.7 * min(b[1] - b[0] for b in bands)
    d = demonstrate("hammer_handle", noise=False, seed=2)
    prec, power = (d.labels == d.grasp_names.index(t) for t in ("precision", "power"))
    # hand_s_true z: the palm-normal component of the hand-to-reference-point offset
    assert np.median(d.hand_s_true[prec, 2]) - np.median(d.hand_s_true[power, 2]) >= 0.015
    for sel in (prec, power):  # every approach direction round the handle
        theta = np.arctan2(d.obj_ref_points[sel, 1] - d.obj_p_hand[sel, 1], d.obj_ref_points[sel, 0] - d.obj_p_hand[sel, 0])
        assert np.histogram(theta, bins=8, range=(-np.pi, np.pi))[0].min() > 0
    for t, sel in (("precision", prec), ("power", power)):  # the reference points sweep the type's band
        z = d.obj_ref_points[sel, 2]
        lo, hi = grasp_family("hammer_handle", t).band
        assert lo - 1e-9 <= z.min() and z.max() <= hi + 1e-9 and np.ptp(z) > 0.5 * (hi - lo)


def test_plate_rim_reference_point_is_the_plate_centre():
    for t in ("rim", "palm"):
        ref = grasp_family("plate", t).nominal(n_theta=5).obj_ref_points
        np.testing.assert_allclose(ref[:, :2], 0.0, atol=1e-12)


def test_unknown_grasp_type_is_value_error():
    with pytest.raises(ValueError, match="grasp_name"):
        grasp_family("hammer", "claw")
    with pytest.raises(ValueError, match="object_name"):
        grasp_families("teapot")


@pytest.mark.parametrize("name,grasp", [("hammer", "power"), ("spray_bottle", "top_left"), ("spoon", "side")])
def test_fit_recovers_known_parameters(name, grasp):
    f = grasp_family(name, grasp)
    rng = np.random.default_rng(0)
    sweep = sample_sweep(50, girdle=f.girdle, band=f.band, variability=Variability(), rng=rng)
    poses = f.poses(sweep.theta, sweep.u, sweep.roll, sweep.tilt, sweep.aperture)  # not rested
    for i in (3, 31):
        fit = f.pose_parameters(poses.obj_p_hand[i], poses.obj_q_hand[i])
        assert fit["position_error"] < 1e-4 and fit["angle_error"] < 1e-4
        assert f.band[0] <= fit["u"] <= f.band[1]
        assert fit["z_max"] < 4.0
    # a posture far from the family is reported as such
    far = f.pose_parameters(poses.obj_p_hand[0] + [0.0, 0.0, 0.5], poses.obj_q_hand[0])
    assert far["position_error"] > 0.05 or far["z_max"] > 10


def test_ou_process_has_its_stationary_law():
    x = ou_process(20000, 2.0, 0.5, 0.01, np.random.default_rng(1))
    assert x.std() == pytest.approx(2.0, rel=0.1)
    assert np.corrcoef(x[:-1], x[1:])[0, 1] == pytest.approx(np.exp(-0.02), abs=0.01)
    with pytest.raises(ValueError, match="n"):
        ou_process(-1, 1.0, 1.0, 0.1, np.random.default_rng(0))


def test_girdle_orientations_lie_on_one_great_circle():
    f = grasp_family("hammer", "power")
    q = f.nominal(n_theta=24).obj_q_hand
    # the plane of the circle: two top eigenvectors hold every quaternion exactly
    w, v = np.linalg.eigh(q.T @ q)
    assert w[:2].max() < 1e-12
    # consecutive nominal poses differ by rotations about the handle axis only
    rel = Rotation.from_quat(q[1], scalar_first=True) * Rotation.from_quat(q[0], scalar_first=True).inv()
    np.testing.assert_allclose(np.abs(rel.as_rotvec() / np.linalg.norm(rel.as_rotvec())), [0, 0, 1], atol=1e-9)


# Fixtures marked "family" are postures of the teacher's own families
# (scripts/family_fixtures.py): each must lie in its family, so a change of a family that is
# not carried into the fixtures (or the other way round) fails here.


def _fixture_postures():
    out = []
    for path in sorted(FIXTURES.glob("*.json")):
        data = json.loads(path.read_text())
        for i, p in enumerate(data["postures"]):
            if p.get("family"):
                out.append(pytest.param(data["object"], p, id=f"{data['object']}-{i}-{p['grasp_type']}"))
    return out or [pytest.param(None, None, marks=pytest.mark.skip(reason="no known-good fixtures"))]


@pytest.mark.parametrize("name,posture", _fixture_postures())
def test_known_good_fixture_lies_in_its_family(name, posture):
    from sim.teacher.grasps import rest_on_object

    f = grasp_family(name, posture["grasp_type"])
    assert posture["synergy"] in (f.synergy, "auto")
    if posture["note"].startswith("family posture (nominal)"):
        nominal = rest_on_object(name, f.nominal())
        np.testing.assert_allclose(posture["obj_p_hand"], nominal.obj_p_hand[0], atol=1e-12)
        np.testing.assert_allclose(posture["obj_q_hand"], nominal.obj_q_hand[0], atol=1e-12)
        return
    fit = f.pose_parameters(posture["obj_p_hand"], posture["obj_q_hand"])
    # reproduced by the family, with wobbles within 3 standard deviations of the teacher's
    assert fit["position_error"] < 1e-4 and np.degrees(fit["angle_error"]) < 0.01, fit
    assert fit["z_max"] < 3.0, fit
    # and the family's ordinary wobble moves away from it: the check can fail
    moved = f.pose_parameters(np.asarray(posture["obj_p_hand"]) + [0.0, 0.0, 0.02], posture["obj_q_hand"])
    assert moved["z_max"] > 3.0 or moved["position_error"] > 1e-3


def test_wrist_roll_and_tilt_pivot_about_the_wrist():
    f = grasp_family("hammer", "power")
    zero = np.zeros(1)
    nominal = f.poses(zero, [0.15], zero, zero, np.zeros((1, 3)))
    turned = f.poses(zero, [0.15], [np.radians(3.0)], [np.radians(-2.0)], np.zeros((1, 3)))
    # the wrist (hand origin) stays, the fingers swing over the object: the reference point
    # moves in the hand frame by |hand_s0| x angle, and y = R s + x still holds exactly
    np.testing.assert_allclose(turned.obj_p_hand, nominal.obj_p_hand, atol=1e-15)
    np.testing.assert_allclose(turned.obj_ref_points, nominal.obj_ref_points, atol=1e-15)
    wrist = Rotation.from_rotvec(np.radians(3.0) * f.roll_axis) * Rotation.from_rotvec(np.radians(-2.0) * f.tilt_axis)
    np.testing.assert_allclose(turned.hand_s[0], wrist.inv().apply(np.array(f.hand_s0)), atol=1e-15)
    assert np.linalg.norm(turned.hand_s - nominal.hand_s) > 0.002  # millimetres, not nothing
    R = Rotation.from_quat(turned.obj_q_hand, scalar_first=True)
    np.testing.assert_allclose(turned.obj_p_hand + R.apply(turned.hand_s), turned.obj_ref_points, atol=1e-12)


@pytest.mark.parametrize("name", list(OBJECTS))
def test_teacher_frames_rest_on_the_object_never_inside_it(name):
    from sim.placement import placement_penetration
    from sim.teacher.grasps import rest_on_object

    for f in grasp_families(name).values():
        sweep = sample_sweep(60, girdle=f.girdle, band=f.band, variability=Variability(), rng=np.random.default_rng(4))
        raw = f.poses(sweep.theta, sweep.u, sweep.roll, sweep.tilt, sweep.aperture)
        rested = f.sweep_poses(sweep)
        depth = placement_penetration(name, raw.obj_p_hand, raw.obj_q_hand)
        assert (placement_penetration(name, rested.obj_p_hand, rested.obj_q_hand) == 0.0).all()
        moved = np.linalg.norm(rested.obj_p_hand - raw.obj_p_hand, axis=1) > 0
        np.testing.assert_array_equal(moved, depth > 0)  # only frames that started inside move
        # ... straight back along the palm normal, the reference point kept: s grows along z
        ds = rested.hand_s - raw.hand_s
        np.testing.assert_allclose(ds[:, :2], 0.0, atol=1e-12)
        assert (ds[:, 2] >= 0).all() and (ds[moved, 2] > 0).all()
        np.testing.assert_array_equal(rested.obj_ref_points, raw.obj_ref_points)
        again = rest_on_object(name, rested)
        np.testing.assert_array_equal(again.obj_p_hand, rested.obj_p_hand)
