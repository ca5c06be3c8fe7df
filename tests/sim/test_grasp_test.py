"""The grasp test of docs/spec.md §7 on the hammer: auto closing, determinism, instability, inputs.

The known-good / known-bad checks of every object's fixtures (``fixtures/known_good``) are in
``test_known_good.py``. These tests pin the harness's mechanics (reproducible, batched,
failures reported rather than raised) on the hand-placed
hammer fixtures under the protocol they were written for, ``sim.FORMER_PROTOCOL``; the default
protocol's judgement is pinned in ``test_grading.py``.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from scipy.spatial.transform import Rotation
from scipy.stats import norm

import functools

import sim
import sim.grasp_test as grasp_test
from sim.controls import initial_states
from sim.grading import unstable_trajectories
from sim.grasp_protocol import FORMER_PROTOCOL, MAX_SPEED, PhaseSteps
from sim.grasp_test import run_trials
from sim.kinematics import dof_lever_arms
from sim.hand import auto_synergy
from sim.objects import SPOON, get_object
from sim.results import REASONS, GraspResults, wilson_interval
from sim.scene import load_scene

FIXTURES = Path(__file__).parent / "fixtures" / "known_good"
evaluate_postures = functools.partial(sim.evaluate_postures, grasp_protocol=FORMER_PROTOCOL)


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
    return _arrays([x for x in _load(FIXTURES / "hammer.json")[1] if not x.get("family")])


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
    one_by_one = run_trials(load_scene("hammer"), pp, qq, np.array(ss), n_threads=2, chunk_postures=1,
                            grasp_protocol=FORMER_PROTOCOL)
    for other in (b, c, one_by_one):
        for field in ("success", "reason", "displacement", "rotation", "n_contact_bodies", "penetration",
                      "grip_force", "push_displacement", "settle_rotation", "contact_class"):  # fmt: skip
            np.testing.assert_array_equal(getattr(a, field), getattr(other, field))
    for field in ("reason", "displacement", "rotation", "n_contact_bodies"):
        np.testing.assert_array_equal(getattr(a, field), getattr(rev, field)[::-1])
    assert list(a.reason) == ["ok", "ok", "no_contact"]


def test_unstable_trial_is_reported_and_the_batch_goes_on(hammer):
    """Contacts 1e12 stiff with no damping make the solver diverge: 'unstable', no raise."""
    p, q, _ = hammer
    scene = load_scene("hammer")
    model = copy.deepcopy(scene.model)
    model.geom_solref[scene.obj_geom_mask] = (-1e12, 0.0)  # direct stiffness, damping 0
    broken = dataclasses.replace(scene, model=model)
    far = p[1] + [0.5, 0.5, 0.5]
    res = run_trials(broken, np.stack([p[1], far]), q[[1, 1]], np.array(["power", "power"]),
                     grasp_protocol=FORMER_PROTOCOL)
    assert list(res.reason) == ["unstable", "no_contact"]
    assert not res.success.any() and np.isnan(res.displacement).all()


def test_a_flung_featherweight_is_lost_not_unstable(hammer):
    """A 1 mg hammer is flicked away by the closing fingers (ring DIP at 62 rad/s, the hammer at
    5 m/s; finite, time continuous): a physical outcome, graded 'no_contact'."""
    p, q, _ = hammer
    scene = load_scene("hammer")
    model = copy.deepcopy(scene.model)
    body = model.body("hammer/hammer").id
    model.body_mass[body] = 1e-6
    model.body_inertia[body] *= 1e-6 / 0.6
    res = run_trials(dataclasses.replace(scene, model=model), p[1:2], q[1:2], np.array(["power"]),
                     grasp_protocol=FORMER_PROTOCOL)
    assert list(res.reason) == ["no_contact"]


def test_instability_during_the_perturbations_is_reported(hammer):
    """Perturbation forces 1e9 times the weight blow the object away: 'unstable', no raise."""
    p, q, syn = hammer
    scene = load_scene("hammer")
    model = copy.deepcopy(scene.model)
    model.actuator_gear[scene.perturb_act] *= 1e9
    broken = dataclasses.replace(scene, model=model)
    res = run_trials(broken, p, q, np.array(syn), grasp_protocol=FORMER_PROTOCOL)
    assert list(res.reason) == ["unstable", "unstable"]
    assert np.isnan(res.displacement).all()



def test_lever_arms_match_the_spoon_geometry():
    """The spoon's angular dofs scale by its farthest geometry from each axis (sim/objects.py)."""
    scene = load_scene("spoon")
    arms = dof_lever_arms(scene.model)
    d = SPOON.dims
    a = scene.obj_dof_adr
    np.testing.assert_array_equal(arms[a : a + 3], 1.0)
    length = d["handle_length"] + d["bowl_length"]
    np.testing.assert_allclose(arms[a + 3 : a + 5], np.hypot(length, d["bowl_width"] / 2), atol=1e-3)
    # about the handle axis: the bowl's rim corner and its outer bottom, 2.3 cm away
    assert arms[a + 5] == pytest.approx(np.hypot(d["bowl_width"] / 2, d["bowl_depth"] + d["bowl_thickness"]), abs=1e-3)
    fingers = arms[scene.hand_dof_adr + 6 : a]
    assert ((fingers > 0.015) & (fingers < 0.15)).all()


