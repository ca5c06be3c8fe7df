"""The hand contract (docs/hands.md): the human-like hand meets it, a hand argument resolves like
an object argument, and every broken description is refused in one line naming the hand and
the field — at once for what the description alone shows, when the scene is built for what
needs the model."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import sim
from graspaff.exceptions import InputError
from sim.contacts import contact_class
from sim.grasp_test import evaluate_postures
from sim.hand_contract import HAND_FILE, HANDS, MODELS_DIR, HandSpec, get_hand, read_hand_file
from sim.scene import load_scene

HAND = get_hand("human")
HAND_JSON = HANDS["human"] / HAND_FILE


def _synergies(**changed: tuple[float, ...]) -> tuple[tuple[str, tuple[float, ...]], ...]:
    return tuple((name, changed.get(name, values)) for name, values in HAND.synergies)


def _power_with(actuator: str, target: float) -> tuple[float, ...]:
    return tuple(target if a == actuator else v for a, v in HAND.synergy("power").items())


def _refused(match: str, call, *args, **kwargs) -> InputError:
    """The call raises one ``InputError`` of one line matching ``match``."""
    with pytest.raises(InputError, match=match) as info:
        call(*args, **kwargs)
    assert "\n" not in str(info.value)
    return info.value


def _copy_model(tmp_path: Path, old: str, new: str) -> Path:
    """The human-like hand's MJCF with one edit, in a folder laid out like models/mjcf/."""
    shutil.copytree(MODELS_DIR / "common", tmp_path / "common")
    (tmp_path / "hand").mkdir()
    text = (MODELS_DIR / "hand" / "hand.xml").read_text()
    assert text.count(old) == 1
    path = tmp_path / "hand" / "hand.xml"
    path.write_text(text.replace(old, new))
    return path


def test_the_human_like_hand_meets_the_contract():
    assert read_hand_file(HAND_JSON) == HAND and HAND.source == str(HAND_JSON)
    assert HAND.model == MODELS_DIR / "hand" / "hand.xml"
    scene = load_scene("hammer")
    assert scene.hand == HAND and scene.hand_actuators == HAND.actuators
    # the parts the contact classes have always used: the palm, each finger's three segments,
    # the thumb's three
    fingers = {f"{f}_{s}" for f in ("index", "middle", "ring", "little") for s in ("proximal", "middle", "distal")}
    assert set(HAND.contact_parts) == {"palm", *fingers, "thumb_metacarpal", "thumb_proximal", "thumb_distal"}
    assert HAND.fingertips == ("index_distal", "middle_distal", "ring_distal", "little_distal")
    assert contact_class({"thumb_distal", "index_distal"}, HAND) == "pinch"
    with pytest.raises(ValueError, match="contact_set: not parts of hand 'human'"):
        contact_class({"wrist"})


def test_a_hand_argument_resolves_like_an_object_argument(tmp_path):
    assert get_hand("human") is get_hand("human") is HAND  # read once
    assert get_hand(HAND) is HAND
    assert get_hand(HANDS["human"]) == get_hand(HAND_JSON) == HAND
    _refused(r"^hand: unknown hand 'robot'; known hands: human", get_hand, "robot")
    _refused(rf"^{tmp_path}: hand: is a folder but not a hand folder", get_hand, tmp_path)


def test_the_scene_is_cached_per_hand():
    scene = load_scene("hammer")
    assert load_scene("hammer", HAND) is scene
    assert load_scene("hammer", dataclasses.replace(HAND, source="elsewhere")) is scene  # same description
    other = load_scene("hammer", dataclasses.replace(HAND, auto_pinch_clearance=0.03))
    assert other is not scene and other.hand.auto_pinch_clearance == 0.03
    assert np.array_equal(other.model.actuator_forcerange, scene.model.actuator_forcerange)


def test_a_hand_folder_grasps_like_the_built_in_hand(tmp_path, hammer_known_good):
    """The plumbing: the same model and description from a user's folder give the same verdicts."""
    meta = json.loads(HAND_JSON.read_text())
    meta.update(name="my_hand", model=str(HAND.model))
    (tmp_path / HAND_FILE).write_text(json.dumps(meta))
    posture = hammer_known_good("power")[0]
    p, q = np.array([posture["obj_p_hand"]]), np.array([posture["obj_q_hand"]])
    mine = evaluate_postures("hammer", p, q, synergy="auto", n_threads=1, hand=tmp_path)
    built_in = evaluate_postures("hammer", p, q, synergy="auto", n_threads=1)
    assert mine.success[0] and mine.to_json() == built_in.to_json()
    assert load_scene("hammer", tmp_path).hand.name == "my_hand"
    assert sim.get_hand(tmp_path).source == str(tmp_path / HAND_FILE)


