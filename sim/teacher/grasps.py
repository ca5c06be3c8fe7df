"""Canonical grasps: one parametric family of hand poses per object and grasp type.

A family is built around its **grasp reference point** (the handle-axis point, the neck
centre, the plate centre, ...).  At the family's nominal pose the hand frame has orientation
``obj_R_hand0`` and the reference point sits at ``hand_s0`` in the hand frame (docs/spec.md §2: the
hand-to-reference offset ``hand_s``).  A demonstration frame is the nominal pose moved by the
teacher's variability (:mod:`sim.teacher.variability`):

* ``theta``: rotation of the whole grasp about the family's ``axis`` (through
  ``axis_point``): all the way round for girdle families, a few degrees for Watson ones;
* ``u``: position of the reference point along the grasped part, ``ref0 + u * ref_dir``,
  with ``u`` in the family's ``band``;
* ``roll`` / ``tilt``: wrist rotations about the hand's x / y axes (per family), pivoting
  about the wrist (the hand frame's origin, ``docs/mjcf_conventions.md``), as a person's
  hand turns on the forearm: the fingers swing over the object by about ``|hand_s0| * angle``
  (2-4 mm at 2 deg), so the true offset varies from frame to frame;
* ``aperture``: a hand-frame shift of the hand relative to the reference point (how far the
  palm sits from the object, where the fingers land).

So, per frame, with ``W = R(roll_axis, roll) R(tilt_axis, tilt)``::

    obj_ref    = axis_point + R_axis(theta) (ref0 + u ref_dir - axis_point)
    obj_R_hand = R_axis(theta) obj_R_hand0 W
    hand_s     = W^T hand_s0 + aperture
    obj_p_hand = obj_ref - obj_R_hand hand_s      (the wrist stays where W = I puts it)

and ``obj_ref = obj_p_hand + obj_R_hand hand_s`` holds exactly (docs/spec.md §3's ``y = R s + x``).

Geometry: the hand frame (``docs/mjcf_conventions.md``) has its origin at the wrist end
of the palm on the palmar skin, +z out of the palm, +x toward the middle knuckle, +y toward
the little finger (thumb on -y).  The numbers below are placements of hand-frame landmarks
(the palm's power-wrap line, the precision pinch point of ``sim.hand``) on object features
whose dimensions come from ``sim.objects``, or known-good postures, settled into their own
grasp and tuned against the physical grasp test (``sim.teacher.calibration.retune_family``;
procedure and table in ``docs/teacher.md``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from graspaff.rotations import canonicalize, geodesic_angle
from sim.objects import OBJECTS, Kind, get_object
from sim.teacher.variability import Sweep, Variability

__all__ = [
    "GraspFamily",
    "FamilyPoses",
    "PALM_WRAP_X",
    "PINCH_POINT",
    "THIN_PINCH_POINT",
    "grasp_families",
    "grasp_family",
    "rest_on_object",
]

#: Hand-frame x of the line across the palm on which a power wrap lays a cylinder
#: (mjcf_conventions.md: "x = 0.05-0.07"); the fingers start at x = 0.088.
PALM_WRAP_X = 0.06
#: Hand-frame point where thumb, index and middle tips meet in the precision synergy
#: (sim.hand: "about (0.10, -0.019, 0.055)"): fingertips close on it along the hand's x axis,
#: thumb from -x, fingers from +x.
PINCH_POINT = (0.10, -0.019, 0.055)
#: Hand-frame point where the precision synergy's thumb tip crosses the middle fingertip's path
#: when the hand closes on nothing (measured: the thumb tip passes the index tip 10 mm away at
#: best, and overlaps the middle tip by 5 mm about here, 0.3-0.4 s into the close): the pinch
#: point of a part only millimetres thick (the spoon's handle, the plate's rim).
THIN_PINCH_POINT = (0.063, -0.010, 0.049)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _frame(x_axis, z_axis) -> np.ndarray:
    """obj_R_hand whose hand x and z axes point along the given object-frame directions."""
    z = _unit(z_axis)
    x = _unit(np.asarray(x_axis, float) - np.dot(x_axis, z) * z)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True)
class FamilyPoses:
    """Poses of a family along a sweep (all in the object frame except ``hand_s``)."""

    obj_p_hand: np.ndarray
    obj_q_hand: np.ndarray
    obj_ref_points: np.ndarray
    hand_s: np.ndarray


@dataclass(frozen=True)
class GraspFamily:
    """One grasp type of one object as a parametric family of hand poses (see module doc).

    Attributes
    ----------
    object_name, name, kind, synergy, description
        Identity; ``kind`` is the orientation kind of docs/spec.md §5 (``"watson"`` or ``"girdle"``), ``synergy`` the hand
        synergy that closes it (``"precision"`` or ``"power"``).
    axis, axis_point
        Rotation axis of ``theta`` (unit, object frame) and a point on it.
    ref0, ref_dir, band
        Reference point at ``u = 0`` and ``theta = 0``, unit direction along the part, and
        the (lo, hi) range of ``u`` in metres.
    obj_R_hand0, hand_s0
        Nominal hand orientation at ``theta = 0`` and nominal hand-frame offset.
    """

    object_name: str
    name: str
    kind: Kind
    synergy: str
    description: str
    axis: np.ndarray
    axis_point: np.ndarray
    ref0: np.ndarray
    ref_dir: np.ndarray
    band: tuple[float, float]
    obj_R_hand0: np.ndarray
    hand_s0: np.ndarray
    roll_axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    tilt_axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))

    @property
    def girdle(self) -> bool:
        return self.kind == "girdle"

    def poses(
        self,
        theta: np.ndarray,
        u: np.ndarray,
        roll: np.ndarray,
        tilt: np.ndarray,
        aperture: np.ndarray,
    ) -> FamilyPoses:
        """Poses for per-frame parameters (arrays of one length N; ``aperture`` (N, 3))."""
        theta, u, roll, tilt = (np.atleast_1d(np.asarray(a, float)) for a in (theta, u, roll, tilt))
        aperture = np.atleast_2d(np.asarray(aperture, float))
        n = theta.shape[0]
        if not (u.shape == roll.shape == tilt.shape == (n,) and aperture.shape == (n, 3)):
            raise ValueError(
                "theta, u, roll, tilt, aperture: need shapes (N,), (N,), (N,), (N,), (N, 3); got "
                f"{theta.shape}, {u.shape}, {roll.shape}, {tilt.shape}, {aperture.shape}"
            )
        R_ax = Rotation.from_rotvec(theta[:, None] * self.axis)
        ref_local = self.ref0 + u[:, None] * self.ref_dir - self.axis_point
        obj_ref = self.axis_point + R_ax.apply(ref_local)
        wrist = Rotation.from_rotvec(roll[:, None] * self.roll_axis) * Rotation.from_rotvec(
            tilt[:, None] * self.tilt_axis
        )
        R = R_ax * Rotation.from_matrix(self.obj_R_hand0) * wrist
        hand_s = wrist.inv().apply(np.array(self.hand_s0)) + aperture
        obj_p_hand = obj_ref - R.apply(hand_s)
        return FamilyPoses(
            obj_p_hand=obj_p_hand,
            obj_q_hand=canonicalize(R.as_quat(scalar_first=True)),
            obj_ref_points=obj_ref,
            hand_s=hand_s,
        )

    def sweep_poses(self, sweep: Sweep) -> FamilyPoses:
        """The teacher's frames of a :class:`~sim.teacher.variability.Sweep`: :meth:`poses`
        resting on the object (:func:`rest_on_object`)."""
        return rest_on_object(self.object_name, self.poses(sweep.theta, sweep.u, sweep.roll, sweep.tilt, sweep.aperture))

    def nominal(self, n_theta: int = 1, u: float | None = None) -> FamilyPoses:
        """The variability-free poses at ``n_theta`` evenly spaced approach angles (girdle) or
        the single mode (Watson), at band position ``u`` (default: the band's middle)."""
        u = 0.5 * (self.band[0] + self.band[1]) if u is None else float(u)
        theta = np.linspace(0.0, 2.0 * np.pi, n_theta, endpoint=False) if self.girdle else np.zeros(1)
        m = theta.shape[0]
        return self.poses(theta, np.full(m, u), np.zeros(m), np.zeros(m), np.zeros((m, 3)))

    def pose_parameters(
        self, obj_p_hand, obj_q_hand, variability: Variability = Variability()
    ) -> dict[str, float]:
        """Family parameters that best reproduce one posture (how a fixture sits in the family).

        Least squares over (theta, u, roll, tilt, aperture) with ``u`` bounded to the band;
        residuals are the position error in mm, the orientation error in units of 0.1 deg, and
        a weak pull of every wobble parameter toward 0 in units of its ``variability``
        standard deviation (so the answer is unique).

        Returns
        -------
        dict
            ``theta``, ``u``, ``roll``, ``tilt``, ``aperture`` (3-list), ``z_max`` (largest
            |parameter| / standard deviation over the wobbles; for girdle families theta is
            free), ``position_error`` (m) and ``angle_error`` (rad).
        """
        p = np.asarray(obj_p_hand, float).reshape(3)
        q = np.asarray(obj_q_hand, float).reshape(4)
        target = Rotation.from_quat(q, scalar_first=True)
        # Work in units of the teacher's standard deviations (well scaled for the solver);
        # theta of a girdle family is free (radians), u in half-band units.
        sd = np.array(
            [
                1.0 if self.girdle else np.radians(variability.approach_sd_deg),
                np.radians(variability.roll_sd_deg),
                np.radians(variability.tilt_sd_deg),
                *variability.aperture_sd_m,
            ]
        )
        sd = np.where(sd > 0, sd, 1e-6)
        lo, hi = self.band
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)

        def unpack(z):
            x = z[[0, 2, 3, 4, 5, 6]] * sd
            return x[0], mid + half * z[1], x[1], x[2], x[3:6]

        def residual(z):
            th, u, ro, ti, ap = unpack(z)
            poses = self.poses([th], [u], [ro], [ti], ap[None])
            dp = (poses.obj_p_hand[0] - p) / 1e-3
            dq = (target.inv() * Rotation.from_quat(poses.obj_q_hand[0], scalar_first=True)).as_rotvec()
            wob = 0.05 * (z[2:] if self.girdle else z[[0, 2, 3, 4, 5, 6]])
            return np.concatenate([dp, dq / np.radians(0.1), wob])

        z0 = np.zeros(7)
        if self.girdle:  # start from the best of a coarse scan of the approach angle
            scan = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
            m = scan.size
            cand = self.poses(scan, np.full(m, mid), np.zeros(m), np.zeros(m), np.zeros((m, 3)))
            cost = np.linalg.norm(cand.obj_p_hand - p, axis=1) / 1e-3 + geodesic_angle(
                cand.obj_q_hand, np.broadcast_to(q, (m, 4))
            ) / np.radians(0.1)
            z0[0] = scan[np.argmin(cost)]
        lb = np.full(7, -np.inf)
        ub = np.full(7, np.inf)
        lb[1], ub[1] = (-1.0, 1.0) if half > 0 else (-1e-12, 1e-12)
        z = least_squares(residual, z0, bounds=(lb, ub), max_nfev=300).x
        th, u, ro, ti, ap = unpack(z)
        poses = self.poses([th], [u], [ro], [ti], ap[None])
        wobble = np.abs(z[2:] if self.girdle else z[[0, 2, 3, 4, 5, 6]])
        return {
            "theta": float(np.mod(th, 2 * np.pi)) if self.girdle else float(th),
            "u": float(u),
            "roll": float(ro),
            "tilt": float(ti),
            "aperture": [float(a) for a in ap],
            "z_max": float(wobble.max()),
            "position_error": float(np.linalg.norm(poses.obj_p_hand[0] - p)),
            "angle_error": float(geodesic_angle(poses.obj_q_hand[0], q)),
        }