def _spoon_states(qvel_at: int, value: float, nstep: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Full-physics states of the spoon scene at rest except one dof, time advancing by steps."""
    model = load_scene("spoon").model
    n = 1 + model.nq + model.nv
    states = np.zeros((1, nstep, n))
    states[0, :, 1 : 1 + model.nq] = model.qpos0
    states[0, :, 0] = model.opt.timestep * np.arange(1, nstep + 1)
    states[0, 1, 1 + model.nq + qvel_at] = value
    return states, np.zeros(1)


def test_speed_criterion_is_a_point_speed():
    """80 rad/s about the spoon's handle (< 2 m/s at its geometry) is motion; 50 m/s is not."""
    scene = load_scene("spoon")
    a = scene.obj_dof_adr
    arms = dof_lever_arms(scene.model)
    for dof, rate, expect in [
        (a + 5, 80.0, False),  # spin about the handle: 1.9 m/s at the bowl's rim
        (a + 3, 80.0, False),  # tumbling end over end: 15 m/s at the bowl's tip
        (a + 3, 1.01 * MAX_SPEED / arms[a + 3], True),
        (a + 5, 1.01 * MAX_SPEED / arms[a + 5], True),
        (a, 1.01 * MAX_SPEED, True),  # translation in m/s
        (a, 0.99 * MAX_SPEED, False),
    ]:
        states, t0 = _spoon_states(dof, rate)
        assert bool(unstable_trajectories(scene, states, t0)[0]) is expect, (dof, rate)


# A teacher "side" pinch (sim.teacher, seed 0, noise off) that the former per-dof rule
# |qvel| > 50 flagged: released from the hold, the handle snaps round its own axis between
# the pads (up to 87 rad/s at the 2 ms step, 28-41 rad/s at 0.25-0.5 ms) and the spoon pitches
# about its width (3 m/s at the bowl); the simulation stays finite, continuous and converged.
SPOON_SIDE_SNAP = (
    [0.04206726328286253, -0.0952310889307792, 0.11844393614168368],
    [0.2691227147393653, 0.10519832541964858, 0.6153415926851281, 0.7333900742796741],
)


def test_spoon_snapping_round_its_handle_is_graded_not_unstable():
    scene = load_scene("spoon")
    p = np.array([SPOON_SIDE_SNAP[0]])
    q = np.array([SPOON_SIDE_SNAP[1]])
    data = grasp_test.mujoco.MjData(scene.model)
    init = initial_states(scene, p, q, data)
    steps = PhaseSteps.of(FORMER_PROTOCOL, scene.model.opt.timestep)
    runner = grasp_test.rollout.Rollout(nthread=0)
    try:
        batch = grasp_test._BatchContext(scene, runner, (data,), FORMER_PROTOCOL, steps)
        _, trajectories, _, _ = grasp_test._close(batch, init, p, q, np.array(["precision"]), through_settle=True)
    finally:
        runner.close()
    states = trajectories[0]
    assert states.shape[0] == steps.close + steps.settle
    model = scene.model
    qvel = states[:, 1 + model.nq :][:, : model.nv]
    assert np.abs(qvel[:, scene.obj_dof_adr + 5]).max() > 50.0  # the old rule fires here
    assert np.isfinite(states).all()
    res = run_trials(scene, p, q, np.array(["precision"]), grasp_protocol=FORMER_PROTOCOL)
    # graded by its motion: it held the 45 g steel spoon; the 10.5 g plastic spoon of issue 20 slips
    assert res.reason[0] == "slip" and np.isfinite(res.displacement[0])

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
        closed_with=np.array(["precision", "power", "power"]),
        palm_clearance=np.array([0.04, 0.001, np.inf]),
        close_displacement=np.array([0.002, 0.004, np.nan]),
        close_rotation=np.array([0.02, 0.04, np.nan]),
        settle_displacement=np.array([0.001, 0.01, np.nan]),
        settle_rotation=np.array([0.01, 0.1, np.nan]),
        push_displacement=np.array([[0.001] * 6, [0.05] * 6, [np.nan] * 6]),
        push_rotation=np.array([[0.01] * 6, [0.5] * 6, [np.nan] * 6]),
        push_time=np.array([[1.0] * 6, [0.25] * 6, [np.nan] * 6]),
        push_grip_force=np.array([[26.0] * 6, [30.0] * 6, [np.nan] * 6]),
        grip_force=np.array([20.0, 30.0, np.nan]),
        grip_force_target=np.array([21.0, 21.0, np.nan]),
        contact_set=(("index_distal", "thumb_distal"), ("palm",), ()),
        contact_class=np.array(["pinch", "other", "other"]),
        approach_offset=np.array([0.0, 0.0, 0.0]),
    )
    s = res.summary()
    assert s["trials"] == 3 and s["successes"] == 1 and s["success"] == pytest.approx(1 / 3)
    assert s["reasons"] == {r: int(r in ("ok", "slip", "penetration")) for r in REASONS}
    assert s["wilson_low"] < 1 / 3 < s["wilson_high"]
    # penetration is counted apart from holding
    assert s["n_tested"] == 2 and s["holding_fraction"] == 0.5
    assert s["contact_classes"] == {"pinch": 1, "wrap": 0, "other": 0} and s["median_grip_force"] == 20.0
    assert s["median_peak_grip_force"] == 26.0
    assert res.summary(expected_class="wrap")["n_type_true"] == 0
    assert res.summary(expected_class=["pinch", "wrap", "wrap"])["n_type_true"] == 1
    part = res.summary(mask=np.array([True, True, False]))
    assert part["trials"] == 2 and part["successes"] == 1 and part["success"] == 0.5
    assert part["reasons"] == {r: int(r in ("ok", "slip")) for r in REASONS}
    assert (part["wilson_low"], part["wilson_high"]) == wilson_interval(1, 2)
    with pytest.raises(ValueError, match="mask"):
        res.summary(mask=np.array([True, False]))
    with pytest.raises(ValueError, match="expected_class.*'grip'"):
        res.summary(expected_class="grip")
    back = GraspResults.from_dict(json.loads(res.to_json()))
    for field in ("success", "reason", "n_contact_bodies", "penetration", "synergy", "closed_with", "palm_clearance",
                  "contact_class", "grip_force", "push_displacement", "settle_rotation"):  # fmt: skip
        np.testing.assert_array_equal(getattr(back, field), getattr(res, field))
    assert back.contact_set == res.contact_set
    np.testing.assert_array_equal(back.displacement, res.displacement)  # NaN -> null -> NaN


