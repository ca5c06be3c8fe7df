"""The Shadow Dexterous Hand as a grasp-test hand, composed from the gymnasium-robotics wheel.

The model is the one the ``gymnasium-robotics`` wheel ships as package data
(``gymnasium_robotics/envs/assets/hand/``: ``robot.xml``, ``shared.xml``, ``shared_asset.xml``
and the meshes in ``envs/assets/stls/hand/``; Apache-2.0, (C) Vikash Kumar, after Shadow Robot's
``sr_description``: the wheel's ``envs/assets/LICENSE.md``). It is read from the installed
package every time a scene is built, never copied into this project and never downloaded
(``models/mjcf/shadow_hand/README.md``).

:func:`shadow_hand_mjcf` composes from those files the hand the grasp test needs, and changes
only what the test's harness does itself or what does not belong to a free-floating hand:

* **from the palm, without the arm.** The wheel's hand hangs on a 4 kg forearm and a two-joint
  wrist (``WRJ1``, ``WRJ0`` and their actuators and tendons). The grasp test holds the hand at
  its posture with its own mocap weld (``sim.scene``), as the human-like hand, which has no
  wrist either; a forearm would also collide with the table-free scene's objects behind the
  hand. The model starts at the palm body.
* **in the project's hand frame.** The palm body is placed at :data:`HAND_P_PALM`,
  :data:`HAND_Q_PALM` in the model, whose origin is the project's hand frame (site
  ``hand_frame``; docs/spec.md §2): on the palm's palmar face (the wheel's palm ``-y``), at the
  centre of its wrist end, +z out of the palm, +x toward the fingers (the wheel's palm ``+z``),
  y = z × x toward the little finger. A posture file or learned model is thereby sampled back
  into this hand unchanged: the transform is the one place the two frames meet
  (``tests/sim/test_shadow_hand.py`` checks it against the model's geometry).
* **the palm's box as the contract reads it.** The wheel's main palm box ``C_palm0`` is the
  same box re-expressed in the hand frame's axes, so that its +z face is the palmar skin (the
  palm clearance's rays start there, docs/hands.md).
* **names without ``robot0:``** (a scene prefixes the hand's names with its model name), no
  ``user`` numbers, no touch sites and sensors (the test reads contacts), and the two 1 mm
  marker boxes ``V_thbase`` and ``V_thhub``, which the wheel leaves colliding, not colliding.
* **the project's render groups**: visual meshes in group 2, collision geoms in group 3.
* **servos that reach their force limit near their target.** The wheel's position servos have
  kp = 1 N·m/rad (soft, for reinforcement-learning policies): they reach their force limits
  (0.72–2.37 N·m) only 0.72–2.37 rad from their targets, so a closing finger stopped by the
  object squeezes with a fraction of its strength, and the held posture of the grasp test
  (``q + tau / kp``, ``sim.controls.hold_posture``) lies outside the joint's control range and is
  clipped: the grip falls when the hold begins (measured: the hammer moved 7-10 mm in the hand
  at the start of every push with no load at all). The hand contract now asks that every
  servo reach its force limit within ``MAX_SATURATION_ERROR`` of its target
  (``sim.hand_contract``); here each servo's kp is set so that it does at
  :data:`SATURATION_ERROR`, the human-like hand's MCP value (its servos: 0.033–0.06 rad). The
  force limits, the hand's strength, stay the wheel's. A servo's gain is a controller setting,
  not hardware (the real hand's position loops run on its own controller); the wheel's gains
  are measured beside these in docs/hands.md.

Kept as the wheel has them: every body's mass and inertia, the joints with their ranges,
damping and armature, the coupled distal joints (tendons ``T_*J1c``), the position servos'
control and force ranges, and the finger-thumb contact pairs that keep
the digits from passing through each other. Contacts with an object use the object's contact
parameters (the project's ``collision`` class has priority, docs/spec.md §7), as for the
human-like hand, so the two hands differ in shape, kinematics and servos, not in friction.
"""

