"""The four object models: they compile and step, and agree with sim/objects.py.

Geometry is checked on the compiled models (bounding boxes of the collision geoms, the parts
the grasp types need: a finger fits under the plate's rim and between the bottle's neck and
trigger, the spoon's bowl stays hollow), mass properties against an independent computation,
and the committed meshes against a fresh build of :mod:`sim.meshes`.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim import floor, meshes
from sim.objects import OBJECTS, PLATE, SPOON, SPRAY_BOTTLE
from sim.scene import MODELS_DIR, load_scene, model_path

MESH_OBJECTS = ("spray_bottle", "plate", "spoon")


def _object_model(name: str, inertia_from_geoms: bool = False) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(model_path(name)))
    if inertia_from_geoms:
        spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE
    return spec.compile()


def _collision_geoms(model: mujoco.MjModel) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]


def _expected_aabb(name: str) -> tuple[list[float], list[float]]:
    d = OBJECTS[name].dims
    if name == "hammer":
        half_y = max(d["head_width"] / 2, d["handle_radius"])
        top = d["handle_length"] + d["head_height"]
        return [-d["head_length"] / 2, -half_y, 0.0], [d["head_length"] / 2, half_y, top]
    if name == "spray_bottle":
        top = d["body_height"] + d["shoulder_height"] + d["neck_height"] + d["head_height"]
        front = max(d["body_radius"], d["head_length"] - d["head_back"])
        r = d["body_radius"]
        return [-r, -r, 0.0], [front, r, top]
    if name == "plate":
        r = d["radius"]
        return [-r, -r, 0.0], [r, r, d["height"]]
    if name == "hammer_handle":
        r = d["handle_radius"]
        return [-r, -r, 0.0], [r, r, d["handle_length"]]
    if name == "spoon":
        w = d["bowl_width"] / 2
        return (
            [-(d["bowl_depth"] + d["bowl_thickness"]), -w, 0.0],
            [d["handle_thickness"] / 2, w, d["handle_length"] + d["bowl_length"]],
        )
    raise AssertionError(name)


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_standalone_scene_compiles_and_steps(name: str) -> None:
    model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / name / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=50)
    assert np.isfinite(data.qpos).all()
    assert model.opt.timestep == pytest.approx(0.002)
    assert model.nbody == 2, "one rigid body per object model (conventions rule 1)"


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_composed_scene_steps_stably(name: str) -> None:
    scene = load_scene(name)
    model = scene.model
    data = mujoco.MjData(model)
    # Hand far from the object; a push on the free object must move it the way F = m a says.
    # (A perturbation site left at the object origin instead of the centre of mass fails this.)
    data.mocap_pos[0] = [0.0, 0.0, 1.0]
    data.qpos[scene.hand_qpos_adr : scene.hand_qpos_adr + 3] = [0.0, 0.0, 1.0]
    force = 0.1
    data.ctrl[scene.perturb_act[0]] = force
    n = 100
    mujoco.mj_step(model, data, nstep=n)
    assert np.isfinite(data.qpos).all()
    assert not any(w.number for w in data.warning)
    # A force through the centre of mass accelerates without turning the object.
    obj_vel = data.qvel[scene.obj_dof_adr : scene.obj_dof_adr + 6]
    t = n * model.opt.timestep
    expected = [force / OBJECTS[name].mass * t, 0.0, 0.0, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(obj_vel, expected, atol=1e-3)
    assert scene.obj_mass == pytest.approx(OBJECTS[name].mass, rel=1e-6)


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_collision_extent_matches_spec(name: str) -> None:
    lo, hi = floor.object_aabb(name)
    exp_lo, exp_hi = _expected_aabb(name)
    # 1 mm: the plate's rim is an inscribed 16-gon, exact on the axes the box is measured on.
    np.testing.assert_allclose(lo, exp_lo, atol=1e-3)
    np.testing.assert_allclose(hi, exp_hi, atol=1e-3)


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_mass_matches_spec(name: str) -> None:
    model = _object_model(name)
    assert model.body_mass[1] == pytest.approx(OBJECTS[name].mass, rel=1e-6)


def test_the_plate_and_spoon_weigh_what_their_materials_make_of_their_shapes() -> None:
    """The original study's paper plate and plastic spoon (models/mjcf/*/README.md): one face of
    the plate's shell in 350 g/m^2 paperboard, the spoon's solid in 1.05 g/cm^3 polystyrene, to
    the gram's tenth given in sim/objects.py."""
    plate, spoon = meshes.mass_properties("plate"), meshes.mass_properties("spoon")
    face = plate["volume"] / OBJECTS["plate"].dims["thickness"]
    assert OBJECTS["plate"].mass == pytest.approx(face * 0.350, abs=5e-4)
    assert OBJECTS["spoon"].mass == pytest.approx(spoon["volume"] * 1050.0, abs=5e-5)


def _full_inertia(model: mujoco.MjModel, body: int) -> np.ndarray:
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[body])
    rot = rot.reshape(3, 3)
    return rot @ np.diag(model.body_inertia[body]) @ rot.T


@pytest.mark.parametrize("name", MESH_OBJECTS)
def test_inertial_is_trimesh_result(name: str) -> None:
    model = _object_model(name)
    props = meshes.mass_properties(name)
    np.testing.assert_allclose(model.body_ipos[1], props["com"], atol=1e-7)
    scale = np.abs(props["inertia"]).max()
    np.testing.assert_allclose(_full_inertia(model, 1), props["inertia"], atol=1e-6 * scale)