@pytest.mark.parametrize(
    ("field", "changes", "message"),
    [
        ("synergies.power", {"synergies": _synergies(power=(0.0,) * 19)},
         r"needs one target per actuator \(20\), got 19"),
        ("synergies.open", {"synergies": _synergies(open=(float("nan"),) * 20)}, "targets must be finite numbers"),
        ("synergies", {"synergies": HAND.synergies[:2]}, r"must be exactly \['open', 'precision', 'power'\]"),
        ("fingers.index", {"thumb_parts": ("thumb_proximal", "index_distal")},
         "body 'index_distal' is already a part of thumb_parts"),
        ("actuators", {"actuators": ("index_abd", *HAND.actuators[:-1])}, "names a body or actuator twice"),
        ("name", {"name": "My Hand"}, r"must match \[a-z\]"),
        ("palm_rays", {"palm_rays": 0}, "must be a positive integer"),
        ("palm_ray_inset", {"palm_ray_inset": (0.005, -0.01)}, "must be two distances >= 0"),
        ("auto_pinch_clearance", {"auto_pinch_clearance": -0.02}, "must be a distance >= 0"),
        ("model", {"model": Path("/nonexistent/hand.xml")}, "no MJCF file at"),
    ],
)
def test_a_bad_description_is_refused_when_made(field, changes, message):
    error = _refused(rf"^{HAND_JSON}: {field}: {message}", dataclasses.replace, HAND, **changes)
    assert error.field == field and error.path == str(HAND_JSON)


@pytest.mark.parametrize(
    ("field", "changes", "message"),
    [
        ("frame_site", {"frame_site": "wrist_frame"}, "no site 'wrist_frame' in hand.xml"),
        ("frame_site", {"frame_site": "index_tip"}, "site 'index_tip' is not at the model's origin"),
        ("palm_geom", {"palm_geom": "palm_skin"}, "no geom 'palm_skin' in hand.xml"),
        ("palm_geom", {"palm_geom": "index_proximal"}, "geom 'index_proximal' must be a box"),
        ("actuators", {"actuators": ("index_twist", *HAND.actuators[1:])}, "no actuator 'index_twist' in hand.xml"),
        ("actuators", {"actuators": HAND.actuators[:-1],
                       "synergies": tuple((n, v[:-1]) for n, v in HAND.synergies)},
         r"the model has actuators the description does not list: \['thumb_ip'\]"),
        ("synergies.power", {"synergies": _synergies(power=_power_with("index_pip", 2.5))},
         r"target 2.5 of 'index_pip' lies outside its ctrlrange \[0.0, 1.8\]"),
        ("fingers.index", {"fingers": (("index", ("index_proximal", "index_middle", "index_nail")), *HAND.fingers[1:])},
         "no body 'index_nail' in hand.xml"),
        ("fingers", {"fingers": HAND.fingers[:-1]}, "body 'little_proximal' has collision geoms but is no part"),
    ],
)
def test_a_description_that_does_not_hold_in_its_model_is_refused_with_the_scene(field, changes, message):
    hand = dataclasses.replace(HAND, **changes)
    error = _refused(rf"^{HAND_JSON}: {field}: {message}", load_scene, "hammer", hand)
    assert error.field == field
    # the grasp test refuses it before simulating, the same way
    _refused(rf"{field}: ", evaluate_postures, "hammer", np.zeros(3), np.array([1.0, 0, 0, 0]), hand=hand)


def test_a_hand_built_in_code_is_named_by_its_name():
    hand = dataclasses.replace(HAND, source=None)
    _refused(r"^hand 'human': frame_site: no site", load_scene, "hammer", dataclasses.replace(hand, frame_site="x"))


