"""Per-posture outcomes of the physical grasp test and their summary (SPEC §7)."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from graspaff.metrics import wilson_interval

REASONS = ("ok", "penetration", "unstable", "no_contact", "slip", "lost_contact")
"""Every value ``GraspResults.reason`` can take (see ``docs/sim.md``)."""


@dataclass(frozen=True)
class GraspResults:
    """Outcome of ``sim.evaluate_postures`` for N postures (all arrays have length N).

    Attributes
    ----------
    object_name : str
        The object tested.
    success : numpy.ndarray of bool
        True when the posture passed all six perturbations.
    reason : numpy.ndarray of str
        ``"ok"`` or the first failed check: ``"penetration"`` (initial hand–object
        penetration > 2 mm), ``"unstable"`` (NaN, a MuJoCo reset or an exploding velocity in
        any of its simulations), ``"no_contact"`` (fewer than 2 hand bodies touching the
        object after closing), ``"slip"`` (in some perturbation the object's centre of mass
        moved >= 2 cm or it turned >= 15° relative to the hand), ``"lost_contact"`` (held
        within tolerance, but fewer than 2 hand bodies touching at the end of some
        perturbation).
    displacement : numpy.ndarray of float
        Worst (over the six perturbations and over time) displacement of the object's centre
        of mass relative to the hand, metres; NaN when no perturbation ran.
    rotation : numpy.ndarray of float
        Worst rotation of the object relative to the hand, radians (from ``|w|``); NaN when no
        perturbation ran.
    n_contact_bodies : numpy.ndarray of int
        Hand bodies touching the object: the minimum over the six perturbations' final states
        when they ran, else the count at the stage where the test stopped (initial placement
        for ``penetration``, after closing for ``no_contact``/``unstable`` in closing).
    penetration : numpy.ndarray of float
        Initial hand–object penetration depth, metres (0 when not touching).
    synergy : numpy.ndarray of str
        The closing strategy used for each posture (``"auto"``, ``"precision"``, ``"power"``).
    """

    object_name: str
    success: np.ndarray
    reason: np.ndarray
    displacement: np.ndarray
    rotation: np.ndarray
    n_contact_bodies: np.ndarray
    penetration: np.ndarray
    synergy: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.success.shape[0])

    def summary(self, confidence: float = 0.95, mask: np.ndarray | None = None) -> dict[str, Any]:
        """Success count and fraction, its Wilson interval and the count of each reason.

        ``mask`` (boolean, one per posture) summarises only those postures, e.g. one grasp
        type or one mixture component.
        """
        keep = np.ones(len(self), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if keep.shape != (len(self),):
            raise ValueError(f"mask: need a boolean array of length {len(self)}, got shape {keep.shape}")
        n = int(np.count_nonzero(keep))
        k = int(np.count_nonzero(self.success[keep]))
        low, high = wilson_interval(k, n, confidence)
        counts = Counter(str(r) for r in self.reason[keep])
        return {
            "object": self.object_name,
            "n": n,
            "n_success": k,
            "success_fraction": k / n if n else float("nan"),
            "confidence": confidence,
            "wilson_low": low,
            "wilson_high": high,
            "reasons": {r: counts.get(r, 0) for r in REASONS},
        }

    @classmethod
    def concatenate(cls, parts: Sequence[GraspResults]) -> GraspResults:
        """The results of several calls on the same object, in order (``meta`` of the first)."""
        if not parts:
            raise ValueError("parts: need at least one GraspResults")
        names = {r.object_name for r in parts}
        if len(names) != 1:
            raise ValueError(f"parts: results of different objects {sorted(names)}")
        arrays = {
            f: np.concatenate([getattr(r, f) for r in parts])
            for f in ("success", "reason", "displacement", "rotation", "n_contact_bodies", "penetration", "synergy")
        }
        return cls(object_name=parts[0].object_name, meta=dict(parts[0].meta), **arrays)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (NaN kept as ``float('nan')``; use :meth:`to_json` for strict JSON)."""
        return {
            "object_name": self.object_name,
            "success": self.success.tolist(),
            "reason": [str(r) for r in self.reason],
            "displacement": self.displacement.tolist(),
            "rotation": self.rotation.tolist(),
            "n_contact_bodies": self.n_contact_bodies.tolist(),
            "penetration": self.penetration.tolist(),
            "synergy": [str(s) for s in self.synergy],
            "meta": dict(self.meta),
            "summary": self.summary(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GraspResults:
        """Inverse of :meth:`to_dict` (the summary is recomputed, not read)."""
        return cls(
            object_name=str(d["object_name"]),
            success=np.asarray(d["success"], dtype=bool),
            reason=np.asarray(d["reason"], dtype=str),
            displacement=np.asarray(d["displacement"], dtype=np.float64),
            rotation=np.asarray(d["rotation"], dtype=np.float64),
            n_contact_bodies=np.asarray(d["n_contact_bodies"], dtype=np.int64),
            penetration=np.asarray(d["penetration"], dtype=np.float64),
            synergy=np.asarray(d["synergy"], dtype=str),
            meta=dict(d.get("meta", {})),
        )

    def to_json(self) -> str:
        """Strict JSON text: NaN becomes ``null``."""
        def clean(x: Any) -> Any:
            if isinstance(x, float) and not np.isfinite(x):
                return None
            if isinstance(x, list):
                return [clean(v) for v in x]
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            return x

        return json.dumps(clean(self.to_dict()))
