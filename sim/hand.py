"""Hand control: grasp synergies as servo targets, and the "auto" closing strategy.

Every finger actuator of a hand (docs/hands.md; :class:`sim.hand_contract.HandSpec`) is a
position servo with a force limit (``forcerange``), so a servo target that lies *beyond* the
contact closes the finger until it touches and then squeezes with (at most) the servo's force
limit: fingers stop on contact. A closing strategy is therefore one target vector held constant
while the fingers close; the joint damping sets how fast they travel (0.2–0.5 s from open to
closed in free space, for the human-like hand).

The synergies of the human-like hand (``models/mjcf/hand/hand.json``, their one source; joint
targets in radians, joints not named are 0):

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

``auto`` — the grasp test's default — is ONE strategy for every object and grasp type, told
neither: it chooses between the two synergies from where the object lies in the open hand at
placement, as a person chooses a pinch or a wrap from what they see before the fingers move.
The grasp test measures the object's *palm clearance* (``sim.placement.palm_clearance``: the
shortest ray from a grid over the palm's skin, along the palm normal, to the object; infinite
when nothing lies over the palm) and :func:`auto_synergy` picks ``"precision"`` when it exceeds
the hand's ``auto_pinch_clearance`` (the object lies out between the fingertips and the thumb, where
a pinch holds it) and ``"power"`` otherwise (the object lies on or just above the palm, where a
wrap closes round it). The whole close then runs with that synergy's targets.

The touch-probe ``auto`` this replaced (when the grasp test came to judge the grasp that was
placed) closed with the wrap for 0.15 s and switched to the pinch only if, by then, the thumb's
tip and finger pads alone touched: on the retuned teacher the thumb had not arrived yet on the
hammer pinch (0/16 held, own synergy 12/16), and the wrap's curl carried the fingertips past a
plate's rim (1/16, own 13/16). Measured per family in ``docs/sim.md``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sim.hand_contract import CLOSING_SYNERGIES, DEFAULT_HAND, HandSpec, get_hand

CLOSING_STRATEGIES = ("auto", *CLOSING_SYNERGIES)
"""Values accepted by ``evaluate_postures(synergy=...)``."""


def synergy_vector(name: str, joints: Sequence[str] | None = None, hand: HandSpec | str = DEFAULT_HAND) -> np.ndarray:
    """Servo targets of ``hand``'s synergy ``name`` as a vector ordered like ``joints``.

    Parameters
    ----------
    name : str
        ``"open"``, ``"precision"`` or ``"power"``.
    joints : sequence of str, optional
        Actuator names giving the order (default: the hand's ``actuators``).
    hand : HandSpec, str or path-like
        The hand (:func:`sim.hand_contract.get_hand`), default the human-like hand.

    Returns
    -------
    numpy.ndarray
        Shape ``(len(joints),)``.
    """
    spec = get_hand(hand)
    targets = spec.synergy(name)
    order = spec.actuators if joints is None else tuple(joints)
    missing = [j for j in order if j not in targets]
    if missing:
        raise ValueError(f"joints: not actuators of hand {spec.name!r}: {missing}")
    return np.array([targets[j] for j in order], dtype=np.float64)


def auto_synergy(palm_clearance: float, hand: HandSpec | str = DEFAULT_HAND) -> str:
    """The synergy ``auto`` closes with, from the object's palm clearance at placement.

    The human-like hand's threshold (``auto_pinch_clearance``, 20 mm) was measured on 400
    noise-free postures of every teacher family (``docs/sim.md``): the power families' objects
    lie within 14 mm of the palm (the spoon's handle end and the plate's hollow underside are the
    farthest; 25 of the 400 hammer wraps, frames that the teacher's rest on the object backed off
    2–3 cm from the head, lie farther), the precision families' at least 39 mm above it or beyond
    the palm's end, except the spray bottle's neck pinch (0–25 mm: the palm behind the neck).

    Parameters
    ----------
    palm_clearance : float
        Shortest distance (m) along the palm normal from the palm's skin to the object, ``inf``
        when nothing lies over the palm (``sim.placement.palm_clearance``).
    hand : HandSpec, str or path-like
        The hand whose ``auto_pinch_clearance`` decides, default the human-like hand.

    Returns
    -------
    str
        ``"precision"`` when ``palm_clearance`` exceeds the hand's ``auto_pinch_clearance``,
        ``"power"`` otherwise.
    """
    clearance = float(palm_clearance)
    if np.isnan(clearance) or clearance < 0.0:
        raise ValueError(f"palm_clearance: must be a distance >= 0 (m), got {palm_clearance!r}")
    return "precision" if clearance > get_hand(hand).auto_pinch_clearance else "power"
