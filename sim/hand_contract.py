"""The hand contract: what the grasp test needs of a hand, as one typed, frozen description.

A hand is an MJCF model plus a :class:`HandSpec` (docs/hands.md): the site postures are
expressed in, the palm's collision box and the palm clearance's ray grid over it, the finger
actuators and their ``open``, ``precision`` and ``power`` synergies, which bodies are the palm,
the thumb and each finger's segments (the contact classes of :func:`sim.contacts.contact_class`),
and the palm clearance above which ``auto`` pinches. Every hand-specific number of the grasp
test lives in one description; the grasp test's own rules (``sim.grasp_protocol``) and the
scene's harness (mocap body, welds, holds and pushes, ``sim.scene``) are the same for every hand.

Why a JSON file beside the MJCF (``models/mjcf/hand/hand.json``, package data of
``sim.models``) and not a Python constant: a lab's own hand is then the same kind of file as
the built-in one, read by the same reader and refused by the same checks (no privileged path
for the project's hand), and it needs no code of theirs on the import path. The reasons behind
the built-in hand's numbers are in docs/hands.md and ``sim/hand.py``, since JSON has no
comments.

Two stages of checks, each raising :class:`~graspaff.exceptions.InputError` in one line that
names the description file (or ``hand 'NAME'`` for one built in code) and the field:

* when a description is made (:class:`HandSpec` itself, so also ``dataclasses.replace``): the
  fields' types, lengths and values alone;
* when a scene is built (:func:`check_hand_mjcf` on the uncompiled tree, :func:`check_hand_model`
  on the compiled scene): that every name exists in the model and means what the test assumes
  of it (a box palm, joint position servos with force and control limits, synergies inside the
  control ranges, the frame site at the model's origin, every colliding hand body a part).

The force limits of the human-range grip (``sim.controls.grip_model`` scales them) are the
actuators' ``forcerange`` in the MJCF, their one source; the contract checks them there.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import math
import os
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, NoReturn

import mujoco
import numpy as np

from graspaff.exceptions import InputError

MODELS_DIR: Path = Path(str(resources.files("sim.models") / "mjcf"))
"""Folder holding one sub-folder per MJCF model (``hand``, ``hammer``, ``common``, ...): the
package data of ``sim.models``, which is ``models/mjcf/`` of a checkout."""

HAND_FILE = "hand.json"
"""File of a hand folder that holds its description."""
HAND_FORMAT = "graspaff-hand/1"
"""Format tag of :data:`HAND_FILE`."""

OPEN = "open"
"""The synergy every trial starts from."""
CLOSING_SYNERGIES = ("precision", "power")
"""The synergies a hand closes with: a pinch away from the palm and a wrap round what lies on it."""
SYNERGY_NAMES = (OPEN, *CLOSING_SYNERGIES)
"""The synergies a hand must provide, no more."""

HANDS: Mapping[str, Path] = MappingProxyType({"human": MODELS_DIR / "hand", "shadow": MODELS_DIR / "shadow_hand"})
"""Built-in hands: name -> folder holding its :data:`HAND_FILE`."""
DEFAULT_HAND = "human"
"""The hand every entry point uses unless told otherwise: the project's human-like hand."""