@pytest.mark.parametrize(
    ("old", "new", "field", "message"),
    [
        # a servo that cannot pull: the grip model scales force limits, a zero one stays zero
        ('<position kp="40" forcerange="-1.8 1.8" inheritrange="1"/>',
         '<position kp="40" forcerange="-1.8 0" inheritrange="1"/>', "actuators",
         r"actuator 'index_mcp' needs force limits with forcerange lower < 0 < upper .*got \[-1.8, 0.0\]"),
        # a soft servo (the Shadow Hand of gymnasium-robotics as shipped): its held posture would be clipped
        ('<position kp="40" forcerange="-1.8 1.8" inheritrange="1"/>',
         '<position kp="1" forcerange="-1.8 1.8" inheritrange="1"/>', "actuators",
         r"actuator 'index_mcp' reaches its force limit only 1.8 rad from its target \(kp 1\); at most 0.1 rad"),
        # the bound's edge: 0.1 rad is accepted, 0.1 rad and a little more is not
        ('<position kp="40" forcerange="-1.8 1.8" inheritrange="1"/>',
         '<position kp="17.9" forcerange="-1.8 1.8" inheritrange="1"/>', "actuators",
         r"actuator 'index_mcp' reaches its force limit only 0.101 rad"),
        ('<body name="palm">', '<body name="palm">\n      <freejoint name="loose"/>', "model",
         "joint 'loose' is free: the scene adds the hand's free joint"),
        ('<body name="palm">', '<body name="palm" mocap="true">', "model",
         "body 'palm' is a mocap body"),
    ],
)
def test_a_model_that_breaks_the_contract_is_refused(tmp_path, old, new, field, message):
    hand = dataclasses.replace(HAND, model=_copy_model(tmp_path, old, new), source=None)
    _refused(rf"^hand 'human': {field}: {message}", load_scene, "hammer", hand)


@pytest.mark.parametrize(
    ("edit", "field", "message"),
    [
        (lambda m: m.pop("frame_site"), "frame_site", "missing"),
        (lambda m: m.update(grip="strong"), "grip", "not a field of a hand description"),
        (lambda m: m.update(format="graspaff-hand/0"), "format", "'graspaff-hand/0' is not 'graspaff-hand/1'"),
        (lambda m: m.update(actuators="index_abd"), "actuators", "must be a list, got str"),
        (lambda m: m["synergies"].update(power=1.5), "synergies.power", "must be a list, got float"),
        (lambda m: m.update(fingers=["index_distal"]), "fingers", "must be an object, got list"),
        (lambda m: m.update(model="missing.xml"), "model", "no MJCF file at"),
        (lambda m: m.update(palm_rays=True), "palm_rays", "must be a positive integer, got True"),
    ],
)
def test_a_bad_description_file_is_refused_naming_its_field(tmp_path, edit, field, message):
    meta = json.loads(HAND_JSON.read_text())
    meta["model"] = str(HAND.model)  # the model path is relative to the description's folder
    edit(meta)
    path = tmp_path / HAND_FILE
    path.write_text(json.dumps(meta))
    error = _refused(rf"^{path}: {field}: {message}", get_hand, tmp_path)
    assert error.path == str(path)


def test_an_unreadable_description_file_is_refused(tmp_path):
    (tmp_path / HAND_FILE).write_text("{not json")
    _refused(rf"^{tmp_path / HAND_FILE}: cannot be read \(JSONDecodeError", get_hand, tmp_path)


def test_a_model_built_by_a_function_is_resolved_and_refused_by_name():
    shadow = get_hand("shadow")
    assert shadow.model == "sim.shadow_hand:shadow_hand_mjcf" and shadow.model_name == shadow.model
    _refused(r"hand.json: model: no module 'nowhere_at_all.hands' to build the model with",
             dataclasses.replace, HAND, model="nowhere_at_all.hands:build")
    _refused(r"hand.json: model: module 'sim.no_such_module' cannot be imported \(ModuleNotFoundError",
             load_scene, "hammer", hand=dataclasses.replace(HAND, model="sim.no_such_module:build"))
    missing = dataclasses.replace(HAND, model="sim.shadow_hand:no_such_builder")
    _refused(r"hand.json: model: module 'sim.shadow_hand' has no function 'no_such_builder'",
             load_scene, "hammer", hand=missing)


def test_a_servo_saturating_at_the_bound_is_accepted(tmp_path):
    model = _copy_model(tmp_path, '<position kp="40" forcerange="-1.8 1.8" inheritrange="1"/>',
                        '<position kp="18" forcerange="-1.8 1.8" inheritrange="1"/>')
    load_scene("hammer", dataclasses.replace(HAND, model=model, source=None))   # 0.1 rad exactly