def rest_on_object(object_name: str, poses: FamilyPoses) -> FamilyPoses:
    """The poses with every hand that would start inside the object moved back along its palm
    normal (−z) until the open hand clears it (``sim.placement.back_off``, 1 mm steps).

    The wobbles are kinematic and would put some frames' palms or fingertips into the object
    (a wrist tilt of 2 deg swings a palm resting on a handle 2 mm into it); a person's hand rests
    on the object instead, and a tracker never records it inside. The reference point stays
    where it is, so the true offset grows by the back-off: ``hand_s += d e_z``.
    """
    from sim.placement import back_off

    placed, offsets = back_off(object_name, poses.obj_p_hand, poses.obj_q_hand)
    if not offsets.any():
        return poses
    return FamilyPoses(
        obj_p_hand=placed,
        obj_q_hand=poses.obj_q_hand,
        obj_ref_points=poses.obj_ref_points,
        hand_s=poses.hand_s + offsets[:, None] * np.array([0.0, 0.0, 1.0]),
    )


_X, _Y, _Z = np.eye(3)


# Each entry: the family's nominal pose as numbers (hand x and z axes in the object frame,
# hand_s0), the outcome of sim.teacher.calibration.retune_family; the comment names its start
# (a hand landmark on an object feature, or a known-good posture) and the held-out type-true
# success of each stage (docs/teacher.md, "Grasp families").


