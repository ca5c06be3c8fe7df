"""graspaff's MuJoCo testbed: the free-floating hand, the object scenes and the grasp test.

The MuJoCo/dm_control parts are imported lazily, so ``import sim.objects`` (or the teacher)
does not pay for dm_control.

Public API
----------
evaluate_postures(object_name, obj_p_hand, obj_q_hand, *, synergy="auto", seed=0, n_threads=None,
                  grasp_protocol=DEFAULT_PROTOCOL, record=False, hand="human")
    The grasp test of docs/spec.md §7 (``sim.grasp_test``).
HandSpec, get_hand, HANDS
    The hand contract (docs/hands.md): a hand's checked description, the resolution of a hand
    argument (a built-in hand's name, a hand folder, a description), the built-in hands
    (``sim.hand_contract``: ``"human"``, and ``"shadow"``, the Shadow Hand of the
    gymnasium-robotics wheel, ``sim.shadow_hand``); every ``hand=`` takes what ``get_hand`` does.
GraspProtocol, DEFAULT_PROTOCOL, REFERENCE_PROTOCOL, FORMER_PROTOCOL, PROTOCOLS
    Its durations, limits and loads as a value (the default that stops failed trials, the
    reference that runs every step to its end, the former test, all by name;
    ``sim.grasp_protocol``, which imports no MuJoCo).
contact_class
    The grasp class of a contact set (``sim.contacts``).
palm_clearance(object_name, obj_p_hand, obj_q_hand, *, hand), auto_synergy(palm_clearance, hand)
    How far each placed object lies over the palm (``sim.placement``), and the synergy
    ``"auto"`` closes with (``sim.hand``).
GraspResults, TrialRecord
    Its per-posture results and summary, and the recorded motion (``sim.results``).
KNOWN_OBJECTS
    Names of the objects (``sim.objects.OBJECTS``).
object_from_mesh(path, *, out, mass=None, density=None, name=None, scale=1.0, repair=None, ...)
    An object folder from a user's OBJ/STL/PLY mesh (``sim.mesh_import``, docs/own_object.md);
    every ``object_name`` above also takes such a folder.
load_scene(object_name, hand="human"), MODELS_DIR
    The compiled hand + object scene (``sim.scene``), the packaged models' folder.
CLOSING_STRATEGIES
    The accepted ``synergy`` values (``sim.hand``); a hand's synergies are its ``HandSpec``'s.

The grasp test's parts: ``sim.placement`` (step 1: penetration, palm clearance, back-off),
``sim.controls`` (states and control rows of the rollouts), ``sim.contacts``,
``sim.kinematics`` (the object's pose in the hand and its motion), ``sim.grading`` (verdicts);
``sim.floor`` draws the random postures of the floor.
"""

from __future__ import annotations

import importlib
from typing import Any

from sim.objects import OBJECTS, get_object

KNOWN_OBJECTS: tuple[str, ...] = tuple(OBJECTS)

_LAZY = {
    "evaluate_postures": "sim.grasp_test",
    "GraspProtocol": "sim.grasp_protocol",
    "DEFAULT_PROTOCOL": "sim.grasp_protocol",
    "REFERENCE_PROTOCOL": "sim.grasp_protocol",
    "FORMER_PROTOCOL": "sim.grasp_protocol",
    "PROTOCOLS": "sim.grasp_protocol",
    "contact_class": "sim.contacts",
    "palm_clearance": "sim.placement",
    "auto_synergy": "sim.hand",
    "GraspResults": "sim.results",
    "TrialRecord": "sim.results",
    "wilson_interval": "sim.results",
    "load_scene": "sim.scene",
    "object_from_mesh": "sim.mesh_import",
    "MODELS_DIR": "sim.hand_contract",
    "HandSpec": "sim.hand_contract",
    "get_hand": "sim.hand_contract",
    "HANDS": "sim.hand_contract",
    "CLOSING_STRATEGIES": "sim.hand",
}

__all__ = ["KNOWN_OBJECTS", "OBJECTS", "get_object", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