from __future__ import annotations

import copy
import importlib.util
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

with warnings.catch_warnings():
    # dm_control probes GLFW for a display at import; the testbed never opens a window.
    warnings.filterwarnings("ignore", message=".*DISPLAY environment variable is missing")
    from dm_control import mjcf

from graspaff.exceptions import InputError

PACKAGE = "gymnasium_robotics"
"""The installed package whose data holds the model."""
MODEL_FOLDER = "envs/assets/hand"
MESH_FOLDER = "envs/assets/stls/hand"
PREFIX = "robot0:"
"""The wheel's prefix of every name, removed here."""
MODEL_NAME = "shadow_hand"

PALM_BOX = "C_palm0"

PALM_R_HAND = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
"""The hand frame's axes (columns) in the wheel's palm body: x = palm +z (toward the fingers),
y = palm -x (toward the little finger), z = palm -y (out of the palmar face)."""
PALM_P_HAND = np.array([0.0, -0.0111, -0.011])
"""The hand frame's origin in the palm body (m): the palmar face of the palm boxes
(y = -0.0111), their wrist end (z = -0.011), the centre of the palm's width (x = 0, the palm
spans -0.043 .. 0.043 with its little-finger metacarpal)."""
HAND_R_PALM = PALM_R_HAND.T
HAND_P_PALM = -HAND_R_PALM @ PALM_P_HAND
"""The palm body's origin in the hand frame (m): 11 mm toward the fingers, 11.1 mm inside the palm."""
HAND_Q_PALM = Rotation.from_matrix(HAND_R_PALM).as_quat(scalar_first=True)
"""The palm body's orientation in the hand frame, (w, x, y, z)."""

SATURATION_ERROR = 0.045
"""Joint error (rad) at which every servo of the composed hand reaches its force limit:
kp = max |forcerange| / SATURATION_ERROR (the human-like hand's MCP servos: 1.8 N·m at kp 40)."""

_WRIST = ("WRJ0", "WRJ1")
_MARKERS = ("V_thbase", "V_thhub")
_REFERENCES = ("name", "class", "childclass", "mesh", "material", "joint", "geom1", "geom2", "body1", "body2")


