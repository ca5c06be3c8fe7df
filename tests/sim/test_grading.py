"""The grasp test's judgement pinned, so that it judges the grasp that was placed: the protocol
value, the thresholds at their edges, the push as really applied, penetration and the approach
mode, contact classes, the recorded motion.

``scripts/mutation_check.py`` weakens each threshold, the push and the contact rule in turn
and checks that this file fails for each.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import sim.grasp_protocol as gp
import sim.grasp_test as gt
from sim.contacts import contact_class
from sim.controls import closing_targets, push_control
from sim.grading import grade
from sim.grasp_protocol import (
    DEFAULT_PROTOCOL,
    FORMER_PROTOCOL,
    REFERENCE_PROTOCOL,
    MAX_DISPLACEMENT,
    MAX_ROTATION,
    PENETRATION_LIMIT,
    PUSH_DIRECTIONS,
    GraspProtocol,
    PhaseSteps,
)
from sim.grasp_test import evaluate_postures
from sim.kinematics import hand_pose_of_object, motion_from
from sim.placement import placement_report
from sim.scene import load_scene

FIXTURES = Path(__file__).parent / "fixtures" / "known_good"


@pytest.fixture(scope="module")
def hammer(hammer_known_good):
    """A pinch and a wrap of the hammer known good under the reference protocol (the first of each
    type in the fixtures)."""
    data = [hammer_known_good(grasp_type)[0] for grasp_type in ("precision", "power")]
    p = np.array([x["obj_p_hand"] for x in data], dtype=float)
    q = np.array([x["obj_q_hand"] for x in data], dtype=float)
    return p, q / np.linalg.norm(q, axis=1, keepdims=True), [x["synergy"] for x in data]


def test_thresholds_are_the_spec_values():
    assert (PENETRATION_LIMIT, MAX_DISPLACEMENT) == (0.002, 0.02)
    assert MAX_ROTATION == pytest.approx(np.deg2rad(15.0), abs=1e-15)
    assert gp.PUSH_LOAD == 1.0 and gp.MIN_CONTACT_BODIES == 2
    # the test of issue 20 (docs/spec.md section 7): a person's relaxed hold, the guarded close, the
    # followed grip, the converged step; the former test keeps its own
    d = DEFAULT_PROTOCOL
    assert (d.hold_stiffness, d.hold_damping, d.hold_turn_stiffness, d.hold_turn_damping) == (1000.0, 10.0, None, None)
    assert (d.close_strength, d.touch_response, d.grip_control, d.grip_check_time, d.timestep) == (
        0.05, "stop", "follow", 0.005, 0.001)
    f = FORMER_PROTOCOL
    assert (f.close_strength, f.touch_response, f.grip_control, f.timestep, f.hold_stiffness) == (
        1.0, "yield", "set", None, None)
    for proto in (FORMER_PROTOCOL, REFERENCE_PROTOCOL, DEFAULT_PROTOCOL):
        assert proto.max_displacement == MAX_DISPLACEMENT and proto.max_rotation == MAX_ROTATION
        assert proto.penetration_limit == PENETRATION_LIMIT and proto.push_load == gp.PUSH_LOAD
        assert proto.push_time == 1.0
    assert DEFAULT_PROTOCOL.reference == "placement" and DEFAULT_PROTOCOL.release == "ramp"
    assert gp.PROTOCOLS["reference"] is REFERENCE_PROTOCOL and gp.get_protocol("former") is FORMER_PROTOCOL
    assert gp.get_protocol("default") is DEFAULT_PROTOCOL
    with pytest.raises(ValueError, match="protocol must be a sim.GraspProtocol or one of"):
        gp.get_protocol("fast")


@pytest.mark.parametrize(
    "field, value",
    [("close_time", 0.0), ("settle_time", 0.0), ("max_displacement", -0.01), ("push_load", float("nan")),
     ("friction_scale", 0.0), ("min_contact_bodies", 0), ("release", "fade"), ("reference", "end"),
     ("approach", 1), ("grip_margin", "3"), ("record_rate", float("inf")), ("timestep", 0.0),
     ("segment_time", -0.1), ("stop_failed", 1), ("contact_timeconst", 0.0), ("contact_dampratio", -1.0),
     ("impratio", float("nan")), ("noslip_iterations", -1), ("noslip_iterations", 2.0), ("hold_damping", 0.0),
     ("hold_turn_damping", -0.01), ("hold_stiffness", 0.0)],
)  # fmt: skip
def test_bad_protocol_values_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        GraspProtocol(**{field: value})
    with pytest.raises(ValueError, match="release_time"):
        GraspProtocol(release="ramp", release_time=0.0)


def test_the_time_step_and_the_segments_are_the_protocols(hammer):
    p, q, synergy = hammer
    res = evaluate_postures("hammer", p[:1], q[:1], synergy=synergy[:1],
                            grasp_protocol=dataclasses.replace(REFERENCE_PROTOCOL, timestep=0.004, segment_time=0.1))
    assert res.meta["timestep"] == 0.004
    steps = res.meta["steps"]
    assert (steps["close"], steps["push"], steps["segment"]) == (200, 250, 25)
    assert _steps_of(REFERENCE_PROTOCOL)["segment"] == _steps_of(REFERENCE_PROTOCOL)["push"] == 1000


def test_the_contact_model_and_the_hold_are_the_protocols():
    from sim.grasp_test import protocol_scene
    from sim.scene import hold_gains

    scene = load_scene("spoon")
    assert protocol_scene(scene, FORMER_PROTOCOL) is scene  # the scene's own step and hold
    default = protocol_scene(scene, DEFAULT_PROTOCOL).model
    assert default.opt.timestep == 0.001 and scene.model.opt.timestep == 0.002
    bottle = load_scene("spray_bottle")  # the object with a step divisor
    assert protocol_scene(bottle, DEFAULT_PROTOCOL).model.opt.timestep == 0.00025
    assert protocol_scene(bottle, FORMER_PROTOCOL) is bottle
    # a person's relaxed hold, 1000 N/m and 10 N s/m, over the object's extent
    np.testing.assert_array_equal(default.actuator_gainprm[scene.hold_act, :3],
                                  hold_gains(scene.hold_inertia, 1000.0, damping=10.0))
    changed = dataclasses.replace(DEFAULT_PROTOCOL, contact_timeconst=0.01, contact_dampratio=0.8, impratio=3.0,
                                  noslip_iterations=2, hold_stiffness=500.0, hold_turn_stiffness=1.0,
                                  hold_damping=10.0, hold_turn_damping=0.02)
    model = protocol_scene(scene, changed).model
    assert model is not scene.model and scene.model.opt.impratio == 10.0  # the cached scene is untouched
    np.testing.assert_array_equal(model.geom_solref, np.tile([0.01, 0.8], (model.ngeom, 1)))
    assert (model.opt.impratio, model.opt.noslip_iterations) == (3.0, 2)
    gains = model.actuator_gainprm[scene.hold_act, :3]
    np.testing.assert_array_equal(gains[:, 1], [-500.0] * 3 + [-1.0] * 3)
    np.testing.assert_array_equal(gains[:, 2], [-10.0] * 3 + [-0.02] * 3)
    # the scene's own hold: 40 Hz for the object's mass and inertia, critically damped
    default = hold_gains(scene.hold_inertia)
    omega = 2 * np.pi * 40.0
    np.testing.assert_allclose(-default[:, 1], scene.hold_inertia * omega**2, rtol=1e-12)
    np.testing.assert_allclose(-default[:, 2], 2 * scene.hold_inertia * omega, rtol=1e-12)
    np.testing.assert_array_equal(scene.model.actuator_gainprm[scene.hold_act, :3], default)
    # springs alone: dampers critical for them
    soft = hold_gains(scene.hold_inertia, 500.0, 1.0)
    np.testing.assert_allclose(-soft[:, 2], 2 * np.sqrt(np.repeat([500.0, 1.0], 3) * scene.hold_inertia), rtol=1e-12)
    # a grip over the object's extent: its turning held by the stiffness (damping) times the squared
    # radius of gyration about each axis
    gyration = scene.hold_inertia[3:] / scene.hold_inertia[:3]
    extent = hold_gains(scene.hold_inertia, 500.0, damping=10.0)
    np.testing.assert_allclose(-extent[:, 1], np.concatenate([[500.0] * 3, 500.0 * gyration]), rtol=1e-12)
    np.testing.assert_allclose(-extent[:, 2], np.concatenate([[10.0] * 3, 10.0 * gyration]), rtol=1e-12)
    assert gyration.max() < 0.1**2  # the spoon's radii of gyration are centimetres
    with pytest.raises(ValueError, match="hold_turn_stiffness needs a hold_stiffness"):
        GraspProtocol(hold_stiffness=None, hold_turn_stiffness=1.0)


def _steps_of(protocol: GraspProtocol) -> dict:
    return dataclasses.asdict(PhaseSteps.of(protocol, protocol.step_on(load_scene("hammer").model.opt.timestep)))


def test_bad_protocol_synergy_and_record_arguments(hammer):
    p, q, _ = hammer
    with pytest.raises(ValueError, match="synergy: must be a closing strategy name.*None"):
        evaluate_postures("hammer", p, q, synergy=None)
    with pytest.raises(ValueError, match="protocol must be a sim.GraspProtocol"):
        evaluate_postures("hammer", p, q, grasp_protocol={"push_load": 2})
    with pytest.raises(ValueError, match="record must be a bool"):
        evaluate_postures("hammer", p, q, record="yes")


def test_grading_at_the_edges_of_every_limit():
    """Inclusive limits: just under (or at) passes, just over fails, for each measure."""
    still = np.zeros((6, 2))
    for proto in (FORMER_PROTOCOL, DEFAULT_PROTOCOL):
        assert grade((0.0, 0.0), still, [2] * 6, proto) == "ok"
        for col, limit in ((0, MAX_DISPLACEMENT), (1, MAX_ROTATION)):
            for d in range(6):  # every push counts
                motion = still.copy()
                motion[d, col] = limit * (1 - 1e-3)
                assert grade((0.0, 0.0), motion, [2] * 6, proto) == "ok"
                motion[d, col] = limit * (1 + 1e-3)
                assert grade((0.0, 0.0), motion, [2] * 6, proto) == "slip"
        assert grade((0.0, 0.0), still, [2, 2, 2, 1, 2, 2], proto) == "lost_contact"
    # the release/settle counts only when judged from placement
    settle = (MAX_DISPLACEMENT * 1.001, 0.0)
    assert grade(settle, still, [2] * 6, DEFAULT_PROTOCOL) == "slip"
    assert grade(settle, still, [2] * 6, FORMER_PROTOCOL) == "ok"
    settle = (0.0, MAX_ROTATION * 1.001)
    assert grade(settle, still, [2] * 6, DEFAULT_PROTOCOL) == "slip"


def test_motion_measures_the_centre_of_mass_and_the_angle_from_w():
    scene = load_scene("hammer")
    model = scene.model
    qpos = np.tile(model.qpos0, (3, 1))
    a, o = scene.hand_qpos_adr, scene.obj_qpos_adr
    hand_q = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_quat(scalar_first=True)
    qpos[:, a : a + 3] = [0.05, -0.02, 0.3]
    qpos[:, a + 3 : a + 7] = hand_q
    qpos[:, o + 3 : o + 7] = (1, 0, 0, 0)
    shift = np.array([0.3, -0.4, 1.2]) / np.linalg.norm([0.3, -0.4, 1.2])
    qpos[1, o : o + 3] = 0.0199 * shift  # translation: the COM moves with the origin
    turn = Rotation.from_rotvec(np.deg2rad(15.1) * np.array([0.0, 1.0, 0.0]))
    com = scene.obj_com
    qpos[2, o : o + 3] = com - turn.apply(com)  # turn about the COM: the COM stays put
    qpos[2, o + 3 : o + 7] = turn.as_quat(scalar_first=True)
    pose = hand_pose_of_object(scene, qpos)
    disp, ang = motion_from(scene, pose[0], pose)
    np.testing.assert_allclose(disp, [0.0, 0.0199, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.degrees(ang), [0.0, 0.0, 15.1], atol=1e-9)
    _, ang_neg = motion_from(scene, pose[0], pose * np.r_[1, 1, 1, -1, -1, -1, -1])  # -q
    np.testing.assert_allclose(ang_neg, ang, atol=1e-12)


def test_the_raw_quaternion_products_are_scipys_to_rounding_and_pass_nan():
    """The kinematics' Hamilton product and rotation (``graspaff.rotations``) are the rotation
    of ``quat_multiply`` / SciPy to rounding, and a diverged state's NaN passes through them (to
    be graded ``unstable``) where SciPy refuses it."""
    from graspaff.rotations import hamilton_product, quat_multiply, quat_rotate

    a, b = Rotation.random(64, rng=1), Rotation.random(64, rng=2)
    qa, qb = a.as_quat(scalar_first=True), b.as_quat(scalar_first=True)
    np.testing.assert_allclose(hamilton_product(qa, qb), quat_multiply(qa, qb), atol=1e-15)
    v = np.random.default_rng(3).normal(size=(64, 3))
    np.testing.assert_allclose(quat_rotate(qa, v), a.apply(v), atol=1e-14)
    qa[0] = np.nan
    assert np.isnan(hamilton_product(qa, qb)[0]).all() and np.isfinite(hamilton_product(qa, qb)[1:]).all()
    assert np.isnan(quat_rotate(qa, v)[0]).all()
    with pytest.raises(ValueError):
        quat_multiply(qa, qb)


def test_push_is_the_weight_at_the_com_along_six_directions_for_the_push_time():
    for name in ("hammer", "spoon"):
        scene = load_scene(name)
        model = scene.model
        data = mujoco.MjData(model)
        targets = closing_targets(scene, "power")
        for load in (1.0, 2.5):
            control = push_control(scene, targets, np.zeros(3), np.array([1.0, 0, 0, 0]), load)
            assert control.shape[0] == 6
            forces = []
            for row in control:
                mujoco.mj_resetData(model, data)
                data.mocap_pos[0] = [0.0, 0.0, 1.0]  # hand away: only the push acts on the object
                data.qpos[scene.hand_qpos_adr : scene.hand_qpos_adr + 3] = [0.0, 0.0, 1.0]
                data.ctrl[:] = row[: model.nu]
                mujoco.mj_forward(model, data)
                f = data.qfrc_actuator[scene.obj_dof_adr : scene.obj_dof_adr + 3].copy()
                forces.append(f)
                # through the centre of mass: the object accelerates without turning
                alpha = data.qacc[scene.obj_dof_adr + 3 : scene.obj_dof_adr + 6]
                np.testing.assert_allclose(alpha, 0.0, atol=1e-9)
            np.testing.assert_allclose(np.array(forces), load * scene.obj_mass * 9.81 * PUSH_DIRECTIONS, rtol=1e-12)
    assert sorted(map(tuple, PUSH_DIRECTIONS)) == sorted(
        [(s * (i == 0), s * (i == 1), s * (i == 2)) for i in range(3) for s in (1.0, -1.0)]
    )
    steps = PhaseSteps.of(FORMER_PROTOCOL, load_scene("hammer").model.opt.timestep)
    assert steps.push * 0.002 == pytest.approx(1.0)


def _depth_shift(scene, p, q, depth):
    """Shift along the hand's +z that makes the placement penetrate ``depth`` (bisection)."""
    data = mujoco.MjData(scene.model)
    z = Rotation.from_quat(q, scalar_first=True).apply([0.0, 0.0, 1.0])
    lo, hi = 0.0, 0.02
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if placement_report(scene, data, p + mid * z, q)[0] < depth:
            lo = mid
        else:
            hi = mid
    return p + 0.5 * (lo + hi) * z


