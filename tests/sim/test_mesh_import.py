"""Any mesh as an object (sim.mesh_import, docs/own_object.md): a cup generated here, not one of
the five objects, imported and run through the random floor and hand-made postures with the
human-like hand and the Shadow Hand.

The cup is a solid of revolution of a 48-sided polygon, so its mass properties have closed
forms (a regular 48-gon prism minus another): the import must reproduce them.
"""

from __future__ import annotations

import dataclasses
import io
import json
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
import trimesh

from graspaff.exceptions import InputError
from graspaff.rotations import matrix_to_quat
from sim.floor import object_aabb, sample_postures
from sim.grasp_protocol import DEFAULT_PROTOCOL
from sim.grasp_test import evaluate_postures
from sim.mesh_import import object_from_mesh
from sim.objects import OBJECT_FILE, get_object

SECTIONS = 48
RADIUS, HEIGHT, WALL, BOTTOM = 0.025, 0.10, 0.004, 0.005  # m: outer radius, height, wall, bottom
MASS = 0.15


def cup_mesh() -> trimesh.Trimesh:
    profile = np.array([[0, 0], [RADIUS, 0], [RADIUS, HEIGHT], [RADIUS - WALL, HEIGHT],
                        [RADIUS - WALL, BOTTOM], [0, BOTTOM]])
    mesh = trimesh.creation.revolve(profile, sections=SECTIONS)
    mesh.merge_vertices()
    mesh.fix_normals()
    return mesh


def analytic_cup() -> dict[str, float]:
    """Volume, COM height and inertia (about the COM) of the 48-gon cup at mass MASS."""
    n = SECTIONS

    def area(rho):  # regular n-gon of circumradius rho
        return n / 2 * rho**2 * np.sin(2 * np.pi / n)

    def polar(rho):  # its polar second moment of area
        return area(rho) * rho**2 * (1 + 2 * np.cos(np.pi / n) ** 2) / 6

    inner, a_out, a_in, h_in = RADIUS - WALL, area(RADIUS), area(RADIUS - WALL), HEIGHT - BOTTOM
    volume = a_out * HEIGHT - a_in * h_in
    rho = MASS / volume
    zc = (a_out * HEIGHT**2 / 2 - a_in * (HEIGHT**2 - BOTTOM**2) / 2) / volume
    izz = rho * (HEIGHT * polar(RADIUS) - h_in * polar(inner))
    ixx_origin = rho * (HEIGHT * polar(RADIUS) / 2 + a_out * HEIGHT**3 / 3
                        - h_in * polar(inner) / 2 - a_in * (HEIGHT**3 - BOTTOM**3) / 3)
    return {"volume": volume, "zc": zc, "izz": izz, "ixx": ixx_origin - MASS * zc**2}


@pytest.fixture(scope="module")
def cup(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("cup")
    cup_mesh().export(root / "cup.stl")
    return object_from_mesh(root / "cup.stl", mass=MASS, out=root / "cup")


def test_mass_properties_are_the_analytic_ones(cup):
    meta = json.loads((cup / OBJECT_FILE).read_text())
    want = analytic_cup()
    assert meta["name"] == "cup" and meta["mass"] == MASS
    # STL stores single-precision vertices: a relative 1e-6 is its round-off
    assert meta["volume"] == pytest.approx(want["volume"], rel=1e-5)
    assert meta["com"] == pytest.approx([0.0, 0.0, want["zc"]], abs=1e-7)
    inertia = np.asarray(meta["inertia"])
    assert np.diag(inertia) == pytest.approx([want["ixx"], want["ixx"], want["izz"]], rel=1e-4)
    assert np.abs(inertia - np.diag(np.diag(inertia))).max() < 1e-6 * want["izz"]
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(cup / "cup" / "cup.xml"))
    assert model.body_mass[1] == pytest.approx(MASS, rel=1e-6)
    assert model.body_ipos[1] == pytest.approx([0.0, 0.0, want["zc"]], abs=1e-7)


def test_decomposition_error_is_reported_and_bounded(cup):
    d = json.loads((cup / OBJECT_FILE).read_text())["decomposition"]
    assert d["method"] == "coacd" and d["threshold"] == 0.05 and d["seed"] == 0
    assert d["hulls"] >= 4  # a hollow cup is no convex body: its hollow stays open
    # the hulls cover the cup; at CoACD's default threshold their chords across the 4 mm wall
    # bulge into the hollow by 19 % of the cup's volume (threshold 0.02: 0.5 %, docs/own_object.md)
    assert 0.0 <= d["volume_error"] < 0.25
    assert d["union_volume"] <= d["hull_volume"] * (1 + 1e-3)
    lo, hi = object_aabb(cup)  # the collision geometry's box is the mesh's
    assert lo == pytest.approx([-RADIUS, -RADIUS, 0.0], abs=2e-3)
    assert hi == pytest.approx([RADIUS, RADIUS, HEIGHT], abs=2e-3)