def test_auto_closes_teacher_postures_with_their_types_synergy():
    """``auto`` is told neither object nor type, yet closes (nearly) every noise-free teacher
    posture with its type's synergy, and those trials are the own-synergy trials bitwise.

    The touch-probe ``auto`` it replaced held 0 of 16 hammer pinches (own synergy 12) and 1 of
    16 plate-rim pinches (own 13): ``docs/sim.md``.
    """
    from sim.teacher import demonstrate

    for obj in ("hammer", "plate", "spoon", "spray_bottle"):
        d = demonstrate(obj, n_per_type=200, noise=False, seed=3)
        clearance = sim.palm_clearance(obj, d.obj_p_hand, d.obj_q_hand)
        auto = np.array([auto_synergy(c) for c in clearance])
        for k, name in enumerate(d.grasp_names):
            own = (auto[d.labels == k] == d.synergies[k]).mean()
            if (obj, name) == ("spray_bottle", "neck_precision"):
                # the palm 0-25 mm behind the neck: a fifth of these pinches close as pinches (199 of
                # 1000 of this seed), because the palm's rays stay 15 mm inside its sides (the hand's
                # palm_ray_inset); inset 5 mm, the side rays meet the neck and none does
                assert own >= 0.1, own
            else:
                assert own >= 0.97, (obj, name)

    d = demonstrate("hammer", n_per_type=60, noise=False, seed=2)
    pick = np.concatenate([np.flatnonzero(d.labels == k)[:3] for k in range(len(d.grasp_names))])
    own = [d.synergies[d.labels[i]] for i in pick]
    a = sim.evaluate_postures("hammer", d.obj_p_hand[pick], d.obj_q_hand[pick], synergy="auto", n_threads=2)
    b = sim.evaluate_postures("hammer", d.obj_p_hand[pick], d.obj_q_hand[pick], synergy=own, n_threads=2)
    assert list(a.closed_with) == own and np.isfinite(a.palm_clearance[a.closed_with == "power"]).all()
    for field in ("reason", "displacement", "rotation", "grip_force", "contact_class"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_with_rows_replaces_the_masked_rows_in_order():
    fixture = json.loads((Path(__file__).parent / "fixtures" / "known_good" / "hammer.json").read_text())["postures"]
    p = np.array([x["obj_p_hand"] for x in fixture[:3]])
    q = np.array([x["obj_q_hand"] for x in fixture[:3]])
    base = sim.evaluate_postures("hammer", p, q, synergy="power", n_threads=2)
    other = sim.evaluate_postures("hammer", p[[0, 2]], q[[0, 2]], synergy="precision", n_threads=2)
    merged = base.with_rows(np.array([True, False, True]), other)
    whole = sim.evaluate_postures("hammer", p, q, synergy=["precision", "power", "precision"], n_threads=2)
    _assert_same_results(merged, whole)
    with pytest.raises(ValueError, match="mask"):
        base.with_rows(np.array([True, False, False]), other)


@contextlib.contextmanager
def _batch(name: str, grasp_protocol):
    """(scene, the grasp test's batch context with one thread, its data) of ``name``, the scene with
    the protocol's time step, hold and contact model as the test runs it."""
    scene = grasp_test.protocol_scene(load_scene(name), grasp_protocol)
    data = mujoco.MjData(scene.model)
    runner = rollout.Rollout(nthread=0)
    try:
        yield scene, grasp_test._BatchContext(scene, runner, (data,), grasp_protocol,
                                              PhaseSteps.of(grasp_protocol, scene.model.opt.timestep)), data
    finally:
        runner.close()


def _assert_same_results(got_results, want_results) -> None:
    """Every field of two GraspResults but ``meta`` equal, arrays bitwise."""
    for f in dataclasses.fields(want_results):
        if f.name != "meta":
            got, want = getattr(got_results, f.name), getattr(want_results, f.name)
            if isinstance(want, np.ndarray):
                np.testing.assert_array_equal(got, want, err_msg=f.name)
            else:
                assert got == want, f.name


def test_as_auto_equals_a_full_auto_run_and_simulates_only_what_auto_closes_otherwise():
    from sim.grasp_protocol import DEFAULT_PROTOCOL
    from sim.teacher import demonstrate

    # the bottle at the base step (a quarter of its own steps): the equality is the bookkeeping's,
    # and as_auto must re-run what it re-runs under the protocol recorded in the results
    base_step = dataclasses.replace(DEFAULT_PROTOCOL, step_divisors=())
    d = demonstrate("spray_bottle", 60, noise=False, seed=4)
    pick = np.concatenate([np.flatnonzero(d.labels == k)[::20] for k in range(len(d.grasp_names))])
    own = [d.synergies[d.labels[i]] for i in pick]
    p, q = d.obj_p_hand[pick], d.obj_q_hand[pick]
    res = sim.evaluate_postures("spray_bottle", p, q, synergy=own, seed=3, n_threads=2, grasp_protocol=base_step)
    assert (res.closed_with != [sim.auto_synergy(c) for c in res.palm_clearance]).any()  # the neck pinches
    derived = grasp_test.as_auto(res, p, q, n_threads=2)
    full = sim.evaluate_postures("spray_bottle", p, q, synergy="auto", seed=3, n_threads=2, grasp_protocol=base_step)
    _assert_same_results(derived, full)
    with pytest.raises(ValueError, match="obj_p_hand"):
        grasp_test.as_auto(res, p[:-1], q[:-1])


def test_the_last_closing_sample_of_a_record_is_the_pose_at_the_end_of_the_close(hammer_known_good):
    """The close's last sample (t = close time) is where the close left the object, not the
    settled pose the grip and release arrived at afterwards (they are written to another array)."""
    from sim.grasp_protocol import DEFAULT_PROTOCOL
    from sim.kinematics import hand_pose_of_object

    fixture = hammer_known_good("precision")[0]
    p, q = np.array([fixture["obj_p_hand"]]), np.array([fixture["obj_q_hand"]])
    res = sim.evaluate_postures("hammer", p, q, synergy=fixture["synergy"], record=True, n_threads=1)
    rec = res.records[0]
    with _batch("hammer", DEFAULT_PROTOCOL) as (scene, batch, data):
        steps = batch.steps
        _, states, _, _ = grasp_test._close(batch, initial_states(scene, p, q, data), p, q,
                                         np.array([fixture["synergy"]]), through_settle=False)
    end_of_close = hand_pose_of_object(scene, states[0, -1, 1 : 1 + scene.model.nq])
    last = np.flatnonzero(np.asarray(rec.phase) == "close")[-1]
    assert rec.time[last] == pytest.approx(steps.close * scene.model.opt.timestep)
    assert np.array_equal(np.concatenate([rec.hand_p_obj[last], rec.hand_q_obj[last]]), end_of_close)
    settled = np.flatnonzero(np.asarray(rec.phase) == "settle")[-1]
    assert not np.allclose(rec.hand_p_obj[settled], rec.hand_p_obj[last], atol=1e-6)  # the test can tell them apart
    # the close's motion is measured at every step, the record samples it: its maximum bounds theirs
    from sim.kinematics import motion_from

    closing = np.asarray(rec.phase) == "close"
    sampled = motion_from(scene, np.concatenate([rec.hand_p_obj[0], rec.hand_q_obj[0]]),
                          np.concatenate([rec.hand_p_obj[closing], rec.hand_q_obj[closing]], axis=1))
    assert 0 < sampled[0].max() <= res.close_displacement[0] < 1.2 * sampled[0].max()
    assert 0 < sampled[1].max() <= res.close_rotation[0] < 1.2 * sampled[1].max()


def test_the_grip_of_every_push_step_is_the_normal_force_of_its_state_and_its_peak_is_recorded(hammer_known_good):
    """The rollouts' grip (the scene's contact sensor) at step j is the contacts' normal force
    at the state step j starts from; a push's recorded peak is the largest over its steps."""
    from sim.contacts import normal_force
    from sim.controls import push_control, set_state
    from sim.grasp_protocol import DEFAULT_PROTOCOL, REFERENCE_PROTOCOL

    fixture = hammer_known_good("power")[0]
    p, q = np.array([fixture["obj_p_hand"]]), np.array([fixture["obj_q_hand"]])
    with _batch("hammer", REFERENCE_PROTOCOL) as (scene, batch, data):
        targets, states, _, closing = grasp_test._close(batch, initial_states(scene, p, q, data), p, q,
                                               np.array([fixture["synergy"]]), through_settle=False)
        (model,), states, _, _, _ = grasp_test._grip_and_release(batch, states[:, -1], targets, p, q, closing)
        gripping = dataclasses.replace(scene, model=model)
        control = push_control(scene, targets[0], p[0], q[0], 1.0)[:1]
        trajs, grips = batch.rollout(states[:, -1], control[:, None], 40, models=[model])
    expected = []
    for j in range(1, 40, 13):
        set_state(gripping, data, trajs[0, j - 1], control[0])
        expected.append(normal_force(gripping, data))
    np.testing.assert_allclose(grips[0, 1::13], expected, rtol=1e-4)
    assert grips[0].max() > 1.02 * grips[0, 1]  # the push loads the grasp: the grip is not constant

    res = sim.evaluate_postures("hammer", p, q, synergy=fixture["synergy"], n_threads=1,
                                grasp_protocol=REFERENCE_PROTOCOL)
    assert res.success[0]
    assert (res.push_grip_force[0] >= 0.9 * res.grip_force[0]).all()
    assert res.summary()["median_peak_grip_force"] == res.push_grip_force[0].max()
    stopped = sim.evaluate_postures("hammer", p, q, synergy=fixture["synergy"], n_threads=1,
                                    grasp_protocol=DEFAULT_PROTOCOL)
    # a push that ends once decided saw a part of the reference's steps: its peak is at most the reference's
    assert (stopped.push_grip_force[0] <= res.push_grip_force[0] * (1 + 1e-6)).all()


def test_a_servo_moves_the_bodies_distal_to_its_joint():
    from sim.controls import actuated_bodies

    scene = load_scene("hammer")
    moved = actuated_bodies(scene)
    names = {mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_BODY, b).rsplit("/", 1)[-1]: b
             for b in range(scene.model.nbody)}

    def bodies(servo: str) -> set[str]:
        row = moved[scene.hand_actuators.index(servo)]
        return {name for name, b in names.items() if row[b]}

    assert bodies("index_mcp") == {"index_proximal", "index_middle", "index_distal"}
    assert bodies("index_dip") == {"index_distal"}
    assert bodies("thumb_ip") == {"thumb_distal"}
    assert "palm" not in set().union(*(bodies(s) for s in scene.hand_actuators))


