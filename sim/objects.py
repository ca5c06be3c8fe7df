"""The five test objects: one source of truth for names, frames, dimensions and grasp types.

The MJCF models in ``models/mjcf/<name>/``, the mesh generator ``scripts/make_meshes.py`` and
the synthetic teacher all read their numbers from here, so a dimension is changed in one place.
A test checks that every compiled model agrees with these numbers.

Units are SI (metres, kilograms). Each object's frame is stated in ``frame``; wherever an
object has a main axis (hammer handle, the bare handle, spoon handle, bottle and plate symmetry
axis) it is +z.
"""

from __future__ import annotations

from dataclasses import dataclass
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

    @property
    def grasp_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.grasp_types)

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
        GraspType("neck_precision", "watson", 1000, "fingertip grasp of the neck from behind"),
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
    mass=0.40,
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
    mass=0.045,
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


def get_object(name: str) -> ObjectSpec:
    """Return the spec of ``name``; an unknown name raises ``InputError`` listing the known ones."""
    try:
        return OBJECTS[name]
    except (KeyError, TypeError):
        known = ", ".join(sorted(OBJECTS))
        raise InputError(f"unknown object {name!r}; known objects: {known}", field="object_name") from None