def _hammer() -> list[dict]:
    d = OBJECTS["hammer"].dims
    axis = dict(axis=_Z, axis_point=np.zeros(3), ref0=np.zeros(3), ref_dir=_Z)
    return [
        dict(
            name="precision",
            synergy="precision",
            # Fingertip pinch across the handle just below the centre of mass, thumb toward
            # the butt. Start: the known-good pinch fixture (handle axis near PINCH_POINT);
            # tuned three times, the last on the band 0.235-0.255 (68.8 -> 89.6 % held out).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip; tuning seeds 10 and 11 at 2 ms, held out on seed
            # 99): from that family (85.4 % held out) settled (14.6 %) and tuned twice (99.0 %).
            obj_R_hand0=_frame(x_axis=(-0.86018, -0.48208, -0.1664), z_axis=(-0.47654, 0.87599, -0.07446)),
            hand_s0=np.array([0.11407, 0.00575, 0.03568]),
            band=(d["precision_band_min"], d["precision_band_max"]),
            **axis,
        ),
        dict(
            name="power",
            synergy="power",
            # The handle across the palm, diagonally as people hold a hammer, thumb toward the
            # head. Start: the handle on the palm at PALM_WRAP_X (axis r + 1 mm above the skin)
            # with the former correction; settled (41.7 % held out) and tuned (95.8 %).
            obj_R_hand0=_frame(x_axis=(0.35273, 0.70826, 0.61152), z_axis=(-0.86991, 0.48897, -0.06456)),
            hand_s0=np.array([0.05370, 0.00433, 0.00853]),
            band=(d["power_band_min"], d["power_band_max"]),
            **axis,
        ),
    ]