def test_a_digit_that_touches_in_the_close_keeps_the_close_strength_and_the_grip_still_reaches_its_target(hammer_known_good):
    """With close_strength < 1 every servo whose digit touches the object at the end of the
    close presses with that fraction of its force limit, the others with all of it; the squeeze
    at the end of the close is the lower for it, and the grip phase sets the same target."""
    from sim.contacts import hand_object_contacts, normal_force
    from sim.controls import actuated_bodies, hold_control, set_state
    from sim.grasp_protocol import DEFAULT_PROTOCOL

    fixture = hammer_known_good("precision")[0]  # a pinch: not every digit touches
    p, q = np.array([fixture["obj_p_hand"]]), np.array([fixture["obj_q_hand"]])
    squeeze = {}
    for strength in (1.0, 0.25):
        grasp_protocol = dataclasses.replace(DEFAULT_PROTOCOL, close_strength=strength, touch_response="yield")
        with _batch("hammer", grasp_protocol) as (scene, batch, data):
            targets, states, bad, (model,) = grasp_test._close(batch, initial_states(scene, p, q, data), p, q,
                                                               np.array([fixture["synergy"]]), through_settle=False)
            assert not bad[0]
            closing = dataclasses.replace(scene, model=model)
            set_state(closing, data, states[0, -1], hold_control(scene, targets[0], 1.0, p[0], q[0], "ramp"))
            squeeze[strength] = normal_force(closing, data)
            touched = actuated_bodies(scene)[:, scene.model.geom_bodyid[hand_object_contacts(scene, data)[1]]].any(1)
            full = scene.model.actuator_forcerange[scene.hand_act, 1]
            limits = model.actuator_forcerange[scene.hand_act, 1]
            if strength == 1.0:
                assert model is scene.model
            else:
                kept = limits < full  # a digit that touched once keeps the close strength
                assert touched.any() and kept[touched].all()
                np.testing.assert_allclose(limits[kept], strength * full[kept])
                np.testing.assert_array_equal(limits[~kept], full[~kept])
        result = sim.evaluate_postures("hammer", p, q, synergy=fixture["synergy"], grasp_protocol=grasp_protocol,
                                       n_threads=1)
        assert abs(result.grip_force[0] - result.grip_force_target[0]) < 0.5 * result.grip_force_target[0]
    assert squeeze[0.25] < 0.5 * squeeze[1.0]