def test_penetration_limit_edges_and_the_approach_mode(hammer):
    p, q, syn = hammer
    scene = load_scene("hammer")
    power = 1
    under = _depth_shift(scene, p[power], q[power], 0.999 * PENETRATION_LIMIT)
    over = _depth_shift(scene, p[power], q[power], 1.001 * PENETRATION_LIMIT)
    deep = p[power] + 0.03 * Rotation.from_quat(q[power], scalar_first=True).apply([0, 0, 1])
    pp = np.stack([under, over, deep])
    qq = np.repeat(q[power : power + 1], 3, axis=0)
    res = evaluate_postures("hammer", pp, qq, synergy="power", n_threads=2)
    assert res.penetration[0] < PENETRATION_LIMIT < res.penetration[1]
    assert res.reason[0] != "penetration" and list(res.reason[1:]) == ["penetration"] * 2
    s = res.summary()
    assert s["reasons"]["penetration"] == 2 and s["n_tested"] == 1
    assert s["holding_fraction"] == int(res.success[0])
    # approach mode: the deep ones are backed off along -z until clear, then closed
    app = evaluate_postures(
        "hammer", pp, qq, synergy="power", n_threads=2, grasp_protocol=GraspProtocol(approach=True)
    )
    assert app.approach_offset[0] == 0.0 and app.reason[0] == res.reason[0]
    assert 0.002 < app.approach_offset[1] <= 0.003 and 0.028 <= app.approach_offset[2] <= 0.03
    assert "penetration" not in set(app.reason)
    assert app.summary()["n_approached"] == 2
    np.testing.assert_array_equal(app.penetration, res.penetration)  # as placed