def _spray_bottle() -> list[dict]:
    d = OBJECTS["spray_bottle"].dims
    neck_lo = d["body_height"] + d["shoulder_height"]
    head_lo = neck_lo + d["neck_height"]
    neck_c = np.array([0.0, 0.0, neck_lo + 0.5 * d["neck_height"]])
    head_c = np.array([0.5 * d["head_length"] - d["head_back"], 0.0, head_lo + 0.5 * d["head_height"]])
    base_c = np.array([0.0, 0.0, 0.3 * d["body_height"]])
    axis = dict(axis=_Z, axis_point=np.zeros(3), ref_dir=_Z)
    # Flat-faced contact (the head's side on the palm): the wrist wobbles about the approach
    # axis and the head's long axis, not into the face.
    flat = dict(roll_axis=_Z, tilt_axis=_Y)
    return [
        dict(
            name="trigger_power",
            synergy="power",
            # Palm beside the neck on the bottle's right facing +y, thumb up on the head's back,
            # fingers forward round the front: the index hooks over the trigger's front face,
            # ring and little round the neck below it. Start: the known-good posture (35.4 %
            # held out). Tuned in small steps (candidates 5 degrees / 3 mm SD, then 2.5 / 1.5,
            # 3 / 2 and 1.5 / 1; the wide search, 95.8 %, moved the middle finger onto the
            # trigger): 16 degrees and 8 mm from the start in all, 85.4 % held out, and the index
            # tip on the trigger in every trial (tests/sim/teacher/test_physics.py).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip; tuning seeds 10 and 11 at 2 ms, held out on seed
            # 99; small steps, --local): from that family (11.5 % held out) settled (0.0 %) and tuned
            # twice (87.5 %). Even the small steps hold best with the middle finger on the trigger and
            # the index on the head (4 of 8 closes with the index there): moved 8 mm down the neck,
            # the index is on the trigger in 8 of 8 and 69 % hold type-true (48 held-out draws; the
            # tuned pose 83 % on the same draws, 3 mm down 83 % with 4 of 8, 5 mm 77 % with 5 of 8).
            obj_R_hand0=_frame(x_axis=(0.97163, 0.00265, 0.23648), z_axis=(0.04491, 0.97968, -0.19549)),
            ref0=neck_c + np.array([0.0, 0.0, -0.008]),
            hand_s0=np.array([0.06665, -0.00962, 0.0196]),
            band=(-0.004, 0.004),
            **axis,
        ),
        dict(
            name="neck_precision",
            synergy="precision",
            # Fingertips round the neck from behind, palm facing +x: the known-good posture of
            # the former test with the palm 1 mm further off the neck. The tips pinch the
            # neck's lower part, 2.25 cm above the shoulder, below the trigger. Not retuned:
            # 6.3 % held out; settling it, and a start from the hammer's pinch, gave 0 %
            # (a two-finger pinch 11 cm above the centre of mass of a 0.5 kg bottle cannot resist
            # the push with a human grip: docs/sim.md, "The corrected test: where it stands").
            obj_R_hand0=_frame(x_axis=(-0.08096, -0.99338, 0.08145), z_axis=(0.96515, -0.09854, -0.24245)),
            ref0=np.array([0.0, 0.0, neck_lo + 0.0225]),
            hand_s0=np.array([0.08429, -0.02602, 0.03786]),
            band=(-0.004, 0.004),
            **axis,
        ),
        dict(
            name="top_left",
            synergy="power",
            # Palm on the head's left face (hand on +y, facing -y), fingers up over the top.
            # Start: the tuned top_right grasp turned 180 deg about the head's vertical axis
            # (77.1 % held out; the former family: 0 %); tuned twice (83.3 %).
            # Retuned for the test of issue 20 (as top_right): from that family (62.5 % held out)
            # settled (50.0 %) and tuned twice (55.2 %, 62.5 %), so it stays as it was. Its slips
            # swing the bottle about the grip: 3-7 deg in the settle, 6-8 deg in the push away from
            # the palm, 20 mm at the centre of mass 17 cm below (docs/teacher.md).
            obj_R_hand0=_frame(x_axis=(-0.36265, -0.21127, 0.90766), z_axis=(0.45500, -0.89013, -0.02539)),
            ref0=head_c,
            hand_s0=np.array([0.06189, -0.01496, 0.00794]),
            band=(-0.003, 0.003),
            **flat,
            **axis,
        ),
        dict(
            name="top_right",
            synergy="power",
            # Palm on the head's right face (hand on -y, facing +y), fingers up over the top.
            # Start: the former family (0 % held out); settled (2.1 %) and tuned twice
            # (72.9 %); a third pass found nothing better (still below the 80 % per-type criterion).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip; tuning seeds 10 and 11 at 2 ms, held out on seed
            # 99): from that family (46.9 % held out) settled (27.1 %) and tuned twice (60.4 %).
            # A second round from there (settled 43.8 %, tuned twice 63.5 % and 57.3 %) is not kept:
            # its 3 points held out are within the noise of 96 draws, and it held 58 of the
            # calibration's 100 postures against this family's 73 (docs/teacher.md).
            obj_R_hand0=_frame(x_axis=(0.46158, 0.23036, 0.85666), z_axis=(-0.39949, 0.91621, -0.03113)),
            ref0=head_c,
            hand_s0=np.array([0.05774, -0.01411, 0.00255]),
            band=(-0.003, 0.003),
            **flat,
            **axis,
        ),
        dict(
            name="base_front",
            synergy="power",
            # Palm on the body near the base from the front, body axis across the palm,
            # turned up the body. Start: the known-good posture (81.3 % held out); tuned
            # (93.8 %).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip; tuning seeds 10 and 11 at 2 ms, held out on seed
            # 99): from that family (76.0 % held out) settled (12.5 %) and tuned once (99.0 %).
            obj_R_hand0=_frame(x_axis=(-0.0536, 0.73949, 0.67103), z_axis=(-0.95883, 0.14957, -0.24141)),
            ref0=base_c,
            hand_s0=np.array([0.03745, -0.01434, 0.03788]),
            band=(-0.01, 0.01),
            **axis,
        ),
        dict(
            name="base_back",
            synergy="power",
            # The same from behind. Start: the known-good posture (58.3 % held out); tuned
            # (93.8 %).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip; tuning seeds 10 and 11 at 2 ms, held out on seed
            # 99): from that family (85.4 % held out, 10 of 96 holding as pinches) settled (2.1 %) and
            # tuned once (96.9 %).
            obj_R_hand0=_frame(x_axis=(0.07266, -0.8282, 0.55571), z_axis=(0.98456, -0.02939, -0.17254)),
            ref0=base_c,
            hand_s0=np.array([0.04466, -0.00852, 0.03807]),
            band=(-0.01, 0.01),
            **axis,
        ),
    ]


