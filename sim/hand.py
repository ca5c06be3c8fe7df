"""Hand control: grasp synergies as servo targets, and the "auto" closing strategy.

Every finger joint of ``models/mjcf/hand/hand.xml`` has a position servo with a force limit
(``forcerange``), so a servo target that lies *beyond* the contact closes the finger until it
touches and then squeezes with (at most) the servo's force limit: fingers stop on contact.
A closing strategy is therefore one target vector held constant while the fingers close; the
joint damping sets how fast they travel (0.2–0.5 s from open to closed in free space).

Synergies (joint targets in radians; joints not listed are 0):

``open``
    fingers straight, thumb flat beside the palm and swung away from it toward the wrist side
    (``thumb_cmc_flex = -0.7``), so that a handle lying across the palm is clear of it. Every
    posture starts from this pose.
``precision``
    fingertip grasp away from the palm: index and middle flexed (MCP 1.42, PIP 1.28, DIP 0.47)
    against the thumb lifted into opposition (CMC abduction 1.46, CMC flexion 0.93, MCP -0.04,
    IP 1.02); ring and little half flexed (0.5, 0.5, 0.3) so that their tips rest on a held
    handle as support. It holds a handle whose axis lies about 4 cm above the palm near
    x = 0.10 m between the finger pads and the thumb (found by a search over targets and
    placements on the hammer, ``docs/sim.md``); in free space the tips end 2–5 cm above
    the palm with the thumb crossed under the index and middle.
``power``
    wrap: the four fingers flexed (MCP 1.5, PIP 1.7, DIP 1.2) and the thumb brought over the
    back of the fingers (CMC abduction 0.9, CMC flexion 0.9, MCP 0.6, IP 0.8).

``auto`` — the grasp test's default — is ONE strategy for every object and grasp type, in two
stages decided by touch alone (it is not told the grasp type or the object):

1. *Probe* (the first :data:`AUTO_PROBE_TIME` = 0.15 s of the close):
   :func:`auto_probe_targets` — the wrap targets (every finger MCP and PIP to its upper joint
   limit, abductions 0, the thumb at the power synergy's opposition targets) except that the
   fingertip (DIP) joints only go to :data:`AUTO_PROBE_DIP` (0.47 rad, the precision
   synergy's index DIP), so that the fingertips are not yet curled in when they meet an
   object far from the palm. Measured per object and grasp type in ``docs/sim.md``.
2. *Decide and finish*: at the end of the probe, the set of hand bodies touching the object is
   read (what touch sensors on each segment would report). :func:`auto_second_stage` picks
   ``"precision"`` — switch the servos to the precision synergy's targets for the rest of
   the grasp — when the object is touched only by pads and the thumb's tip: (a) neither the
   palm nor a proximal or middle finger segment touches, and (b) the thumb's distal (tip)
   segment touches. The object then lies between the thumb tip and the fingertips, away
   from the palm. Otherwise the wrap continues: palm or inner finger segments touching (a
   wrap), the thumb not touching yet, or the thumb pressing with its metacarpal/proximal
   segment but not its tip (the thumb lying along the object, as in a wrap of a handle or a
   bottle's head); in this case the servos get the *wrap* targets
   (:func:`closing_targets` ``"auto"``: all finger flexion joints, DIP included, to their
   upper limits) for the rest of the grasp.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from types import MappingProxyType

import numpy as np

FINGERS = ("index", "middle", "ring", "little")

JOINTS: tuple[str, ...] = tuple(
    f"{f}_{j}" for f in FINGERS for j in ("abd", "mcp", "pip", "dip")
) + ("thumb_cmc_abd", "thumb_cmc_flex", "thumb_mcp", "thumb_ip")
"""Finger joints (= servo names) of the hand model, in the model's actuator order."""

FLEXION_JOINTS: tuple[str, ...] = tuple(f"{f}_{j}" for f in FINGERS for j in ("mcp", "pip", "dip"))
THUMB_JOINTS: tuple[str, ...] = JOINTS[-4:]


def _targets(**joint_values: float) -> Mapping[str, float]:
    unknown = set(joint_values) - set(JOINTS)
    if unknown:
        raise ValueError(f"synergy: unknown joints {sorted(unknown)}")
    return MappingProxyType({j: float(joint_values.get(j, 0.0)) for j in JOINTS})


_OPEN = _targets(thumb_cmc_abd=0.0, thumb_cmc_flex=-0.7)

_PRECISION = _targets(
    index_mcp=1.42, index_pip=1.28, index_dip=0.47,
    middle_mcp=1.42, middle_pip=1.28, middle_dip=0.47,
    ring_mcp=0.5, ring_pip=0.5, ring_dip=0.3,
    little_mcp=0.5, little_pip=0.5, little_dip=0.3,
    thumb_cmc_abd=1.46, thumb_cmc_flex=0.93, thumb_mcp=-0.04, thumb_ip=1.02,
)  # fmt: skip