def _wrap(dz: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A power wrap round the cup's body, moved ``dz`` along the hand's +z (toward the cup).

    The cup's axis lies across the palm (along hand y) at hand x = 0.0575, on the palm (axis
    1 mm above the cup's radius), its height 7 cm over the palm's centre line: the middle of a
    region where every neighbour 2.5 mm along x and 5 mm along the axis holds too (lower
    down, nearer the cup's centre of mass at 4.2 cm, the wraps slip)."""
    obj_axes_in_hand = np.column_stack([[0, 0, -1], [-1, 0, 0], [0, 1, 0]]).astype(float)
    cup_in_hand = np.array([0.0575, -0.07, RADIUS + 0.001 - dz])
    hand_in_obj = obj_axes_in_hand.T
    return -hand_in_obj @ cup_in_hand, matrix_to_quat(hand_in_obj).reshape(4)


def test_hand_made_postures_give_their_verdicts(cup):
    postures = [_wrap(), _wrap(-0.15), _wrap(0.03)]  # the wrap, 15 cm away, 3 cm into the cup
    p = np.array([x[0] for x in postures])
    q = np.array([x[1] for x in postures])
    results = evaluate_postures(cup, p, q, synergy="power")
    assert list(results.reason) == ["ok", "no_contact", "penetration"]
    assert results.object_name == "cup"


def test_the_robot_hand_closes_on_the_imported_object_from_the_same_postures(cup):
    """The Shadow Hand's thumb base stands 11 mm proud of its palm (models/mjcf/shadow_hand/README.md):
    the human-like hand's wrap penetrates the cup with it, and so does the wrap 3 cm deeper; the
    approach backs both off until clear (1 cm, 4 cm) and closes; 15 cm away nothing is touched.
    (Whether the robot then holds is measured in docs/hands.md, not asserted here.)"""
    postures = [_wrap(), _wrap(-0.15), _wrap(0.03)]
    p = np.array([x[0] for x in postures])
    q = np.array([x[1] for x in postures])
    placed = evaluate_postures(cup, p, q, synergy="power", hand="shadow")
    assert list(placed.reason) == ["penetration", "no_contact", "penetration"]
    approach = dataclasses.replace(DEFAULT_PROTOCOL, approach=True)
    backed = evaluate_postures(cup, p, q, synergy="power", hand="shadow", grasp_protocol=approach)
    assert backed.approach_offset.tolist() == pytest.approx([0.01, 0.0, 0.04])
    assert backed.reason[1] == "no_contact" and "penetration" not in backed.reason
    assert (backed.n_contact_bodies[[0, 2]] > 0).all()


@pytest.mark.parametrize("hand", ["human", "shadow"])
def test_random_floor_runs_on_the_imported_object(cup, hand):
    p, q = sample_postures(cup, 24, np.random.default_rng(0))
    lo, hi = object_aabb(cup)
    assert np.all(p >= lo - 0.1) and np.all(p <= hi + 0.1)
    summary = evaluate_postures(cup, p, q, synergy="auto", hand=hand).summary()
    assert summary["trials"] == 24
    assert summary["reasons"]["unstable"] == 0
    assert summary["reasons"]["no_contact"] + summary["reasons"]["penetration"] >= 12  # most random hands miss


def test_same_seed_gives_the_same_folder(cup, tmp_path):
    again = object_from_mesh(cup.parent / "cup.stl", mass=MASS, out=tmp_path / "cup")
    files = sorted(f.relative_to(cup) for f in cup.rglob("*") if f.is_file())
    assert files == sorted(f.relative_to(again) for f in again.rglob("*") if f.is_file())
    assert all((cup / f).read_bytes() == (again / f).read_bytes() for f in files)


def test_units_and_stated_repairs(tmp_path):
    box = trimesh.creation.box((0.05, 0.03, 0.12))
    (box.copy().apply_scale(1000.0)).export(tmp_path / "box_mm.stl")
    with pytest.raises(InputError, match="scale: largest extent 120 m .* millimetres needs scale 0.001"):
        object_from_mesh(tmp_path / "box_mm.stl", mass=0.2, out=tmp_path / "refused")
    assert not (tmp_path / "refused").exists()
    mm = json.loads((object_from_mesh(tmp_path / "box_mm.stl", mass=0.2, scale=0.001, out=tmp_path / "mm")
                     / OBJECT_FILE).read_text())
    assert mm["extent"] == pytest.approx([0.05, 0.03, 0.12]) and mm["source"]["scale"] == 0.001
    inverted = box.copy()
    inverted.invert()
    inverted.export(tmp_path / "inside_out.stl")
    with pytest.raises(InputError, match="inside out"):
        object_from_mesh(tmp_path / "inside_out.stl", mass=0.2, out=tmp_path / "refused")
    flipped = json.loads((object_from_mesh(tmp_path / "inside_out.stl", density=500.0, repair="normals",
                                           out=tmp_path / "flipped") / OBJECT_FILE).read_text())
    assert flipped["mass"] == pytest.approx(500.0 * 0.05 * 0.03 * 0.12)
    assert np.diag(flipped["inertia"]) == pytest.approx(
        flipped["mass"] / 12 * np.array([0.03**2 + 0.12**2, 0.05**2 + 0.12**2, 0.05**2 + 0.03**2]))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-1])
    open_box.export(tmp_path / "open.stl")
    hull = json.loads((object_from_mesh(tmp_path / "open.stl", mass=0.2, repair="convex_hull",
                                        out=tmp_path / "hull") / OBJECT_FILE).read_text())
    assert hull["volume"] == pytest.approx(0.05 * 0.03 * 0.12) and hull["source"]["repair"] == "convex_hull"