def _plate() -> list[dict]:
    d = OBJECTS["plate"].dims
    centre = np.array([0.0, 0.0, 0.5 * d["height"]])
    axis = dict(axis=_Z, axis_point=np.zeros(3), ref0=centre, ref_dir=_X)
    return [
        dict(
            name="rim",
            synergy="precision",
            # Rim pinch at theta = 0 on the +x edge: palm facing the centre, fingers pointing
            # down so that the pinch closes vertically (thumb above the rim, fingertips below).
            # Start: THIN_PINCH_POINT on the middle of the rim (0 % held out); settled (37.5 %)
            # and tuned twice (81.3 %). Retuned for the test of issue 20 (the guarded close, a hold
            # of 1000 N/m over the object's extent with 10 N*s/m, the followed grip, the paper plate;
            # tuning seeds 10 and 11 at 2 ms, held out on seed 99): from that family (34.4 % held
            # out) settled (64.6 %) and tuned once (95.8 %).
            obj_R_hand0=_frame(x_axis=(-0.30749, 0.08395, -0.94784), z_axis=(-0.9453, -0.14096, 0.29418)),
            hand_s0=np.array([0.09854, 0.00133, 0.14839]),
            band=(0.0, 0.0),
            **axis,
        ),
        dict(
            name="palm",
            synergy="power",
            # Resting on the palm: palm up under the plate, fingers pointing out past the edge
            # and curling up round the rim (the plate lies on the palm, held by the fingers).
            # Start: the known-good posture of the former test (0 % held out); settled (0 %)
            # and tuned (100 %).
            obj_R_hand0=_frame(x_axis=(-0.59545, -0.63540, 0.49163), z_axis=(0.11209, 0.54025, 0.83401)),
            hand_s0=np.array([-0.02081, -0.04070, 0.03975]),
            band=(0.0, 0.0),
            roll_axis=_Z,
            **axis,
        ),
    ]


