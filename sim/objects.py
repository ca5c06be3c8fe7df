"""The five test objects: one source of truth for names, frames, dimensions and grasp types.

The MJCF models in ``models/mjcf/<name>/``, the mesh generator ``scripts/make_meshes.py`` and
the synthetic teacher all read their numbers from here, so a dimension is changed in one place.
A test checks that every compiled model agrees with these numbers. :func:`get_object` also
resolves an imported object's folder (``sim.mesh_import``, docs/own_object.md) to a spec without
grasp types.

Units are SI (metres, kilograms). Each object's frame is stated in ``frame``; wherever an
object has a main axis (hammer handle, the bare handle, spoon handle, bottle and plate symmetry
axis) it is +z.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Literal, Mapping

from graspaff.exceptions import InputError

Kind = Literal["watson", "girdle"]


@dataclass(frozen=True)
class GraspType:
    """One ground-truth grasp affordance of an object (docs/spec.md §5)."""

    name: str
    kind: Kind
    n_samples: int
    description: str
    not_judgeable: str = ""
    """Why the grasp test cannot judge this type ("": it can). Such a type is demonstrated, learned
    and reported like every other, and left out of the teacher's holding criterion
    (``sim.teacher.acceptance``) and of the physical judgement of its true positives."""


@dataclass(frozen=True)
class ObjectSpec:
    """Geometry and grasp types of one object; ``dims`` are in metres, ``mass`` in kg."""

    name: str
    frame: str
    mass: float
    dims: Mapping[str, float]
    grasp_types: tuple[GraspType, ...]
    max_components: int
    friction: float = 1.0
    notes: str = ""
    folder: Path | None = None
    """The object folder an imported object was read from (``sim.mesh_import``; its model is
    ``folder/<name>/<name>.xml``); None for the built-in objects, whose models are packaged."""

    @property
    def grasp_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.grasp_types)

    @property
    def not_judgeable(self) -> dict[str, str]:
        """Grasp type -> why the grasp test cannot judge it (:attr:`GraspType.not_judgeable`), for
        the types that have a reason."""
        return {g.name: g.not_judgeable for g in self.grasp_types if g.not_judgeable}

    @property
    def kinds(self) -> tuple[Kind, ...]:
        """The orientation kind of each grasp type, ``"watson"`` or ``"girdle"``."""
        return tuple(g.kind for g in self.grasp_types)


def _frozen(d: dict[str, float]) -> Mapping[str, float]:
    return MappingProxyType(dict(d))


HAMMER = ObjectSpec(
    name="hammer",
    frame=(
        "origin on the handle axis at the butt end of the handle; +z along the handle toward "
        "the head; +x along the head toward the striking face; +y = z cross x"
    ),
    mass=0.60,
    dims=_frozen(
        {
            "handle_radius": 0.015,
            "handle_length": 0.30,  # handle spans z in [0, handle_length]
            "head_length": 0.10,  # along x, centred on the handle axis
            "head_width": 0.024,  # along y
            "head_height": 0.024,  # along z, head spans z in [handle_length, +head_height]
            "handle_mass": 0.15,
            "head_mass": 0.45,
            # Bands along the handle (z) where each grasp type is demonstrated: a fingertip
            # pinch holds the hammer's weight only near its centre of mass (z ~ 0.27), and not
            # where its fingertips, spread 2 cm along the handle, reach the head (z > 0.288):
            # under the grasp test that judges motion from placement, pinches at z < 0.235 turn > 15 deg, at z > 0.255
            # they roll out on a push (docs/teacher.md).
            "precision_band_min": 0.235,
            "precision_band_max": 0.255,
            "power_band_min": 0.05,
            "power_band_max": 0.24,
        }
    ),
    grasp_types=(
        GraspType("precision", "girdle", 1000, "fingertip pinch around the handle near the head"),
        GraspType("power", "girdle", 1000, "palm and fingers wrapped around the handle"),
    ),
    max_components=5,
)

HAMMER_HANDLE = ObjectSpec(
    name="hammer_handle",
    frame=(
        "origin on the handle axis at its butt end; +z along the handle toward the end where a "
        "head would sit; x, y across it (the handle is round)"
    ),
    # The hammer's handle alone (docs/spec.md §5, the original study's case): a 30 cm turned hickory
    # handle of 30 mm round section, 0.15 kg (models/mjcf/hammer_handle/README.md: sources)
    mass=HAMMER.dims["handle_mass"],
    dims=_frozen(
        {
            "handle_radius": HAMMER.dims["handle_radius"],
            "handle_length": HAMMER.dims["handle_length"],  # spans z in [0, handle_length], caps included
            # One shared region for both types, as the original study demonstrated them: the
            # bands overlap over the whole precision band (its 14 cm of the power band's 18)
            "precision_band_min": 0.08,
            "precision_band_max": 0.22,
            "power_band_min": 0.06,
            "power_band_max": 0.24,
        }
    ),
    grasp_types=(
        GraspType("precision", "girdle", 1000, "fingertip pinch around the handle (larger radius)"),
        GraspType("power", "girdle", 1000, "palm and fingers wrapped around the handle (smaller radius)"),
    ),
    max_components=5,
)

SPRAY_BOTTLE = ObjectSpec(
    name="spray_bottle",
    frame=(
        "origin at the centre of the base; +z up the bottle's axis; +x toward the front "
        "(nozzle and trigger side); +y = z cross x (the bottle's left seen from the front)"
    ),
    mass=0.50,
    dims=_frozen(
        {
            "body_radius": 0.045,
            "body_height": 0.17,  # body spans z in [0, body_height]
            "shoulder_height": 0.02,  # cone from body_radius to neck_radius
            "neck_radius": 0.016,
            "neck_height": 0.07,  # neck spans z in [body+shoulder, +neck_height]
            "head_length": 0.075,  # along x, from x = -0.025 to +0.05
            "head_back": 0.025,
            "head_width": 0.032,
            "head_height": 0.04,
            "trigger_length": 0.035,  # along z, hanging below the head's front
            "trigger_depth": 0.012,  # along x
            "trigger_width": 0.014,  # along y
            "trigger_offset": 0.044,  # x of the trigger's centre: a 2.2 cm gap to the neck fits a finger
        }
    ),
    grasp_types=(
        GraspType("trigger_power", "watson", 1000, "power grasp of the neck, index on the trigger"),
        GraspType("neck_precision", "watson", 1000, "fingertip grasp of the neck from behind",
                  not_judgeable="a two-finger pinch 8-15 cm above a 0.5 kg centre of mass cannot hold a 1 g "
                                "lateral push within 15 deg with a person's fingertip forces"),
        GraspType("top_left", "watson", 1000, "hand over the head, approaching from the left (+y)"),
        GraspType("top_right", "watson", 1000, "hand over the head, approaching from the right (-y)"),
        GraspType("base_front", "watson", 1000, "power grasp of the body near the base, from +x"),
        GraspType("base_back", "watson", 1000, "power grasp of the body near the base, from -x"),
    ),
    max_components=10,
)

PLATE = ObjectSpec(
    name="plate",
    frame="origin at the centre of the plate's underside; +z up (the plate's axis); x, y in its plane",
    mass=0.018,  # a paper plate: one face of this shell, 0.0507 m^2, of heavy-duty 350 g/m^2 paperboard
    dims=_frozen(
        {
            "radius": 0.12,  # outer radius of the rim
            "well_radius": 0.085,  # radius of the flat bottom
            "height": 0.022,  # total height, rim top at z = height
            "thickness": 0.005,
            "rim_width": 0.025,
        }
    ),
    grasp_types=(
        GraspType(
            "rim",
            "girdle",
            1250,
            "pinch of the rim from outside, thumb on top; grasp centroid at the plate centre",
        ),
        GraspType(
            "palm",
            "girdle",
            1250,
            "plate lying on the upturned palm, fingers and thumb curled up round the rim (not a flat-handed waiter's hold)",
        ),
    ),
    max_components=10,
)

SPOON = ObjectSpec(
    name="spoon",
    frame=(
        "origin at the handle's end, on its centre line; +z along the handle toward the bowl; "
        "+x out of the bowl's concave (upper) face; +y = z cross x across the handle's width"
    ),
    mass=0.0105,  # a plastic spoon: the 10.0 cm^3 of this solid in polystyrene, 1.05 g/cm^3
    dims=_frozen(
        {
            "handle_length": 0.13,  # handle spans z in [0, handle_length]
            "handle_width": 0.012,  # along y
            "handle_thickness": 0.004,  # along x
            "bowl_length": 0.06,  # along z, after the handle
            "bowl_width": 0.04,
            "bowl_depth": 0.01,
            "bowl_thickness": 0.002,
        }
    ),
    grasp_types=(
        GraspType("side", "watson", 1500, "pencil-like hold from the side, to feed oneself"),
        GraspType("behind", "watson", 1500, "hold from behind the handle, to feed another"),
        GraspType("tip", "watson", 1500, "fist around the handle's end, to stir"),
    ),
    max_components=10,
)

OBJECTS: Mapping[str, ObjectSpec] = MappingProxyType(
    {spec.name: spec for spec in (HAMMER, SPRAY_BOTTLE, PLATE, SPOON, HAMMER_HANDLE)}
)


#: What an object's name may be (as the demonstrations format's object name).
OBJECT_NAME = re.compile(r"[a-z][a-z0-9_]*")
#: File of an object folder (``sim.mesh_import.object_from_mesh``) that holds its metadata.
OBJECT_FILE = "object.json"
#: Format tag of :data:`OBJECT_FILE`.
OBJECT_FORMAT = "graspaff-object/1"


def get_object(name: str | os.PathLike) -> ObjectSpec:
    """Return the spec of a built-in object's name or of an imported object's folder.

    The one place where an object argument is resolved: every caller (the grasp test, the
    scene, the floor, the command line) takes either. A folder is one written by
    :func:`sim.mesh_import.object_from_mesh`; its spec has no grasp types (the teacher knows
    the built-in objects only). An unknown name raises ``InputError`` listing the known ones;
    a bad folder raises ``InputError`` naming its file and field.
    """
    if isinstance(name, str) and name in OBJECTS:
        return OBJECTS[name]
    if isinstance(name, (str, os.PathLike)) and (Path(name) / OBJECT_FILE).is_file():
        return read_object_folder(Path(name))
    if isinstance(name, (str, os.PathLike)) and Path(name).is_dir():
        raise InputError(f"is a folder but not an object folder (no {OBJECT_FILE}; make one with graspaff "
                         "import-object)", path=name, field="object")
    known = ", ".join(sorted(OBJECTS))
    raise InputError(f"unknown object {name!r}; known objects: {known}", field="object_name")


def read_object_folder(folder: Path) -> ObjectSpec:
    """The spec of an imported object from its folder's :data:`OBJECT_FILE` (no trimesh: the
    grasp test needs only the model file, whose contact defaults must be the testbed's)."""
    path = folder / OBJECT_FILE
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"cannot be read ({type(exc).__name__}: {exc})", path=path) from None
    if not isinstance(meta, dict) or meta.get("format") != OBJECT_FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise InputError(f"{found!r} is not {OBJECT_FORMAT!r}", path=path, field="format")
    name, mass = meta.get("name"), meta.get("mass")
    if not isinstance(name, str) or name in OBJECTS or not OBJECT_NAME.fullmatch(name):
        raise InputError(f"must match [a-z][a-z0-9_]* and not be a built-in object's, got {name!r}",
                         path=path, field="name")
    if isinstance(mass, bool) or not isinstance(mass, (int, float)) or not mass > 0:
        raise InputError(f"must be a positive number (kg), got {mass!r}", path=path, field="mass")
    model = folder / name / f"{name}.xml"
    if not model.is_file():
        raise InputError(f"no model {model.relative_to(folder)} in the folder", path=folder, field="model")
    # The contact model is part of the grasp test: a folder made under other defaults would be
    # judged by other rules, so it is refused rather than silently mixed.
    defaults = folder / "common" / "defaults.xml"
    if not defaults.is_file() or defaults.read_bytes() != _packaged_defaults():
        raise InputError("differs from the testbed's contact defaults (models/mjcf/common/defaults.xml): "
                         "import the mesh again", path=defaults, field="defaults")
    # dims name the parts the teacher's families are built from; an imported object has none
    # (its size and mass properties stay in object.json)
    return ObjectSpec(
        name=name,
        frame="the mesh file's own frame (scaled to metres)",
        mass=float(mass),
        dims=_frozen({}),
        grasp_types=(),
        max_components=0,
        folder=folder.resolve(),
    )


def _packaged_defaults() -> bytes:
    from importlib import resources

    return (resources.files("sim.models") / "mjcf" / "common" / "defaults.xml").read_bytes()
