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

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "known_good"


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
    poses = f.sweep_poses(sweep)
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


# Types whose family is built on the known-good posture itself. The other families were
# tuned to hold more often under the teacher's variability than a family built on the
# fixture would, or keep the hand orientation shared by a precision/power pair (the case
# the learned offset exists for); docs/teacher.md, "Known-good fixtures", lists them.
ANCHORED = {
    ("spray_bottle", "neck_precision"),
    ("spray_bottle", "base_front"),
    ("spray_bottle", "base_back"),
    ("plate", "palm"),
    ("spoon", "tip"),
}


def _fixture_postures():
    out = []
    for path in sorted(FIXTURES.glob("*.json")):
        data = json.loads(path.read_text())
        for i, p in enumerate(data["postures"]):
            if (data["object"], p["grasp_type"]) in ANCHORED:
                out.append(pytest.param(data["object"], p, id=f"{data['object']}-{i}-{p['grasp_type']}"))
    return out or [pytest.param(None, None, marks=pytest.mark.skip(reason="no known-good fixtures"))]


@pytest.mark.parametrize("name,posture", _fixture_postures())
def test_known_good_fixture_lies_in_its_family(name, posture):
    f = grasp_family(name, posture["grasp_type"])
    assert posture["synergy"] in (f.synergy, "auto")
    fit = f.pose_parameters(posture["obj_p_hand"], posture["obj_q_hand"])
    # reproduced by the family, with wobbles within 1.5 standard deviations of the teacher's
    assert fit["position_error"] < 1e-4 and np.degrees(fit["angle_error"]) < 0.01, fit
    assert fit["z_max"] < 1.5, fit
    # and the family's ordinary wobble moves away from it: the check can fail
    moved = f.pose_parameters(np.asarray(posture["obj_p_hand"]) + [0.0, 0.0, 0.02], posture["obj_q_hand"])
    assert moved["z_max"] > 3.0 or moved["position_error"] > 1e-3