def _spoon() -> list[dict]:
    axis = dict(axis=_Z, axis_point=np.zeros(3), ref0=np.zeros(3), ref_dir=_Z)
    return [
        dict(
            name="side",
            synergy="precision",
            # Pencil-like pinch across the handle's thickness, the hand beside the handle
            # (on its -y side, palm facing +y), fingers along -x. Start: THIN_PINCH_POINT on the
            # handle's centre line (41.7 % held out); settled (83.3 %) and tuned (97.9 %).
            obj_R_hand0=_frame(x_axis=(-0.96648, 0.17700, -0.18597), z_axis=(0.16016, 0.98180, 0.10206)),
            hand_s0=np.array([0.05351, -0.01006, 0.05161]),
            band=(0.06, 0.08),
            **axis,
        ),
        dict(
            name="behind",
            synergy="precision",
            # Fingertips across the handle's width from behind (the bowl's convex, -x side,
            # palm facing +x). Start: the hand-frame point (0.060, -0.015, 0.050), between the
            # thumb-index and thumb-middle crossings, on the centre line (45.8 % held out);
            # settled (37.5 %) and tuned (100 %).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip, the plastic spoon; tuning seeds 10 and 11 at 2 ms,
            # held out on seed 99): from that family (76.0 % held out), the best stage 94.8 %.
            obj_R_hand0=_frame(x_axis=(0.04845, -0.97953, 0.1954), z_axis=(0.92247, -0.03114, -0.38482)),
            hand_s0=np.array([0.03914, -0.02698, 0.04748]),
            band=(0.06, 0.08),
            **axis,
        ),
        dict(
            name="tip",
            synergy="power",
            # Fist round the handle's end, the handle across the palm, bowl up past the thumb
            # (stirring). Start: the known-good posture with the palm 1 mm further off the
            # handle, held by palm and thumb metacarpal alone (0 % type-true held out); settled
            # (0 %) and tuned twice (83.3 %, closing as a wrap).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip, the plastic spoon; tuning seeds 10 and 11 at 2 ms,
            # held out on seed 99): from that family (54.2 % held out) settled (75.0 %) and tuned once
            # (100.0 %).
            obj_R_hand0=_frame(x_axis=(-0.31347, 0.88688, -0.33939), z_axis=(0.94954, 0.28863, -0.12278)),
            hand_s0=np.array([0.07351, -0.0042, -0.009]),
            band=(0.035, 0.05),
            **axis,
        ),
    ]