# (centre-of-mass distance m, inertia fraction, volume fraction) allowed between the collision
# compound and the exact solid. The spoon's bowl is a 2 mm shell whose convex patches bridge
# up to ~0.3 mm of its concave curvature each: +21 % volume in the bowl, +8 % overall.
_COMPOUND_TOLERANCE = {
    "spray_bottle": (2e-3, 0.03, 0.03),
    "plate": (1e-3, 0.03, 0.06),  # wall/rim/bottom pieces overlap a little at the bends
    "spoon": (5e-3, 0.06, 0.10),
}


@pytest.mark.parametrize("name", MESH_OBJECTS)
def test_collision_pieces_carry_the_same_mass_distribution(name: str) -> None:
    """MuJoCo's own mass properties of the collision compound agree with the exact solid's."""
    model = _object_model(name, inertia_from_geoms=True)
    props = meshes.mass_properties(name)
    com_tol, inertia_tol, volume_tol = _COMPOUND_TOLERANCE[name]
    # Uniform density: scale MuJoCo's (density 1000) result to the spec's mass.
    inertia = _full_inertia(model, 1) * OBJECTS[name].mass / model.body_mass[1]
    np.testing.assert_allclose(model.body_ipos[1], props["com"], atol=com_tol)
    scale = np.abs(props["inertia"]).max()
    np.testing.assert_allclose(inertia, props["inertia"], atol=inertia_tol * scale)
    volume = model.body_mass[1] / 1000.0
    assert volume == pytest.approx(props["volume"], rel=volume_tol)


def _hand_finger_radius() -> float:
    """Largest capsule radius of the hand's four fingers (the thumb never goes in the gap)."""
    hand = mujoco.MjModel.from_xml_path(str(model_path("hand")))
    caps = [
        hand.geom_size[g, 0]
        for g in range(hand.ngeom)
        if hand.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
        and hand.geom_contype[g]
        and hand.geom(g).name.startswith(("index", "middle", "ring", "little"))
    ]
    return float(max(caps))


def _probe_clearance(name: str, centre: list[float], radius: float) -> float:
    """Smallest signed distance from a probe sphere to the object's collision geoms."""
    spec = mujoco.MjSpec.from_file(str(model_path(name)))
    probe = spec.worldbody.add_body(name="probe", pos=centre)
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    probe_id = model.geom("probe").id
    return min(
        mujoco.mj_geomDistance(model, data, probe_id, g, 0.1, None)
        for g in _collision_geoms(model)
        if g != probe_id
    )


def test_finger_fits_under_the_plate_rim() -> None:
    d = PLATE.dims
    r = 0.007  # a slim fingertip
    # Under the rim's outer half, just below its underside.
    centre = [d["radius"] - 0.008, 0.0, d["height"] - d["thickness"] - r - 0.0005]
    assert _probe_clearance("plate", centre, r) > 0.0
    # Control: the same probe pushed up into the rim does touch it.
    centre[2] += 0.004
    assert _probe_clearance("plate", centre, r) < 0.0


def test_finger_fits_between_neck_and_trigger() -> None:
    d = SPRAY_BOTTLE.dims
    finger_r = _hand_finger_radius()
    gap = (d["trigger_offset"] - d["trigger_depth"] / 2) - d["neck_radius"]
    assert gap > 2 * finger_r
    neck_mid = d["body_height"] + d["shoulder_height"] + d["neck_height"] / 2
    centre = [d["neck_radius"] + gap / 2, 0.0, neck_mid]
    assert _probe_clearance("spray_bottle", centre, 0.95 * gap / 2) > 0.0
    assert _probe_clearance("spray_bottle", centre, 1.05 * gap / 2) < 0.0


def test_spoon_bowl_is_hollow() -> None:
    d = SPOON.dims
    z_mid = d["handle_length"] + d["bowl_length"] / 2
    # A 2 mm probe resting in the hollow, half way between the rim's plane and the bottom; a
    # convex hull of the whole bowl would fill this space.
    r = 0.0015
    centre = [-d["bowl_depth"] / 2, 0.0, z_mid + d["bowl_length"] / 4]
    assert _probe_clearance("spoon", centre, r) > 0.0
    centre[0] = -d["bowl_depth"] - r / 2
    assert _probe_clearance("spoon", centre, r) < 0.0


def test_meshes_regenerate_identically() -> None:
    assert meshes.check(MODELS_DIR) == []


def test_random_floor_postures_fill_the_grown_box_uniformly() -> None:
    n = 4000
    p, q = floor.sample_postures("plate", n, np.random.default_rng(3))
    p2, q2 = floor.sample_postures("plate", n, np.random.default_rng(3))
    np.testing.assert_array_equal(p, p2)
    np.testing.assert_array_equal(q, q2)
    lo, hi = floor.object_aabb("plate")
    lo, hi = lo - floor.MARGIN, hi + floor.MARGIN
    assert np.all((p >= lo) & (p <= hi))
    # Uniform in the box: mean at its centre, variance (width^2 / 12), 5 standard errors.
    width = hi - lo
    assert np.all(np.abs(p.mean(axis=0) - (lo + hi) / 2) < 5 * width / np.sqrt(12 * n))
    np.testing.assert_allclose(p.var(axis=0), width**2 / 12, rtol=0.08)
    # Haar-uniform rotations: every quaternion component has E[q_k^2] = 1/4 (sd of q_k^2 ~ 0.19).
    np.testing.assert_allclose((q**2).mean(axis=0), 0.25, atol=5 * 0.19 / np.sqrt(n))