def test_a_pressing_servo_holds_the_posture_with_its_share_of_the_force_limit():
    """press_posture: at rest, each pressing servo exerts ``strength`` of its force limit in
    the direction of its target, the others nothing, and the targets stay in the control
    range."""
    from sim.controls import closing_targets, press_posture

    scene = load_scene("hammer")
    model, data = scene.model, mujoco.MjData(scene.model)
    lo, hi = model.actuator_ctrlrange[scene.hand_act].T
    data.qpos[scene.finger_qpos_adr] = lo + 0.4 * (hi - lo)
    mujoco.mj_forward(model, data)
    toward = closing_targets(scene, "power")
    toward[0] = lo[0]  # one servo presses the other way
    pressing = np.zeros(scene.hand_act.size, dtype=bool)
    pressing[[0, 1, 2, 17]] = True
    targets = press_posture(scene, data, pressing, toward, 0.3)
    assert ((targets >= lo) & (targets <= hi)).all()
    data.ctrl[scene.hand_act] = targets
    mujoco.mj_forward(model, data)
    limits = model.actuator_forcerange[scene.hand_act]
    want = np.where(toward >= data.qpos[scene.finger_qpos_adr], limits[:, 1], limits[:, 0]) * 0.3 * pressing
    np.testing.assert_allclose(data.actuator_force[scene.hand_act], want, atol=1e-9)
    assert data.actuator_force[scene.hand_act[0]] < 0 < data.actuator_force[scene.hand_act[1]]