def test_contact_classes():
    assert contact_class({"thumb_distal", "index_distal"}) == "pinch"
    assert contact_class({"thumb_proximal", "middle_distal", "middle_middle"}) == "pinch"
    assert contact_class({"thumb_distal", "index_distal", "palm"}) == "wrap"
    assert contact_class({"thumb_distal", "index_middle"}) == "other"  # no fingertip
    assert contact_class({"index_distal", "middle_distal", "palm"}) == "other"  # no thumb
    assert contact_class({"thumb_metacarpal", "thumb_distal", "index_distal"}) == "wrap"  # thenar
    assert contact_class({"palm", "thumb_proximal"}) == "other"  # no finger
    assert contact_class(()) == "other"
    with pytest.raises(ValueError, match="contact_set.*wrist"):
        contact_class({"wrist"})


def test_contact_sets_and_classes_of_the_hammer_fixtures(hammer):
    """The power fixture wraps (palm, fingers, thumb); the pinch fixture stays a pinch under
    the placement protocol, at under a third of the full squeeze's force."""
    p, q, syn = hammer
    res = evaluate_postures("hammer", p, q, synergy=syn, n_threads=2, grasp_protocol=FORMER_PROTOCOL)
    assert res.contact_class[1] == "wrap"
    assert {"palm", "thumb_proximal"} <= set(res.contact_set[1])
    assert len(res.contact_set[1]) == res.n_contact_bodies[1]
    placed = evaluate_postures("hammer", p[:1], q[:1], synergy=syn[:1], grasp_protocol=DEFAULT_PROTOCOL)
    assert placed.contact_class[0] == "pinch"
    assert "palm" not in placed.contact_set[0]
    assert placed.grip_force[0] < res.grip_force[0] / 3


