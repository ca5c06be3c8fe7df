"""The Shadow Hand from the gymnasium-robotics wheel: its composition, its frame transform, its physics."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

import sim
from graspaff.exceptions import InputError
from graspaff.rotations import quat_rotate
from sim import shadow_hand
from sim.controls import closing_targets
from sim.grasp_protocol import DEFAULT_PROTOCOL

PRE = "shadow_hand/"


@pytest.fixture(scope="module")
def scene():
    return sim.load_scene("hammer", hand="shadow")


def _at_rest(scene):
    data = mujoco.MjData(scene.model)
    mujoco.mj_kinematics(scene.model, data)
    return data


def test_the_model_is_read_from_the_installed_wheel_with_its_licence():
    folder = shadow_hand.package_folder()
    assert (folder / shadow_hand.MODEL_FOLDER / "robot.xml").is_file()
    licence = (folder / "envs" / "assets" / "LICENSE.md").read_text()
    assert "ShadowHand" in licence and "Apache License" in licence
    text, meshes = shadow_hand.shadow_hand_xml()
    assert set(meshes) == {"palm.stl", "knuckle.stl", "F3.stl", "F2.stl", "F1.stl", "lfmetacarpal.stl",
                           "TH3_z.stl", "TH2_z.stl", "TH1_z.stl"}
    for name, data in meshes.items():
        assert data == (folder / shadow_hand.MESH_FOLDER / name).read_bytes()
    assert "robot0:" not in text and "forearm" not in text and "WRJ" not in text


def test_a_missing_wheel_is_refused_by_name(monkeypatch):
    monkeypatch.setattr(shadow_hand.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(InputError, match="needs the gymnasium-robotics package"):
        shadow_hand.package_folder()


def test_the_transform_is_a_rotation_that_puts_the_palm_body_where_the_constants_say(scene):
    assert np.allclose(shadow_hand.HAND_R_PALM @ shadow_hand.HAND_R_PALM.T, np.eye(3))
    assert np.linalg.det(shadow_hand.HAND_R_PALM) == pytest.approx(1.0)
    data = _at_rest(scene)
    palm = scene.model.body(PRE + "palm").id
    # at qpos0 the hand frame is the world frame (the contract's check), so the palm's world pose
    # is its pose in the hand frame
    assert np.allclose(data.xpos[palm], shadow_hand.HAND_P_PALM, atol=1e-12)
    assert np.allclose(data.xmat[palm].reshape(3, 3), shadow_hand.HAND_R_PALM, atol=1e-12)
    # the hand frame's origin, mapped back into the palm body, is the documented point
    assert np.allclose(shadow_hand.HAND_R_PALM.T @ (0 - shadow_hand.HAND_P_PALM), shadow_hand.PALM_P_HAND)


def test_the_hand_frame_matches_the_projects_anatomy(scene):
    """Origin on the palmar face at the wrist end, +z out of the palm, +x toward the fingers, the
    thumb on -y and the little finger on +y (a right hand, as the human-like one)."""
    model, data = scene.model, _at_rest(scene)
    palm = model.geom(PRE + "C_palm0").id
    assert np.allclose(data.geom_xmat[palm].reshape(3, 3), np.eye(3), atol=1e-12)
    top = data.geom_xpos[palm][2] + model.geom_size[palm][2]
    wrist_end = data.geom_xpos[palm][0] - model.geom_size[palm][0]
    assert top == pytest.approx(0.0, abs=1e-12) and wrist_end == pytest.approx(0.0, abs=1e-12)

    def body(name):
        return data.xpos[model.body(PRE + name).id]

    knuckles = [body(f"{f}knuckle") for f in ("ff", "mf", "rf", "lf")]
    assert all(k[0] > 0.09 for k in knuckles)                 # fingers root beyond the palm, along +x
    ys = [k[1] for k in knuckles]
    assert ys == sorted(ys) and ys[0] < 0 < ys[-1]            # index on -y ... little on +y
    assert body("thbase")[1] < 0                              # the thumb on -y, as the human hand's
    for tip in ("fftip", "mftip", "rftip", "lftip"):
        site = data.site_xpos[model.site(PRE + "S_" + tip).id]
        assert site[0] > 0.19 and site[2] < 0                 # open fingers lie along +x, below the palm's face
    human = sim.load_scene("hammer")
    hdata = _at_rest(human)
    assert hdata.site_xpos[human.model.site("hand/middle_tip").id][0] < site[0]  # the robot is the longer hand


def test_closing_in_free_space_puts_the_pads_where_the_human_hands_go():
    """The physics of the close (servos, damping, the distal joints' tendons), not the kinematics
    the synergies were retargeted with, ends the pads near the human-like hand's: within 3 cm on
    average (the search that tuned them from the retargeted start moved some fingers further)."""

    def closed(hand: str, synergy: str) -> dict[str, np.ndarray]:
        scene = sim.load_scene("hammer", hand=hand)
        model, data = scene.model, mujoco.MjData(scene.model)
        far = np.array([0.0, 0.0, 1.0])
        data.qpos[scene.hand_qpos_adr : scene.hand_qpos_adr + 3] = far
        data.mocap_pos[0] = far
        data.ctrl[scene.hand_act] = closing_targets(scene, synergy)
        for _ in range(400):
            mujoco.mj_step(model, data)
        prefix = model.body(int(scene.hand_body_ids[0])).name
        hand = scene.hand
        tips = [segments[-1] for _, segments in hand.fingers] + [hand.thumb_parts[-1]]
        return {k: data.xpos[model.body(prefix + t).id] - far for k, t in enumerate(tips)}

    for synergy in ("precision", "power"):
        human, robot = closed("human", synergy), closed("shadow", synergy)
        gaps = [np.linalg.norm(robot[k] - human[k]) for k in human]
        assert np.mean(gaps) < 0.03 and max(gaps) < 0.07, (synergy, np.round(gaps, 3))
        assert all(robot[k][2] > 0.0 for k in robot)        # every pad out of the palm


def test_a_posture_places_the_same_hand_frame_in_both_hands():
    p, q = np.array([[0.02, -0.01, 0.05]]), np.array([[0.9, 0.1, -0.3, 0.2]])
    q /= np.linalg.norm(q)
    frames = []
    for hand, site in (("human", "hand/hand_frame"), ("shadow", PRE + "hand_frame")):
        scene = sim.load_scene("hammer", hand=hand)
        data = mujoco.MjData(scene.model)
        a = scene.hand_qpos_adr
        data.qpos[a : a + 3], data.qpos[a + 3 : a + 7] = p[0], q[0]
        mujoco.mj_kinematics(scene.model, data)
        frames.append((data.site_xpos[scene.model.site(site).id].copy(),
                       data.site_xmat[scene.model.site(site).id].reshape(3, 3).copy()))
    assert np.allclose(frames[0][0], frames[1][0]) and np.allclose(frames[0][1], frames[1][1])
    assert np.allclose(frames[1][1][:, 2], quat_rotate(q[0], np.array([0.0, 0.0, 1.0])))


def test_the_marker_boxes_do_not_collide_and_the_wrist_servos_are_gone(scene):
    model = scene.model
    for name in shadow_hand._MARKERS:
        g = model.geom(PRE + name).id
        assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
    assert len(scene.hand_actuators) == 18 and not any(a.startswith("A_WR") for a in scene.hand_actuators)


def test_a_wrap_on_the_bare_handle_holds_and_a_posture_away_from_it_drops_it():
    """Physics judged from the placement: the robot's power grasp of a teacher's postures on the bare
    handle (backed off until clear, as a robot would start) holds, within 1 cm and 15 degrees: 4
    of these 5 since the test of issue 20 (after its gentle close against a person's soft hold the
    release turns them 13.6-16.6 degrees, the first beyond the limit; every one stays within 1 cm);
    the same postures 10 cm back along the approach touch nothing."""
    from sim.teacher.generate import demonstrate

    demo = demonstrate("hammer_handle", 10, seed=4711)
    power = demo.labels == demo.grasp_names.index("power")
    p, q = demo.obj_p_hand[power][:5], demo.obj_q_hand[power][:5]
    protocol = dataclasses.replace(DEFAULT_PROTOCOL, approach=True)
    good = sim.evaluate_postures("hammer_handle", p, q, hand="shadow", grasp_protocol=protocol, n_threads=1)
    assert good.success.sum() >= 4, good.reason
    assert (good.displacement < 0.01).all()
    back = p - 0.10 * np.array([quat_rotate(x, np.array([0.0, 0.0, 1.0])) for x in q])
    bad = sim.evaluate_postures("hammer_handle", back, q, hand="shadow", grasp_protocol=protocol, n_threads=1)
    assert list(bad.reason) == ["no_contact"] * 5