HAND_NAME = re.compile(r"[a-z][a-z0-9_]*")
MAX_SATURATION_ERROR = 0.1
"""Largest joint error (rad) at which a finger servo may reach its force limit (max |forcerange| /
kp). The grasp test holds the settled posture with targets ``q + tau / kp`` clipped to the
control range (``sim.controls.hold_posture``): a softer servo's target lies outside the range,
is clipped, and the grip falls when the hold begins (the Shadow Hand of gymnasium-robotics as
shipped, kp = 1: 0.72-2.37 rad, the hammer moved 7-10 mm at every push's start with no load).
The human-like hand's servos saturate at 0.033-0.06 rad."""
MODEL_BUILDER = re.compile(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*")
"""A ``model`` of the form ``module:function``: a function returning the hand's dm_control MJCF
tree, for a hand composed from files of an installed package (the Shadow Hand,
``sim.shadow_hand``) rather than kept as one MJCF file."""
#: A frame site closer than this (m, and in rotation-matrix entries) to the model's origin
#: counts as on it: the scene puts the model's origin at the posture.
FRAME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class HandSpec:
    """What the grasp test needs of a hand (docs/hands.md: one row per field).

    Hashable (tuples throughout), so that a compiled scene is cached per hand and object.

    Attributes
    ----------
    name : str
        The hand's name (``[a-z][a-z0-9_]*``).
    model : pathlib.Path or str
        Its MJCF file, or ``"module:function"`` (:data:`MODEL_BUILDER`) naming a function that
        returns its dm_control MJCF tree. The model's ``model`` attribute prefixes its names in
        the scene.
    frame_site : str
        The site postures are expressed in (the hand frame); it must sit at the model's origin,
        unrotated, since the scene puts that origin at the posture.
    palm_geom : str
        The palm's collision box; its +z face is the palm's skin, which the palm clearance's
        rays start from along its normal.
    palm_rays : int
        Rays per side of the palm clearance's grid.
    palm_ray_inset : (float, float)
        How far (m) the grid stays inside the palm box's ends (along its x) and sides (y).
    auto_pinch_clearance : float
        Palm clearance (m) above which ``auto`` closes with ``precision`` (``sim.hand``).
    actuators : tuple of str
        The finger actuators (joint position servos), each once; the order of the synergies.
    synergies : tuple of (str, tuple of float)
        ``open``, ``precision`` and ``power``: one servo target per actuator (rad).
    palm_parts : tuple of str
        Bodies whose contact counts as the palm's (the human hand's thumb metacarpal too).
    thumb_parts : tuple of str
        The thumb's bodies that oppose the fingertips in a pinch.
    fingers : tuple of (str, tuple of str)
        Per finger its segment bodies from the root to the tip; the last is its fingertip.
    source : str, optional
        The description file it was read from (named in errors; not part of its identity).
    """

    name: str
    model: Path | str
    frame_site: str
    palm_geom: str
    palm_rays: int
    palm_ray_inset: tuple[float, float]
    auto_pinch_clearance: float
    actuators: tuple[str, ...]
    synergies: tuple[tuple[str, tuple[float, ...]], ...]
    palm_parts: tuple[str, ...]
    thumb_parts: tuple[str, ...]
    fingers: tuple[tuple[str, tuple[str, ...]], ...]
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        # lists and a string path, as a description built in code may give them, become the
        # tuples and Path that make a description hashable (the scene cache's key)
        if isinstance(self.model, str) and not MODEL_BUILDER.fullmatch(self.model):
            object.__setattr__(self, "model", Path(self.model))
        for name in ("palm_ray_inset", "actuators", "palm_parts", "thumb_parts", "synergies", "fingers"):
            if isinstance(getattr(self, name), list):
                object.__setattr__(self, name, tuple(getattr(self, name)))
        for name in ("synergies", "fingers"):
            object.__setattr__(self, name, tuple((k, tuple(v) if isinstance(v, list) else v)
                                                 for k, v in getattr(self, name)))  # fmt: skip
        if not isinstance(self.name, str) or not HAND_NAME.fullmatch(self.name):
            self.refuse("name", f"must match [a-z][a-z0-9_]*, got {self.name!r}")
        if isinstance(self.model, str):
            module = self.model.split(":")[0]
            if importlib.util.find_spec(module.split(".")[0]) is None:
                self.refuse("model", f"no module {module!r} to build the model with")
        elif not isinstance(self.model, Path) or not self.model.is_file():
            self.refuse("model", f"no MJCF file at {self.model}")
        for name in ("frame_site", "palm_geom"):
            if not _is_name(getattr(self, name)):
                self.refuse(name, f"must be a non-empty name, got {getattr(self, name)!r}")
        if isinstance(self.palm_rays, bool) or not isinstance(self.palm_rays, int) or self.palm_rays < 1:
            self.refuse("palm_rays", f"must be a positive integer, got {self.palm_rays!r}")
        if len(self.palm_ray_inset) != 2 or not all(_is_number(x) and x >= 0 for x in self.palm_ray_inset):
            self.refuse("palm_ray_inset", f"must be two distances >= 0 (m), got {list(self.palm_ray_inset)!r}")
        if not _is_number(self.auto_pinch_clearance) or self.auto_pinch_clearance < 0:
            self.refuse("auto_pinch_clearance", f"must be a distance >= 0 (m), got {self.auto_pinch_clearance!r}")
        self._check_names("actuators", self.actuators)
        names = [s for s, _ in self.synergies]
        if sorted(names) != sorted(SYNERGY_NAMES):
            self.refuse("synergies", f"must be exactly {list(SYNERGY_NAMES)}, got {names}")
        for synergy, values in self.synergies:
            if len(values) != len(self.actuators):
                self.refuse(f"synergies.{synergy}",
                            f"needs one target per actuator ({len(self.actuators)}), got {len(values)}")
            if not all(_is_number(v) for v in values):
                self.refuse(f"synergies.{synergy}", "targets must be finite numbers (rad)")
        self._check_names("palm_parts", self.palm_parts)
        self._check_names("thumb_parts", self.thumb_parts)
        if not self.fingers:
            self.refuse("fingers", "needs at least one finger")
        for finger, segments in self.fingers:
            self._check_names(f"fingers.{finger}", segments)
        seen: dict[str, str] = {}
        for where, bodies in self._part_groups():
            for body in bodies:
                if body in seen:
                    self.refuse(where, f"body {body!r} is already a part of {seen[body]}")
                seen[body] = where

    @property
    def model_name(self) -> str:
        """How messages name the model: its file's name, or its builder."""
        return self.model.name if isinstance(self.model, Path) else self.model

    @property
    def label(self) -> str:
        """How errors name this hand: its description file, else ``hand 'NAME'``."""
        return self.source if self.source is not None else f"hand {self.name!r}"

    def refuse(self, field_name: str, message: str) -> NoReturn:
        """Raise the one-line ``InputError`` naming this hand and ``field_name``."""
        raise InputError(message, path=self.label, field=field_name)

    def synergy(self, name: str) -> Mapping[str, float]:
        """Servo targets of synergy ``name``: actuator -> target (rad)."""
        if name not in self._synergy_targets:
            raise ValueError(f"synergy: unknown synergy {name!r}; known: {sorted(self._synergy_targets)}")
        return self._synergy_targets[name]

    @functools.cached_property
    def _synergy_targets(self) -> Mapping[str, Mapping[str, float]]:
        # built once per description: every trial's closing targets are read through it
        return MappingProxyType({name: MappingProxyType(dict(zip(self.actuators, values)))
                                 for name, values in self.synergies})

    @property
    def fingertips(self) -> tuple[str, ...]:
        """Each finger's last segment."""
        return tuple(segments[-1] for _, segments in self.fingers)

    @property
    def finger_parts(self) -> tuple[str, ...]:
        """Every finger segment."""
        return tuple(s for _, segments in self.fingers for s in segments)

    @property
    def contact_parts(self) -> tuple[str, ...]:
        """The hand parts a contact set is made of (every body that may touch the object)."""
        return (*self.palm_parts, *self.finger_parts, *self.thumb_parts)

    def _part_groups(self) -> list[tuple[str, tuple[str, ...]]]:
        return [("palm_parts", self.palm_parts), ("thumb_parts", self.thumb_parts),
                *((f"fingers.{f}", s) for f, s in self.fingers)]  # fmt: skip

    def _check_names(self, field_name: str, names: tuple[str, ...]) -> None:
        if not names or not all(_is_name(n) for n in names):
            self.refuse(field_name, f"must be a non-empty list of names, got {list(names)!r}")
        if len(set(names)) != len(names):
            self.refuse(field_name, f"names a body or actuator twice: {list(names)!r}")


def _is_name(value: Any) -> bool:
    return isinstance(value, str) and bool(value)


def _is_number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def get_hand(hand: HandSpec | str | os.PathLike) -> HandSpec:
    """Return the description of a built-in hand's name, a hand folder or description file, or
    ``hand`` itself when it is one.

    The one place a hand argument is resolved (every entry point takes any of these), as
    :func:`sim.objects.get_object` resolves an object. An unknown name raises ``InputError``
    listing the known ones; a bad file raises ``InputError`` naming it and its field.
    """
    if isinstance(hand, HandSpec):
        return hand
    if isinstance(hand, str) and hand in HANDS:
        return _built_in(hand)
    if isinstance(hand, (str, os.PathLike)):
        path = Path(hand)
        if path.is_dir() and (path / HAND_FILE).is_file():
            return read_hand_file(path / HAND_FILE)
        if path.is_file():
            return read_hand_file(path)
        if path.is_dir():
            raise InputError(f"is a folder but not a hand folder (no {HAND_FILE}; docs/hands.md)",
                             path=hand, field="hand")
    known = ", ".join(sorted(HANDS))
    raise InputError(f"unknown hand {hand!r}; known hands: {known}, or a hand folder (docs/hands.md)",
                     field="hand")


@functools.lru_cache(maxsize=None)
def _built_in(name: str) -> HandSpec:
    return read_hand_file(HANDS[name] / HAND_FILE)


def read_hand_file(path: Path) -> HandSpec:
    """The description in a :data:`HAND_FILE` (docs/hands.md); ``model`` is relative to its
    folder. Checked field by field (:class:`HandSpec`)."""
    try:
        meta = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"cannot be read ({type(exc).__name__}: {exc})", path=path) from None
    if not isinstance(meta, dict) or meta.get("format") != HAND_FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise InputError(f"{found!r} is not {HAND_FORMAT!r}", path=path, field="format")
    expected = {"format", "name", "model", "frame_site", "palm_geom", "palm_rays", "palm_ray_inset",
                "auto_pinch_clearance", "actuators", "synergies", "palm_parts", "thumb_parts", "fingers"}
    missing, unknown = sorted(expected - set(meta)), sorted(set(meta) - expected)
    if missing:
        raise InputError("missing", path=path, field=missing[0])
    if unknown:
        raise InputError("not a field of a hand description (docs/hands.md)", path=path, field=unknown[0])

    def names(key: str) -> tuple[Any, ...]:
        value = meta[key] if "." not in key else meta[key.split(".")[0]][key.split(".", 1)[1]]
        if not isinstance(value, list):
            raise InputError(f"must be a list, got {type(value).__name__}", path=path, field=key)
        return tuple(value)

    for key in ("synergies", "fingers"):
        if not isinstance(meta[key], dict):
            raise InputError(f"must be an object, got {type(meta[key]).__name__}", path=path, field=key)
    model = meta["model"]
    if not _is_name(model):
        raise InputError(f"must be the MJCF file's path or module:function, got {model!r}", path=path, field="model")
    inset = names("palm_ray_inset")
    return HandSpec(
        name=meta["name"],
        model=model if MODEL_BUILDER.fullmatch(model) else (Path(path).parent / model).resolve(),
        frame_site=meta["frame_site"],
        palm_geom=meta["palm_geom"],
        palm_rays=meta["palm_rays"],
        palm_ray_inset=tuple(float(x) if _is_number(x) else x for x in inset),  # type: ignore[arg-type]
        auto_pinch_clearance=meta["auto_pinch_clearance"],
        actuators=names("actuators"),
        synergies=tuple((s, tuple(float(v) if _is_number(v) else v for v in names(f"synergies.{s}")))
                        for s in meta["synergies"]),  # fmt: skip
        palm_parts=names("palm_parts"),
        thumb_parts=names("thumb_parts"),
        fingers=tuple((f, names(f"fingers.{f}")) for f in meta["fingers"]),
        source=str(path),
    )


