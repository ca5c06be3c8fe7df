"""Hand model, shared MuJoCo defaults, hammer model and scene composition."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.hand import auto_synergy, synergy_vector
from sim.hand_contract import SYNERGY_NAMES, get_hand
from sim.objects import HAMMER, HAMMER_HANDLE
from sim.scene import MODELS_DIR, load_scene, model_path

HAND = get_hand("human")
JOINTS = HAND.actuators
AUTO_PINCH_CLEARANCE = HAND.auto_pinch_clearance


@pytest.fixture(scope="module")
def hand_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODELS_DIR / "hand" / "scene.xml"))


def test_hand_has_the_required_joints_and_servos(hand_model):
    m = hand_model
    assert m.njnt >= 15
    names = [m.joint(j).name for j in range(m.njnt)]
    assert names == [m.actuator(a).name for a in range(m.nu)] == list(JOINTS)
    assert all(m.actuator(a).trntype == mujoco.mjtTrn.mjTRN_JOINT for a in range(m.nu))
    # position servos with force limits between 0.5 and 3 N m
    assert np.all(m.actuator_forcelimited == 1)
    assert np.all((m.actuator_forcerange[:, 1] >= 0.5) & (m.actuator_forcerange[:, 1] <= 3.0))
    assert np.allclose(m.actuator_gainprm[:, 0], -m.actuator_biasprm[:, 1])


def test_hand_frame_and_size(hand_model):
    m = hand_model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    palm = m.body("palm").id
    assert np.allclose(d.site("hand_frame").xpos, d.xpos[palm])
    box = m.geom("palm")
    top = m.geom_pos[box.id][2] + m.geom_size[box.id][2]
    assert top == pytest.approx(0.0, abs=1e-12)  # palmar skin at z = 0
    assert 2 * m.geom_size[box.id][0] == pytest.approx(0.09)
    assert 2 * m.geom_size[box.id][1] == pytest.approx(0.08)
    tips = {f: d.site(f"{f}_tip").xpos.copy() for f in ("thumb", "index", "middle", "ring", "little")}
    for f in ("index", "middle", "ring", "little"):
        distal = m.geom(f"{f}_distal").id
        end = d.geom_xpos[distal][0] + m.geom_size[distal][1] + m.geom_size[distal][0]
        length = end - d.xpos[m.body(f"{f}_proximal").id][0]  # knuckle to fingertip, straight
        assert 0.07 - 1e-9 <= length <= 0.09 + 1e-9
    # right hand in a right-handed frame: the thumb on -y, the little finger on +y
    assert tips["thumb"][1] < -0.05 and tips["little"][1] > 0.02
    assert 0.25 < m.body_subtreemass[palm] < 0.6


def test_collision_and_visual_classes_are_separated(hand_model):
    m = hand_model
    collide = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
    assert np.all(m.geom_group[collide] == 3) and np.all(m.geom_group[~collide] == 2)
    assert np.all(np.isin(m.geom_type[collide], [mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_BOX]))
    assert collide.sum() == 16 and (~collide).sum() == 16


@pytest.mark.parametrize("name", ["open", "precision", "power"])
def test_synergies_reach_their_targets_in_free_space(hand_model, name):
    m = hand_model
    d = mujoco.MjData(m)
    upper = m.jnt_range[:, 1]
    target = synergy_vector(name)
    assert np.all(target >= m.jnt_range[:, 0]) and np.all(target <= upper)
    d.ctrl[:] = target
    for _ in range(500):  # 1 s
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos - target).max() < 0.01
    assert np.abs(d.qvel).max() < 0.05


def test_synergies_shape_the_hand():
    open_, prec, power = (synergy_vector(s) for s in ("open", "precision", "power"))
    flex = [JOINTS.index(j) for j in JOINTS if j.endswith(("_mcp", "_pip", "_dip")) and "thumb" not in j]
    assert np.all(open_[flex] == 0)
    assert np.all(power[flex] > prec[flex] - 1e-12) and np.all(power[flex] >= 1.2)
    with pytest.raises(ValueError, match="synergy"):
        synergy_vector("fist")
    assert {name for name, _ in HAND.synergies} == set(SYNERGY_NAMES) == {"open", "precision", "power"}


def _tips(m: mujoco.MjModel, qpos: np.ndarray) -> dict[str, np.ndarray]:
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    return {f: d.site(f"{f}_tip").xpos.copy() for f in ("thumb", "index", "middle", "ring", "little")}


def test_closed_shapes(hand_model):
    m = hand_model
    prec = _tips(m, synergy_vector("precision"))
    power = _tips(m, synergy_vector("power"))
    # precision: the tips close over a space 2-5 cm above the palm; the thumb crosses to the
    # index/middle side and stays above the palm
    for f in ("thumb", "index", "middle"):
        assert prec[f][2] > 0.015
    assert prec["thumb"][1] > prec["index"][1]
    # power: the fingertips come back to the palm (a fist), the thumb folds over them
    for f in ("index", "middle", "ring", "little"):
        assert power[f][2] < 0.02 and power[f][0] < 0.08
    assert power["thumb"][1] > 0.0


def test_hammer_model_matches_objects_spec():
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "hammer" / "scene.xml"))
    dims = HAMMER.dims
    body = m.body("hammer").id
    assert m.body_mass[body] == pytest.approx(HAMMER.mass, rel=1e-9)
    handle, head = m.geom("handle"), m.geom("head")
    r, half = m.geom_size[handle.id][:2]
    assert r == pytest.approx(dims["handle_radius"])
    assert m.geom_pos[handle.id][2] - half - r == pytest.approx(0.0, abs=1e-12)
    assert m.geom_pos[handle.id][2] + half + r == pytest.approx(dims["handle_length"])
    hs = 2 * m.geom_size[head.id]
    assert hs == pytest.approx([dims["head_length"], dims["head_width"], dims["head_height"]])
    assert m.geom_pos[head.id][2] - m.geom_size[head.id][2] == pytest.approx(dims["handle_length"])
    com = (dims["handle_mass"] * dims["handle_length"] / 2
           + dims["head_mass"] * (dims["handle_length"] + dims["head_height"] / 2)) / HAMMER.mass  # fmt: skip
    assert m.body_ipos[body] == pytest.approx([0, 0, com], abs=1e-9)


def test_hammer_handle_model_matches_objects_spec_and_is_a_hickory_handle():
    import trimesh

    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "hammer_handle" / "scene.xml"))
    dims = HAMMER_HANDLE.dims
    body = m.body("hammer_handle").id
    assert m.body_mass[body] == pytest.approx(HAMMER_HANDLE.mass, rel=1e-9)
    handle = m.geom("handle")
    r, half = m.geom_size[handle.id][:2]
    assert r == pytest.approx(dims["handle_radius"])
    assert m.geom_pos[handle.id][2] - half - r == pytest.approx(0.0, abs=1e-12)
    assert m.geom_pos[handle.id][2] + half + r == pytest.approx(dims["handle_length"])
    assert m.body_ipos[body] == pytest.approx([0, 0, dims["handle_length"] / 2], abs=1e-9)
    # the hammer's handle alone: its compiled handle geom, same section, length and mass
    hammer = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "hammer" / "scene.xml"))
    for field in ("geom_size", "geom_pos"):
        np.testing.assert_array_equal(getattr(m, field)[handle.id], getattr(hammer, field)[hammer.geom("handle").id])
    volume = trimesh.creation.capsule(height=2 * half, radius=r).volume
    assert volume == pytest.approx(2.05e-4, rel=0.01)
    assert 600 < HAMMER_HANDLE.mass / volume < 830  # kg/m^3: ash to hickory
    bands = [(dims[f"{t}_band_min"], dims[f"{t}_band_max"]) for t in ("precision", "power")]
    overlap = min(bands[0][1], bands[1][1]) - max(bands[0][0], bands[1][0])
    assert overlap >= 0.7 * min(hi - lo for lo, hi in bands)  # one shared region: only the offset tells the types apart


def test_composed_scene_has_the_shared_contact_settings():
    scene = load_scene("hammer")
    m = scene.model
    assert m.opt.timestep == 0.002 and m.opt.impratio == 10
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert np.all(m.opt.gravity == 0)
    collide = scene.hand_geom_mask | scene.obj_geom_mask
    assert np.all(m.geom_condim[collide] == 4)
    assert np.all(m.geom_friction[collide, 0] == 1.0)
    assert np.all(m.geom_solref[collide, 0] < 0.02)  # stiffer than MuJoCo's default
    assert np.all(m.geom_priority[scene.obj_geom_mask] > m.geom_priority[scene.hand_geom_mask].max())
    # the hand never collides with itself
    h = np.flatnonzero(scene.hand_geom_mask)
    assert np.all((m.geom_contype[h][:, None] & m.geom_conaffinity[h][None, :]) == 0)
    assert scene.obj_mass == pytest.approx(HAMMER.mass)
    assert scene.obj_com == pytest.approx(m.body_ipos[m.body("hammer/hammer").id])
    assert load_scene("hammer") is scene  # cached


def test_composed_scene_steps_and_weld_holds_the_hand():
    scene = load_scene("hammer")
    m = scene.model
    d = mujoco.MjData(m)
    a = scene.hand_qpos_adr
    d.qpos[a : a + 3] = d.mocap_pos[0] = [0.3, 0.0, 0.0]  # clear of the hammer
    d.ctrl[scene.hand_act] = synergy_vector("power", scene.hand_actuators)
    for _ in range(250):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos))
    assert np.linalg.norm(d.qpos[a : a + 3] - [0.3, 0, 0]) < 1e-3
    assert np.abs(d.qpos[scene.obj_qpos_adr : scene.obj_qpos_adr + 3]).max() < 1e-9


def test_unknown_model_names_are_rejected():
    with pytest.raises(ValueError, match="object_name: unknown object 'anvil'.*hammer"):
        load_scene("anvil")
    with pytest.raises(ValueError, match="name: no MJCF model"):
        model_path("anvil")


@pytest.mark.parametrize(
    ("clearance", "expected"),
    [
        (0.0, "power"),  # the object on the palm
        (0.0127, "power"),  # the plate's hollow underside, the farthest of the wraps
        (AUTO_PINCH_CLEARANCE - 1e-6, "power"),
        (AUTO_PINCH_CLEARANCE, "power"),
        (AUTO_PINCH_CLEARANCE + 1e-6, "precision"),
        (0.036, "precision"),  # the spoon held from behind, the nearest of the pinches
        (np.inf, "precision"),  # nothing over the palm: the object lies beyond the fingers' roots
    ],
)
def test_auto_pinches_only_what_lies_clear_of_the_palm(clearance, expected):
    assert auto_synergy(clearance) == expected


@pytest.mark.parametrize("bad", [np.nan, -0.001])
def test_auto_synergy_rejects_a_clearance_that_is_not_a_distance(bad):
    with pytest.raises(ValueError, match="palm_clearance"):
        auto_synergy(bad)