_POWER = _targets(
    index_mcp=1.5, index_pip=1.7, index_dip=1.2,
    middle_mcp=1.5, middle_pip=1.7, middle_dip=1.2,
    ring_mcp=1.5, ring_pip=1.7, ring_dip=1.2,
    little_mcp=1.5, little_pip=1.7, little_dip=1.2,
    thumb_cmc_abd=0.9, thumb_cmc_flex=0.9, thumb_mcp=0.6, thumb_ip=0.8,
)  # fmt: skip

SYNERGIES: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {"open": _OPEN, "precision": _PRECISION, "power": _POWER}
)
"""Named synergies: joint name -> servo target (rad)."""

CLOSING_STRATEGIES = ("auto", "precision", "power")
"""Values accepted by ``evaluate_postures(synergy=...)``."""


def synergy_vector(name: str, joints: Sequence[str] = JOINTS) -> np.ndarray:
    """Servo targets of synergy ``name`` as a vector ordered like ``joints``.

    Parameters
    ----------
    name : str
        ``"open"``, ``"precision"`` or ``"power"``.
    joints : sequence of str
        Joint/servo names giving the order (default: :data:`JOINTS`).

    Returns
    -------
    numpy.ndarray
        Shape ``(len(joints),)``.
    """
    if name not in SYNERGIES:
        raise ValueError(f"synergy: unknown synergy {name!r}; known: {sorted(SYNERGIES)}")
    targets = SYNERGIES[name]
    missing = [j for j in joints if j not in targets]
    if missing:
        raise ValueError(f"joints: not joints of the hand: {missing}")
    return np.array([targets[j] for j in joints], dtype=np.float64)


def closing_targets(name: str, joints: Sequence[str], upper_limits: Sequence[float]) -> np.ndarray:
    """Servo targets of closing strategy ``name`` (``"auto"``, ``"precision"``, ``"power"``).

    Parameters
    ----------
    name : str
        One of :data:`CLOSING_STRATEGIES`.
    joints : sequence of str
        Joint/servo names giving the order.
    upper_limits : sequence of float
        Upper joint limit of each of ``joints`` (rad), from the compiled model; ``"auto"``
        sends every finger flexion joint to it.

    Returns
    -------
    numpy.ndarray
        Shape ``(len(joints),)``.
    """
    if name not in CLOSING_STRATEGIES:
        raise ValueError(
            f"synergy: unknown closing strategy {name!r}; choose from {list(CLOSING_STRATEGIES)}"
        )
    if name != "auto":
        return synergy_vector(name, joints)
    upper = np.asarray(upper_limits, dtype=np.float64)
    if upper.shape != (len(joints),):
        raise ValueError(
            f"upper_limits must have one value per joint ({len(joints)}), got shape {upper.shape}"
        )
    targets = synergy_vector("power", joints)
    flex = np.isin(np.asarray(joints), FLEXION_JOINTS)
    targets[flex] = upper[flex]
    return targets


AUTO_PROBE_TIME = 0.15
"""Duration (s) of the first ("probe") stage of ``auto``, after which the touch decision is made."""

PAD_BODIES: frozenset[str] = frozenset(f"{f}_distal" for f in FINGERS) | {
    "thumb_metacarpal", "thumb_proximal", "thumb_distal"
}  # fmt: skip
"""Hand bodies whose contacts alone may make ``auto`` switch to the pinch (precision) targets."""

AUTO_PROBE_DIP = 0.47
"""Finger DIP target (rad) during the probe stage of ``auto``."""

_INNER_BODIES = frozenset({"palm"} | {f"{f}_{s}" for f in FINGERS for s in ("proximal", "middle")})


def auto_second_stage(touching: Collection[str]) -> str:
    """The closing strategy ``auto`` continues with after its probe stage.

    Parameters
    ----------
    touching : collection of str
        Names of the hand bodies (without the attachment prefix, e.g. ``"index_distal"``,
        ``"palm"``) in contact with the object at the end of the probe stage.

    Returns
    -------
    str
        ``"precision"`` when all touching bodies are in :data:`PAD_BODIES` and one of them is
        ``thumb_distal`` (a pinch between the thumb tip and the finger pads, away from the
        palm); ``"auto"`` (the wrap targets) otherwise.
    """
    bodies = set(touching)
    unknown = bodies - PAD_BODIES - _INNER_BODIES
    if unknown:
        raise ValueError(f"touching: not hand bodies: {sorted(unknown)}")
    return "precision" if "thumb_distal" in bodies and bodies <= PAD_BODIES else "auto"


def auto_probe_targets(joints: Sequence[str], upper_limits: Sequence[float]) -> np.ndarray:
    """Servo targets of the probe stage of ``auto``: the wrap, DIP joints at :data:`AUTO_PROBE_DIP`.

    Parameters
    ----------
    joints : sequence of str
        Joint/servo names giving the order.
    upper_limits : sequence of float
        Upper joint limit of each of ``joints`` (rad), from the compiled model.

    Returns
    -------
    numpy.ndarray
        Shape ``(len(joints),)``.
    """
    targets = closing_targets("auto", joints, upper_limits)
    targets[np.char.endswith(np.asarray(joints, dtype=str), "_dip")] = AUTO_PROBE_DIP
    return targets