def _hammer_handle() -> list[dict]:
    d = OBJECTS["hammer_handle"].dims
    axis = dict(axis=_Z, axis_point=np.zeros(3), ref0=np.zeros(3), ref_dir=_Z)
    return [
        dict(
            name="precision",
            synergy="precision",
            # Fingertip pinch across the handle. Start: the hammer's pinch (52.1 % held out on
            # the bare handle); settled (74.0 %) and tuned with INDEPENDENT_DRAWS, LOCAL_PASSES
            # (97.9 %).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip; tuning seeds 10 and 11 at 2 ms, held out on seed
            # 99): from that family (86.5 % held out) settled (87.5 %) and tuned once (100.0 %).
            obj_R_hand0=_frame(x_axis=(-0.86865, -0.47283, -0.1479), z_axis=(-0.33191, 0.77706, -0.5348)),
            hand_s0=np.array([0.10906, 0.00953, 0.04369]),
            band=(d["precision_band_min"], d["precision_band_max"]),
            **axis,
        ),
        dict(
            name="power",
            synergy="power",
            # The handle across the palm as on the hammer. Start: the hammer's wrap (32.3 %
            # held out on the bare handle: its 0.15 kg take a 10 N grip, which leaves the handle
            # 1 mm off the palm, closing as a pinch); settled (79.2 %) and tuned with
            # INDEPENDENT_DRAWS, LOCAL_PASSES (91.7 %).
            # Retuned for the test of issue 20 (the guarded close, a hold of 1000 N/m over the object's
            # extent with 10 N*s/m, the followed grip; tuning seeds 10 and 11 at 2 ms, held out on seed
            # 99): from that family (94.8 % held out) settled (82.3 %) and tuned once (96.9 %).
            obj_R_hand0=_frame(x_axis=(0.38903, 0.78367, 0.48428), z_axis=(-0.90886, 0.41234, 0.06285)),
            hand_s0=np.array([0.07123, 0.00968, 0.01212]),
            band=(d["power_band_min"], d["power_band_max"]),
            **axis,
        ),
    ]


_BUILDERS = {
    "hammer": _hammer,
    "spray_bottle": _spray_bottle,
    "plate": _plate,
    "spoon": _spoon,
    "hammer_handle": _hammer_handle,
}


@functools.cache
def grasp_families(object_name: str) -> Mapping[str, GraspFamily]:
    """All grasp families of an object, keyed and ordered like ``ObjectSpec.grasp_names``."""
    spec = get_object(object_name)
    built = {entry["name"]: entry for entry in _BUILDERS[spec.name]()}
    if tuple(built) != spec.grasp_names:
        raise RuntimeError(f"grasp families of {spec.name} {tuple(built)} != {spec.grasp_names}")
    out = {}
    for g in spec.grasp_types:
        e = dict(built[g.name])
        for key in ("axis", "axis_point", "ref0", "ref_dir", "obj_R_hand0", "hand_s0", "roll_axis", "tilt_axis"):
            if key not in e:
                continue
            e[key] = np.array(e[key], dtype=float)
            e[key].setflags(write=False)
        out[g.name] = GraspFamily(
            object_name=spec.name, kind=g.kind, description=g.description, **e
        )
    return MappingProxyType(out)


def grasp_family(object_name: str, grasp_name: str) -> GraspFamily:
    """One family; unknown names raise ``ValueError`` listing the known ones."""
    fams = grasp_families(object_name)
    if grasp_name not in fams:
        raise ValueError(
            f"grasp_name: {grasp_name!r} is not a grasp type of {object_name}; known: {list(fams)}"
        )
    return fams[grasp_name]
