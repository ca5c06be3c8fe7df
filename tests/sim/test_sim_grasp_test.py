"""The SPEC §7 grasp test on the hammer: auto closing, determinism, instability, inputs.

The known-good / known-bad checks of every object's fixtures (``fixtures/known_good``) are in
``test_sim_known_good.py``.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import norm

from sim import evaluate_postures
from sim.grasp_test import run_trials
from sim.objects import get_object
from sim.results import REASONS, GraspResults, wilson_interval
from sim.scene import load_scene

FIXTURES = Path(__file__).parent / "fixtures" / "known_good"


def _load(path: Path) -> tuple[str, list[dict]]:
    data = json.loads(path.read_text())
    spec = get_object(data["object"])
    assert path.stem == spec.name
    for post in data["postures"]:
        assert post["grasp_type"] in spec.grasp_names
        assert len(post["obj_p_hand"]) == 3 and len(post["obj_q_hand"]) == 4 and post["note"]
    assert {p["grasp_type"] for p in data["postures"]} == set(spec.grasp_names)
    return spec.name, data["postures"]


def _arrays(postures: list[dict]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    p = np.array([x["obj_p_hand"] for x in postures], dtype=float)
    q = np.array([x["obj_q_hand"] for x in postures], dtype=float)
    return p, q / np.linalg.norm(q, axis=1, keepdims=True), [x["synergy"] for x in postures]


@pytest.fixture(scope="module")
def hammer():
    return _arrays(_load(FIXTURES / "hammer.json")[1])


def test_auto_holds_both_hammer_grasp_types(hammer):
    p, q, _ = hammer
    res = evaluate_postures("hammer", p, q, n_threads=2)
    assert list(res.synergy) == ["auto", "auto"]
    assert list(res.reason) == ["ok", "ok"]


def test_palm_turned_away_fails(hammer):
    p, q, _ = hammer
    power = 1
    flip = Rotation.from_quat(q[power], scalar_first=True) * Rotation.from_euler("x", np.pi)
    # rotate the hand 180 deg about its x axis around the handle point, palm now facing away
    r0 = Rotation.from_quat(q[power], scalar_first=True)
    handle_point = p[power] + r0.apply([0.07, 0.0, 0.016])
    p_flip = handle_point - flip.apply([0.07, 0.0, -0.042])
    res = evaluate_postures("hammer", p_flip, flip.as_quat(scalar_first=True), synergy="power", n_threads=1)
    assert not res.success[0] and res.reason[0] in ("no_contact", "slip", "lost_contact")


def test_results_do_not_depend_on_threads_batch_position_seed_or_quaternion_sign(hammer):
    p, q, syn = hammer
    far = p[:1] - 0.15 * Rotation.from_quat(q[:1], scalar_first=True).as_matrix()[:, :, 2]
    pp, qq, ss = np.concatenate([p, far]), np.concatenate([q, q[:1]]), syn + ["power"]
    a = evaluate_postures("hammer", pp, qq, synergy=ss, seed=0, n_threads=1)
    b = evaluate_postures("hammer", pp, qq, synergy=ss, seed=0, n_threads=1)
    c = evaluate_postures("hammer", pp, -qq, synergy=ss, seed=7, n_threads=2)
    rev = evaluate_postures("hammer", pp[::-1], qq[::-1], synergy=ss[::-1], seed=3, n_threads=2)
    one_by_one = run_trials(load_scene("hammer"), pp, qq, np.array(ss), n_threads=2, chunk_postures=1)
    for other in (b, c, one_by_one):
        for field in ("success", "reason", "displacement", "rotation", "n_contact_bodies", "penetration"):
            np.testing.assert_array_equal(getattr(a, field), getattr(other, field))
    for field in ("reason", "displacement", "rotation", "n_contact_bodies"):
        np.testing.assert_array_equal(getattr(a, field), getattr(rev, field)[::-1])
    assert list(a.reason) == ["ok", "ok", "no_contact"]


def test_unstable_trial_is_reported_and_the_batch_goes_on(hammer):
    """A near-massless object (1 mg) under stiff finger contacts explodes: 'unstable', no raise."""
    p, q, _ = hammer
    scene = load_scene("hammer")
    model = copy.deepcopy(scene.model)
    body = model.body("hammer/hammer").id
    model.body_mass[body] = 1e-6
    model.body_inertia[body] *= 1e-6 / 0.6
    broken = dataclasses.replace(scene, model=model)
    far = p[1] + [0.5, 0.5, 0.5]
    res = run_trials(broken, np.stack([p[1], far]), q[[1, 1]], np.array(["power", "power"]))
    assert list(res.reason) == ["unstable", "no_contact"]
    assert not res.success.any() and np.isnan(res.displacement).all()


def test_instability_during_the_perturbations_is_reported(hammer):
    """Perturbation forces 1e9 times the weight blow the object away: 'unstable', no raise."""
    p, q, syn = hammer
    scene = load_scene("hammer")
    model = copy.deepcopy(scene.model)
    model.actuator_gear[scene.perturb_act] *= 1e9
    broken = dataclasses.replace(scene, model=model)
    res = run_trials(broken, p, q, np.array(syn))
    assert list(res.reason) == ["unstable", "unstable"]
    assert np.isnan(res.displacement).all()


def test_bad_inputs_name_the_argument_and_indices(hammer):
    p, q, _ = hammer
    with pytest.raises(ValueError, match="object_name.*'anvil'.*hammer.*plate.*spoon.*spray_bottle"):
        evaluate_postures("anvil", p, q)
    bad_p = p.copy()
    bad_p[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"obj_p_hand.*1 row \(first: 1\)"):
        evaluate_postures("hammer", bad_p, q)
    bad_q = q.copy()
    bad_q[1] *= 1.5
    with pytest.raises(ValueError, match=r"obj_q_hand.*unit.*first: 1"):
        evaluate_postures("hammer", p, bad_q)
    with pytest.raises(ValueError, match="obj_p_hand and obj_q_hand"):
        evaluate_postures("hammer", p, q[:1])
    with pytest.raises(ValueError, match="synergy.*'fist'.*indices \\[1\\]"):
        evaluate_postures("hammer", p, q, synergy=["power", "fist"])
    with pytest.raises(ValueError, match="synergy must be one name or 2"):
        evaluate_postures("hammer", p, q, synergy=["power"])
    with pytest.raises(ValueError, match="n_threads"):
        evaluate_postures("hammer", p, q, n_threads=0)
    with pytest.raises(ValueError, match="seed"):
        evaluate_postures("hammer", p, q, seed=1.5)


def test_wilson_interval_matches_the_closed_form():
    z = norm.ppf(0.975)
    for k, n in [(0, 10), (3, 10), (10, 10), (57, 200), (1, 2000)]:
        ph = k / n
        centre = (ph + z * z / (2 * n)) / (1 + z * z / n)
        half = z / (1 + z * z / n) * np.sqrt(ph * (1 - ph) / n + z * z / (4 * n * n))
        assert wilson_interval(k, n) == pytest.approx((centre - half, centre + half), abs=1e-12)
    assert all(np.isnan(wilson_interval(0, 0)))
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(3, 2)


def test_results_summary_and_json_round_trip():
    res = GraspResults(
        object_name="hammer",
        success=np.array([True, False, False]),
        reason=np.array(["ok", "slip", "penetration"]),
        displacement=np.array([0.001, 0.05, np.nan]),
        rotation=np.array([0.01, 0.5, np.nan]),
        n_contact_bodies=np.array([5, 3, 2]),
        penetration=np.array([0.0, 0.0, 0.01]),
        synergy=np.array(["auto"] * 3),
    )
    s = res.summary()
    assert s["n"] == 3 and s["n_success"] == 1 and s["success_fraction"] == pytest.approx(1 / 3)
    assert s["reasons"] == {r: int(r in ("ok", "slip", "penetration")) for r in REASONS}
    assert s["wilson_low"] < 1 / 3 < s["wilson_high"]
    back = GraspResults.from_dict(json.loads(res.to_json()))
    for field in ("success", "reason", "n_contact_bodies", "penetration", "synergy"):
        np.testing.assert_array_equal(getattr(back, field), getattr(res, field))
    np.testing.assert_array_equal(back.displacement, res.displacement)  # NaN -> null -> NaN