def test_a_followed_grip_is_corrected_only_outside_its_band_and_by_at_most_the_step():
    from sim.controls import GRIP_STEP, grip_correction

    grip = np.array([10.0, 11.0, 9.0, 11.5, 8.0, 2.0, 0.0, np.nan, 40.0])
    got = grip_correction(grip, np.full(grip.size, 10.0), 0.1)
    np.testing.assert_allclose(got, [1.0, 1.0, 1.0, 10 / 11.5, 10 / 8, GRIP_STEP, GRIP_STEP, 1.0, 1 / GRIP_STEP])
    assert (grip_correction(grip, np.full(grip.size, 10.0), 0.2)[[3, 4]] == 1.0).all()  # the band is the band


def test_a_regrip_scales_the_servo_torques_at_the_posture():
    """regrip: at rest the servos exert ``factor`` times the torques their old targets gave
    (``kp (target - q)`` within the force limits; a saturated servo's limit is what is scaled),
    with the servos' gain, so the posture stays as stiff."""
    from sim.controls import regrip

    scene = load_scene("hammer")
    model, data = scene.model, mujoco.MjData(scene.model)
    lo, hi = model.actuator_ctrlrange[scene.hand_act].T
    q = lo + 0.4 * (hi - lo)
    data.qpos[scene.finger_qpos_adr] = q
    old = np.where(np.arange(q.size) % 2 == 0, hi, q + 0.01)  # saturated and within the limits
    data.ctrl[scene.hand_act] = old
    mujoco.mj_forward(model, data)
    before = data.actuator_force[scene.hand_act].copy()
    assert (np.abs(before) == model.actuator_forcerange[scene.hand_act, 1]).any()
    data.ctrl[scene.hand_act] = regrip(scene, q, old, 0.6)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.actuator_force[scene.hand_act], 0.6 * before, atol=1e-9)