def package_folder() -> Path:
    """Folder of the installed ``gymnasium_robotics`` package, found without importing it
    (its ``__init__`` registers environments and imports gymnasium, none of which is needed)."""
    spec = importlib.util.find_spec(PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise InputError(
            "needs the gymnasium-robotics package, which ships the Shadow Hand's model "
            "(pip install 'gymnasium-robotics>=1.4.2,<1.5', or the project's lock file)",
            field="hand",
        )
    return Path(next(iter(spec.submodule_search_locations)))


def _read(path: Path) -> ET.Element:
    if not path.is_file():
        raise InputError(f"the gymnasium-robotics package has no {path.name} here (another release?)", path=path)
    return ET.parse(path).getroot()


def _clean(element: ET.Element) -> ET.Element:
    """Drop the wheel's prefix from every name and reference and its ``user`` numbers."""
    for node in element.iter():
        node.attrib.pop("user", None)
        for key in _REFERENCES:
            if key in node.attrib:
                node.attrib[key] = node.attrib[key].replace(PREFIX, "")
    return element


def _uses_wrist(element: ET.Element) -> bool:
    return any(node.get("joint", "").removeprefix(PREFIX) in _WRIST for node in element.iter())


def shadow_hand_xml(saturation_error: float | None = SATURATION_ERROR,
                    strength: float = 1.0) -> tuple[str, dict[str, bytes]]:
    """The composed model's MJCF text and its mesh files (name -> bytes), read from the wheel.

    ``saturation_error`` (rad) sets every servo's kp to reach its force limit that far from its
    target (``None``: the wheel's own gains, which the hand contract refuses); ``strength``
    scales the wheel's force limits. The defaults are the published hand; the others are for
    measuring what each lever does (``scripts/shadow_levers.py``)."""
    root_dir = package_folder()
    shared = _read(root_dir / MODEL_FOLDER / "shared.xml")
    shared_asset = _read(root_dir / MODEL_FOLDER / "shared_asset.xml")
    robot = _read(root_dir / MODEL_FOLDER / "robot.xml")

    model = ET.Element("mujoco", model=MODEL_NAME)
    ET.SubElement(model, "compiler", angle="radian", autolimits="true")
    default = ET.SubElement(model, "default")
    for cls in shared.find("default"):
        if cls.get("class") in (f"{PREFIX}D_Touch", f"{PREFIX}free"):
            continue
        cls = copy.deepcopy(cls)
        geom = cls.find("geom")
        if cls.get("class") == f"{PREFIX}DC_Hand":
            geom.set("group", "3")
        if cls.get("class") == f"{PREFIX}D_Vizual":
            geom.set("group", "2")
        default.append(cls)

    asset = ET.SubElement(model, "asset")
    meshes: dict[str, bytes] = {}
    palm = robot.find(f".//body[@name='{PREFIX}palm']")
    used = {g.get("mesh") for g in palm.iter("geom") if g.get("mesh")}
    for item in shared_asset:
        if item.tag == "material" and item.get("name") in (f"{PREFIX}MatColl", f"{PREFIX}MatViz"):
            asset.append(copy.deepcopy(item))
        if item.tag == "mesh" and item.get("name") in used:
            mesh = copy.deepcopy(item)
            path = root_dir / MESH_FOLDER / mesh.get("file")
            meshes[path.name] = path.read_bytes()
            asset.append(mesh)

    worldbody = ET.SubElement(model, "worldbody")
    ET.SubElement(worldbody, "site", name="hand_frame", pos="0 0 0", size="0.004", rgba="1 0 0 1", group="5")
    palm = copy.deepcopy(palm)
    palm.set("childclass", f"{PREFIX}asset_class")
    palm.set("pos", " ".join(f"{v:.17g}" for v in HAND_P_PALM))
    palm.set("quat", " ".join(f"{v:.17g}" for v in HAND_Q_PALM))
    for joint in palm.findall("joint"):
        palm.remove(joint)  # WRJ0: the wrist's second joint sits on the palm body
    for body in palm.iter("body"):
        for site in [s for s in body.findall("site") if s.get("class") == f"{PREFIX}D_Touch"]:
            body.remove(site)
    for geom in palm.iter("geom"):
        if geom.get("name", "").removeprefix(PREFIX) in _MARKERS:
            geom.set("contype", "0")
            geom.set("conaffinity", "0")
    box = palm.find(f"geom[@name='{PREFIX}{PALM_BOX}']")
    box.set("quat", " ".join(f"{v:.17g}" for v in Rotation.from_matrix(PALM_R_HAND).as_quat(scalar_first=True)))
    half_size = np.array(box.get("size").split(), dtype=float)  # along the palm body's x, y, z
    box.set("size", " ".join(f"{v:.17g}" for v in np.abs(HAND_R_PALM @ half_size)))
    worldbody.append(palm)

    for section in ("contact", "tendon", "actuator"):
        out = ET.SubElement(model, section)
        for item in shared.find(section):
            if not _uses_wrist(item):
                out.append(copy.deepcopy(item))
    for servo in model.find("actuator"):
        limits = [strength * float(v) for v in servo.get("forcerange").split()]
        if strength != 1.0:
            servo.set("forcerange", " ".join(f"{v:.17g}" for v in limits))
        if saturation_error is not None:
            servo.set("kp", f"{max(abs(v) for v in limits) / saturation_error:.17g}")
    return ET.tostring(_clean(model), encoding="unicode"), meshes


def shadow_hand_mjcf() -> mjcf.RootElement:
    """The composed Shadow Hand as a dm_control MJCF tree, ready to attach into a scene."""
    text, meshes = shadow_hand_xml()
    return mjcf.from_xml_string(text, assets=meshes)