def check_hand_mjcf(hand: HandSpec, root: Any) -> None:
    """Refuse a hand whose uncompiled dm_control tree ``root`` carries what the scene adds itself:
    a free joint or a mocap body (the scene attaches the hand on a free joint welded to its own
    mocap body, ``sim.scene``)."""
    for joint in root.find_all("joint"):  # dm_control lists <freejoint> among the joints
        if joint.tag == "freejoint" or joint.type == "free":
            hand.refuse("model", f"joint {joint.name!r} is free: the scene adds the hand's free joint")
    for body in root.find_all("body"):
        if body.mocap in (True, "true"):
            hand.refuse("model", f"body {body.name!r} is a mocap body: the scene adds the hand's mocap body")


def check_hand_model(hand: HandSpec, model: mujoco.MjModel, prefix: str, root_body: int) -> None:
    """Refuse a hand whose names or meanings do not hold in the compiled scene ``model``, where
    the hand's names carry ``prefix`` and ``root_body`` is its attachment frame (at ``qpos0``
    it lies at the world origin, unrotated)."""

    def find(kind: mujoco.mjtObj, name: str, field_name: str, what: str) -> int:
        index = mujoco.mj_name2id(model, kind, prefix + name)
        if index < 0:
            hand.refuse(field_name, f"no {what} {name!r} in {hand.model_name}")
        return int(index)

    site = find(mujoco.mjtObj.mjOBJ_SITE, hand.frame_site, "frame_site", "site")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    offset = np.abs(data.site_xpos[site] - data.xpos[root_body]).max()
    turn = np.abs(data.site_xmat[site] - data.xmat[root_body]).max()
    if offset > FRAME_TOLERANCE or turn > FRAME_TOLERANCE:
        hand.refuse("frame_site", f"site {hand.frame_site!r} is not at the model's origin, unrotated "
                                  f"(off by {offset:.3g} m, {turn:.3g} in its axes): postures place the origin")

    palm = find(mujoco.mjtObj.mjOBJ_GEOM, hand.palm_geom, "palm_geom", "geom")
    if model.geom_type[palm] != mujoco.mjtGeom.mjGEOM_BOX:
        hand.refuse("palm_geom", f"geom {hand.palm_geom!r} must be a box (its +z face is the palm's skin)")
    if model.geom_contype[palm] == 0 and model.geom_conaffinity[palm] == 0:
        hand.refuse("palm_geom", f"geom {hand.palm_geom!r} must collide (it is the palm's skin)")

    ids = [find(mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuators", "actuator") for a in hand.actuators]
    others = sorted(model.actuator(a).name[len(prefix):] for a in range(model.nu)
                    if model.actuator(a).name.startswith(prefix) and a not in ids)  # fmt: skip
    if others:
        hand.refuse("actuators", f"the model has actuators the description does not list: {others}")
    for name, a in zip(hand.actuators, ids):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or not model.actuator_gainprm[a, 0] > 0:
            hand.refuse("actuators", f"actuator {name!r} must be a position servo (kp > 0) on a joint")
        if not model.actuator_ctrllimited[a]:
            hand.refuse("actuators", f"actuator {name!r} needs a ctrlrange (the held posture is clipped to it)")
        low, high = model.actuator_forcerange[a]
        if not model.actuator_forcelimited[a] or not low < 0.0 < high:
            hand.refuse("actuators", f"actuator {name!r} needs force limits with forcerange lower < 0 < upper "
                                     f"(the grip scales them), got {[float(low), float(high)]}")
        error = max(-low, high) / model.actuator_gainprm[a, 0]
        if error > MAX_SATURATION_ERROR:
            hand.refuse("actuators", f"actuator {name!r} reaches its force limit only {error:.3g} rad from its "
                                     f"target (kp {model.actuator_gainprm[a, 0]:.3g}); at most "
                                     f"{MAX_SATURATION_ERROR} rad, or the held posture is clipped and the grip falls")
    low, high = model.actuator_ctrlrange[ids].T
    for synergy, values in hand.synergies:
        outside = [n for n, v, lo, hi in zip(hand.actuators, values, low, high) if not lo <= v <= hi]
        if outside:
            k = hand.actuators.index(outside[0])
            hand.refuse(f"synergies.{synergy}", f"target {values[k]!r} of {outside[0]!r} lies outside its "
                                                f"ctrlrange {[float(low[k]), float(high[k])]}")

    for where, bodies in hand._part_groups():
        for body in bodies:
            find(mujoco.mjtObj.mjOBJ_BODY, body, where, "body")
    collide = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    parts = set(hand.contact_parts)
    for b in sorted(set(model.geom_bodyid[collide].tolist())):
        name = model.body(b).name
        if name.startswith(prefix) and name[len(prefix):] not in parts:
            hand.refuse("fingers", f"body {name[len(prefix):]!r} has collision geoms but is no part "
                                   "(palm_parts, thumb_parts or fingers): its contacts could not be classed")