def test_a_followed_grip_stays_near_its_target_through_the_settle_and_the_pushes(hammer_known_good):
    """grip_control="follow" on the hammer fixtures: after the settle every grip is within 15 % of
    its target and no push raises the squeeze (the grip less the push's force, which the contacts
    also carry) beyond 1.5 times the target, where the set grip ends the settle 40 % over it and a
    push doubles it; every fixture still holds. The push's reaction does not loosen the squeeze:
    in the pushes the grip sits at about its target plus the push's force. A push twice as hard
    gets a grip set for it."""
    from sim.controls import push_force
    from sim.grasp_protocol import DEFAULT_PROTOCOL

    p, q, synergy = _arrays(hammer_known_good())
    got = {control: sim.evaluate_postures("hammer", p, q, synergy=synergy, n_threads=1,
                                          grasp_protocol=dataclasses.replace(DEFAULT_PROTOCOL, grip_control=control))
           for control in ("set", "follow")}
    for control, results in got.items():
        assert results.success.all(), control
    push = push_force(load_scene("hammer"), 1.0)
    settled = {c: r.grip_force / r.grip_force_target for c, r in got.items()}
    peak = {c: (r.push_grip_force.max(axis=1) - push) / r.grip_force_target for c, r in got.items()}
    assert (np.abs(settled["follow"] - 1) <= 0.15).all() and (peak["follow"] <= 1.5).all()
    assert (np.abs(settled["set"] - 1) > 0.15).any() and (peak["set"] > 1.5).any()
    follow = got["follow"]
    assert (np.median(follow.push_grip_force, axis=1) >= follow.grip_force_target + 0.5 * push).all()
    # and it rises with the load: pushed with twice the weight, every push grips harder
    harder = sim.evaluate_postures("hammer", p, q, synergy=synergy, n_threads=1, grasp_protocol=dataclasses.replace(
        DEFAULT_PROTOCOL, grip_control="follow", push_load=2.0))
    assert (np.median(harder.push_grip_force, axis=1) > 1.5 * harder.grip_force_target).all()


def test_a_followed_grip_does_not_depend_on_threads_chunks_or_batch_position(hammer_known_good):
    """The followed grip's readings and corrections are per trial: its results are bitwise the
    same whatever runs beside it."""
    from sim.grasp_protocol import DEFAULT_PROTOCOL

    p, q, synergy = _arrays(hammer_known_good())
    follow = dataclasses.replace(DEFAULT_PROTOCOL, grip_control="follow")
    a = sim.evaluate_postures("hammer", p, q, synergy=synergy, n_threads=1, grasp_protocol=follow)
    one_by_one = run_trials(load_scene("hammer"), p, q, np.array(synergy), n_threads=2, chunk_postures=1,
                            grasp_protocol=follow)
    rev = sim.evaluate_postures("hammer", p[::-1], q[::-1], synergy=synergy[::-1], n_threads=2, grasp_protocol=follow)
    for field in ("reason", "grip_force", "settle_displacement", "push_displacement", "push_rotation",
                  "push_grip_force", "push_time"):
        np.testing.assert_array_equal(getattr(a, field), getattr(one_by_one, field), err_msg=field)
        np.testing.assert_array_equal(getattr(a, field), getattr(rev, field)[::-1], err_msg=field)


def test_a_guarded_close_barely_moves_an_object_held_as_softly_as_by_an_arm_and_the_grip_reaches_its_target(hammer_known_good):
    """touch_response="stop": each digit stops where it touches and presses with the close
    strength, so against a hold of 1000 N/m the close moves the object a fraction of what the
    full-strength close does (which shoves it); the grip starts from every servo at the close
    strength and reaches its target."""
    from sim.grasp_protocol import DEFAULT_PROTOCOL

    fixture = hammer_known_good("precision")[0]
    p, q = np.array([fixture["obj_p_hand"]]), np.array([fixture["obj_q_hand"]])
    guarded = DEFAULT_PROTOCOL  # a hold of 1000 N/m, the guarded close at 5 %
    soft = dataclasses.replace(guarded, close_strength=1.0, touch_response="yield")
    with _batch("hammer", guarded) as (scene, batch, data):
        _, _, bad, (model,) = grasp_test._close(batch, initial_states(scene, p, q, data), p, q,
                                                np.array([fixture["synergy"]]), through_settle=False)
        assert not bad[0]
        np.testing.assert_allclose(model.actuator_forcerange[scene.hand_act],
                                   0.05 * scene.model.actuator_forcerange[scene.hand_act])
    results = {name: sim.evaluate_postures("hammer", p, q, synergy=fixture["synergy"], grasp_protocol=protocol,
                                           n_threads=1)
               for name, protocol in (("full", soft), ("yield", dataclasses.replace(guarded, touch_response="yield")),
                                      ("guarded", guarded),
                                      ("stop at full", dataclasses.replace(guarded, close_strength=1.0)))}
    assert results["guarded"].close_displacement[0] < 0.5 * results["full"].close_displacement[0]
    assert results["guarded"].close_displacement[0] != results["yield"].close_displacement[0]
    # a digit that stops at contact presses with all its strength there, and no longer closes on
    assert results["stop at full"].close_displacement[0] != results["full"].close_displacement[0]
    got = results["guarded"]
    assert abs(got.grip_force[0] - got.grip_force_target[0]) < 0.5 * got.grip_force_target[0]