def test_record_starts_at_placement_and_follows_every_phase(hammer):
    p, q, syn = hammer
    scene = load_scene("hammer")
    for proto in (FORMER_PROTOCOL, DEFAULT_PROTOCOL):
        res = evaluate_postures("hammer", p, q, synergy=syn, n_threads=2, grasp_protocol=proto, record=True)
        steps = PhaseSteps.of(proto, 0.002)
        for i, rec in enumerate(res.records):
            assert rec.time[0] == 0.0 and rec.phase[0] == "close"
            inv = Rotation.from_quat(q[i], scalar_first=True).inv()
            np.testing.assert_allclose(rec.hand_p_obj[0], inv.apply(-p[i]), atol=1e-12)
            order = [ph for k, ph in enumerate(rec.phase) if k == 0 or ph != rec.phase[k - 1]]
            expected = [ph for ph in gp.PHASES if not (ph == "grip" and steps.grip == 0)
                        and not (ph == "release" and steps.release == 0)]  # fmt: skip
            assert order == expected
            t_settle = (steps.close + steps.grip + steps.release + steps.settle) * 0.002
            for d, ph in enumerate(gp.PUSH_PHASES):
                t = rec.time[rec.phase == ph]
                # >= 50 Hz through the push, to its end (1 s, or where the default ended it at rest)
                ran = int(round(res.push_time[i, d] / 0.002))
                assert t.size == ran // steps.stride and (proto.stop_at_rest or ran == steps.push)
                np.testing.assert_allclose(np.diff(t), 0.02)
                assert t[0] == pytest.approx(t_settle + 0.02) and t[-1] == pytest.approx(t_settle + 0.02 * t.size)
            pre = rec.time[~np.isin(rec.phase, gp.PUSH_PHASES)]
            assert np.diff(pre).max() <= 0.02 + 1e-12 and pre[-1] == pytest.approx(t_settle)
            # the verdict's motion, recomputed from the record (sampled: never above the exact)
            pose = np.concatenate([rec.hand_p_obj, rec.hand_q_obj], axis=1)
            judged = (rec.time > (steps.close + steps.grip) * 0.002) & np.isin(rec.phase, gp.PUSH_PHASES)
            if proto.reference == "placement":
                disp, ang = motion_from(scene, pose[0], pose[judged])
                assert disp.max() <= res.displacement[i] + 1e-12
                assert disp.max() > 0.5 * res.displacement[i]
        back = type(res).from_dict(json.loads(res.to_json()))
        np.testing.assert_array_equal(back.records[0].hand_q_obj, res.records[0].hand_q_obj)
        assert list(back.records[1].phase) == list(res.records[1].phase)