def test_command_line_imports_and_the_teacher_refuses(tmp_path, capsys):
    from graspaff.pipeline.cli import main

    trimesh.creation.box((0.05, 0.03, 0.12)).export(tmp_path / "Block-1.stl")
    out = io.StringIO()
    with redirect_stdout(out):
        assert main(["import-object", str(tmp_path / "Block-1.stl"), "--mass", "0.2", "--out", str(tmp_path / "b")]) == 0
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("block_1: 0.2 kg, 180 cm³")
    assert "1 convex pieces (CoACD threshold 0.05, seed 0); their union is +0.0 % of the mesh's volume" in lines[1]
    assert get_object(tmp_path / "b").name == "block_1" and get_object(str(tmp_path / "b")).grasp_types == ()
    with pytest.raises(SystemExit) as exc:
        main(["demonstrate", "--object", str(tmp_path / "b"), "--out", str(tmp_path / "d.npz")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "is an imported object: the teacher demonstrates the built-in objects only" in err[0]


def test_evaluate_command_takes_the_folder(cup, tmp_path):
    """A model learned (here: fitted to jittered copies of the wrap) for the imported cup, sampled
    back through ``graspaff evaluate --object FOLDER``."""
    from graspaff.mixture import AffordanceMixture
    from graspaff.pipeline.cli import main

    rng = np.random.default_rng(0)
    p0, q0 = _wrap()
    q = q0 + rng.normal(0.0, 0.01, (60, 4))
    model = AffordanceMixture(1, 0, random_state=0, n_init=2, max_iter=20)
    model.fit(p0 + rng.normal(0.0, 0.003, (60, 3)), q / np.linalg.norm(q, axis=1, keepdims=True))
    model.save(tmp_path / "cup_model.json", object_name="cup")
    with redirect_stdout(io.StringIO()):
        assert main(["evaluate", str(tmp_path / "cup_model.json"), "--object", str(cup), "--samples", "20",
                     "--synergy", "power", "--quiet", "--out", str(tmp_path / "summary.json")]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["object"] == str(cup) and summary["trials"] == 20 and summary["successes"] >= 5


def test_as_auto_reruns_an_imported_object_from_its_folder(cup):
    from sim.grasp_test import as_auto

    postures = [_wrap(), _wrap(-0.15), _wrap(-0.06)]
    p = np.array([x[0] for x in postures])
    q = np.array([x[1] for x in postures])
    pinched = evaluate_postures(cup, p, q, synergy="power")
    assert pinched.meta["object"] == str(cup.resolve())
    derived = as_auto(pinched, p, q)
    direct = evaluate_postures(cup, p, q, synergy="auto")
    assert list(derived.reason) == list(direct.reason) and list(derived.closed_with) == list(direct.closed_with)
    assert (derived.closed_with != pinched.closed_with).any()       # something was simulated again