def test_a_yielding_hold_keeps_the_damping_and_drops_the_stiffness_on_a_copy(hammer_known_good):
    from sim.controls import yielding_hold

    scene = load_scene("hammer")
    before = scene.model.actuator_gainprm.copy()
    model = yielding_hold(scene, scene.model)
    assert (model.actuator_gainprm[scene.hold_act, 1] == 0).all()
    np.testing.assert_array_equal(model.actuator_gainprm[scene.hold_act, 2], before[scene.hold_act, 2])
    others = np.setdiff1d(np.arange(scene.model.nu), scene.hold_act)
    np.testing.assert_array_equal(model.actuator_gainprm[others], before[others])
    np.testing.assert_array_equal(scene.model.actuator_gainprm, before)  # the scene's model is not changed

    # and the grip, release and settle run on it (only there: the close is bitwise the same)
    from sim.grasp_protocol import DEFAULT_PROTOCOL

    fixture = hammer_known_good("precision")[0]
    p, q = np.array([fixture["obj_p_hand"]]), np.array([fixture["obj_q_hand"]])
    spring = DEFAULT_PROTOCOL  # the guarded close against a hold of 1000 N/m
    moved = {hold: sim.evaluate_postures("hammer", p, q, synergy=fixture["synergy"], n_threads=1,
                                         grasp_protocol=dataclasses.replace(spring, grip_hold=hold))
             for hold in ("spring", "damper")}
    assert moved["damper"].close_displacement[0] == moved["spring"].close_displacement[0]  # the close is the same
    assert moved["damper"].settle_displacement[0] != moved["spring"].settle_displacement[0]


def test_the_release_reference_judges_motion_from_the_pose_at_the_start_of_the_release(hammer_known_good):
    """``reference="release"``: the release and settle's motion is measured from the object's pose
    in the hand after the grip (a step-by-step record reproduces it); the placement reference
    measures the same steps from the placed pose."""
    from sim.grasp_protocol import DEFAULT_PROTOCOL
    from sim.kinematics import motion_from

    fixture = hammer_known_good("precision")[0]
    p, q = np.array([fixture["obj_p_hand"]]), np.array([fixture["obj_q_hand"]])
    dt = DEFAULT_PROTOCOL.step_on(load_scene("hammer").model.opt.timestep)
    results = {}
    for reference in ("placement", "release"):  # a sample at every step
        grasp_protocol = dataclasses.replace(DEFAULT_PROTOCOL, reference=reference, record_rate=1.0 / dt)
        results[reference] = sim.evaluate_postures("hammer", p, q, synergy=fixture["synergy"], record=True,
                                                   grasp_protocol=grasp_protocol, n_threads=1)
    rec = results["release"].records[0]
    steps = PhaseSteps.of(DEFAULT_PROTOCOL, dt)
    phase = np.asarray(rec.phase)
    pose = np.concatenate([rec.hand_p_obj, rec.hand_q_obj], axis=1)
    start = np.flatnonzero(phase == "grip")[-1]
    assert rec.time[start] == pytest.approx((steps.close + steps.grip) * dt)
    after = np.isin(phase, ("release", "settle"))
    for reference, origin in (("release", pose[start]), ("placement", pose[0])):
        moved, turned = motion_from(load_scene("hammer"), origin, pose[after])
        assert results[reference].settle_displacement[0] == pytest.approx(moved.max(), rel=1e-9)
        assert results[reference].settle_rotation[0] == pytest.approx(turned.max(), rel=1e-9)
    assert results["release"].settle_displacement[0] != results["placement"].settle_displacement[0]


def test_as_auto_takes_results_read_back_from_json(hammer_known_good):
    """The protocol in the results' meta is rebuilt after a JSON round trip (its step divisors
    come back as lists), so results read from a file can be completed as "auto"."""
    fixture = hammer_known_good("precision")[:1] + hammer_known_good("power")[:1]
    p, q = np.array([x["obj_p_hand"] for x in fixture]), np.array([x["obj_q_hand"] for x in fixture])
    res = sim.evaluate_postures("hammer", p, q, synergy="power", seed=3, n_threads=1)
    back = GraspResults.from_dict(json.loads(res.to_json()))
    assert (back.closed_with != [sim.auto_synergy(c) for c in back.palm_clearance]).any()  # something to re-run
    _assert_same_results(grasp_test.as_auto(back, p, q, n_threads=1), grasp_test.as_auto(res, p, q, n_threads=1))