def test_default_records_nothing_and_results_keep_the_protocol(hammer):
    p, q, syn = hammer
    res = evaluate_postures("hammer", p[1:], q[1:], synergy=syn[1:], n_threads=1)
    assert res.records is None
    assert res.meta["protocol"] == dataclasses.asdict(DEFAULT_PROTOCOL)
    assert np.isfinite(res.grip_force_target).all()  # a human-range grip, set per trial


def test_grip_target_is_the_push_through_friction_and_its_lever_with_a_margin():
    proto = GraspProtocol(grip_load=2.0, push_load=5.0)  # set for the expected load only
    weight = 0.6 * 9.81
    assert proto.grip_force_target(0.6, 1.0) == pytest.approx(gp.GRIP_MARGIN * 2 * weight + gp.GRIP_FLOOR)
    assert proto.grip_force_target(0.6, 0.5, lever_ratio=3.0) == pytest.approx(
        gp.GRIP_MARGIN * 2 * weight / 0.5 * 4 + gp.GRIP_FLOOR
    )
    assert DEFAULT_PROTOCOL.grip_force_target(0.045, 1.0) == pytest.approx(1.5 * 0.045 * 9.81 + 5.0)


def test_fixtures_slip_under_loads_their_grip_was_not_set_for(hammer):
    """Real slips, by the pushes (the release and settle alone stay within the limits): the
    former test's wrap under 20 m g with the full squeeze; the pinch under 2 m g with a human-range grip."""
    p, q, syn = hammer
    wrap = next(x for x in json.loads((FIXTURES / "hammer.json").read_text())["postures"]
                if x["grasp_type"] == "power" and not x.get("family"))  # the former test's hand-placed wrap
    full = evaluate_postures("hammer", np.array([wrap["obj_p_hand"]]), np.array([wrap["obj_q_hand"]]),
                             synergy=wrap["synergy"], grasp_protocol=dataclasses.replace(FORMER_PROTOCOL, push_load=20.0))
    assert full.reason[0] == "slip" and full.push_displacement[0].max() > MAX_DISPLACEMENT
    assert full.settle_displacement[0] < MAX_DISPLACEMENT
    # a person's grip that follows the load: the pinch turns beyond the limit in a push of 2 m g, the
    # wrap holds (up to 5 m g, measured)
    human = evaluate_postures(
        "hammer", p, q, synergy=syn, n_threads=2, grasp_protocol=dataclasses.replace(DEFAULT_PROTOCOL, push_load=2.0)
    )
    assert list(human.reason) == ["slip", "ok"]
    assert human.push_rotation[0].max() > MAX_ROTATION
    assert (human.settle_displacement < MAX_DISPLACEMENT).all() and (human.settle_rotation < MAX_ROTATION).all()
    # the grip after the settle is set for the load expected (m g), whatever the push
    np.testing.assert_allclose(human.grip_force_target, evaluate_postures(
        "hammer", p, q, synergy=syn, n_threads=2, grasp_protocol=DEFAULT_PROTOCOL).grip_force_target)  # fmt: skip


def test_a_human_range_pinch_slips_at_low_friction(hammer):
    """The pinch fixture holds under the placement protocol (test_known_good); with every
    friction at 0.3 of its value (the grip still set for the documented friction) it slips,
    while the wrap still holds."""
    p, q, syn = hammer
    res = evaluate_postures(
        "hammer", p, q, synergy=syn, n_threads=2,
        grasp_protocol=dataclasses.replace(DEFAULT_PROTOCOL, friction_scale=0.3),
    )
    assert list(res.reason) == ["slip", "ok"]


def test_placement_protocol_results_do_not_depend_on_threads_chunking_or_order(hammer):
    """The grip's model per trial and the forces read between rollouts (controls and warm start
    set with the state) keep the placement protocol bitwise reproducible too."""
    p, q, syn = hammer
    far = p[:1] - 0.15 * Rotation.from_quat(q[:1], scalar_first=True).as_matrix()[:, :, 2]
    pp, qq, ss = np.concatenate([p, far, p[1:]]), np.concatenate([q, q[:1], q[1:]]), syn + ["power", "auto"]
    scene = load_scene("hammer")
    runs = [
        gt.run_trials(scene, pp, qq, np.array(ss), n_threads=1, grasp_protocol=DEFAULT_PROTOCOL),
        gt.run_trials(scene, pp, qq, np.array(ss), n_threads=2, chunk_postures=1, grasp_protocol=DEFAULT_PROTOCOL),
        gt.run_trials(scene, pp, qq, np.array(ss), n_threads=2, seed=5, grasp_protocol=DEFAULT_PROTOCOL),
    ]
    for other in runs[1:]:
        for field in ("reason", "displacement", "rotation", "settle_displacement", "push_rotation",
                      "grip_force", "contact_class", "n_contact_bodies"):  # fmt: skip
            np.testing.assert_array_equal(getattr(runs[0], field), getattr(other, field))
    assert runs[0].reason[2] == "no_contact"
    target = runs[0].grip_force_target[0]
    assert np.nanmax(runs[0].grip_force) <= 10 * 0.6 * 9.81 + 10  # the human-range ceiling
    assert abs(runs[0].grip_force[0] - target) < 0.25 * target  # the pinch squeezes as set


def test_auto_does_not_pull_a_placed_pinch_into_the_palm_with_a_human_grip():
    """Teacher precision postures of the hammer closed with "auto" under the human-range grip
    stay off the palm and close as pinches (the former full squeeze pulled the former
    teacher's pinches onto the palm, 12 of 12)."""
    from sim.teacher import demonstrate

    d = demonstrate("hammer", n_per_type=200, noise=False, seed=3)
    pick = np.random.default_rng(2).choice(np.flatnonzero(d.labels == d.grasp_names.index("precision")), 4, replace=False)
    p, q = d.obj_p_hand[pick], d.obj_q_hand[pick]
    human = evaluate_postures("hammer", p, q, synergy="auto", n_threads=2)
    assert list(human.closed_with) == ["precision"] * 4
    assert not any("palm" in s for s in human.contact_set)
    assert (human.contact_class == "pinch").sum() >= 3


def test_concatenated_results_equal_one_call(hammer):
    """``GraspResults.concatenate`` (chunked evaluation in the experiments) keeps every field."""
    p, q, syn = hammer
    whole = evaluate_postures("hammer", p, q, synergy=syn, n_threads=2, grasp_protocol=DEFAULT_PROTOCOL, record=True)
    parts = [
        evaluate_postures("hammer", p[i : i + 1], q[i : i + 1], synergy=syn[i : i + 1], grasp_protocol=DEFAULT_PROTOCOL,
                          record=True)
        for i in range(2)
    ]  # fmt: skip
    joined = type(whole).concatenate(parts)
    for f in dataclasses.fields(whole):
        if f.name in ("meta", "records", "contact_set"):
            continue
        np.testing.assert_array_equal(getattr(joined, f.name), getattr(whole, f.name), err_msg=f.name)
    assert joined.contact_set == whole.contact_set
    for a, b in zip(joined.records, whole.records):
        np.testing.assert_array_equal(a.hand_q_obj, b.hand_q_obj)
