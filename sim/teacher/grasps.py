"""Canonical grasps: one parametric family of hand poses per object and grasp type.

A family is built around its **grasp reference point** (the handle-axis point, the neck
centre, the plate centre, ...).  At the family's nominal pose the hand frame has orientation
``obj_R_hand0`` and the reference point sits at ``hand_s0`` in the hand frame (SPEC §2: the
hand-to-reference offset ``hand_s``).  A demonstration frame is the nominal pose moved by the
teacher's variability (:mod:`sim.teacher.variability`):

* ``theta``: rotation of the whole grasp about the family's ``axis`` (through
  ``axis_point``): all the way round for girdle families, a few degrees for Watson ones;
* ``u``: position of the reference point along the grasped part, ``ref0 + u * ref_dir``,
  with ``u`` in the family's ``band``;
* ``roll`` / ``tilt``: wrist rotations about the hand's x / y axes, about the reference
  point (the hand pivots on the object);
* ``aperture``: a hand-frame shift of the hand relative to the reference point.

So, per frame::

    obj_ref    = axis_point + R_axis(theta) (ref0 + u ref_dir - axis_point)
    obj_R_hand = R_axis(theta) obj_R_hand0 R_x(roll) R_y(tilt)
    hand_s     = hand_s0 + aperture
    obj_p_hand = obj_ref - obj_R_hand hand_s

and ``obj_ref = obj_p_hand + obj_R_hand hand_s`` holds exactly (SPEC §3's ``y = R s + x``).

Geometry: the hand frame (``docs/mjcf_conventions.md``) has its origin at the wrist end
of the palm on the palmar skin, +z out of the palm, +x toward the middle knuckle, +y toward
the little finger (thumb on -y).  The numbers below are placements of hand-frame landmarks
(the palm's power-wrap line, the precision pinch point of ``sim.hand``) on object features
whose dimensions come from ``sim.objects``; they were tuned against the physical grasp test
(``sim.teacher.calibration.tune_family``; table in ``docs/teacher.md``).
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
    "grasp_families",
    "grasp_family",
]

#: Hand-frame x of the line across the palm on which a power wrap lays a cylinder
#: (mjcf_conventions.md: "x = 0.05-0.07"); the fingers start at x = 0.088.
PALM_WRAP_X = 0.06
#: Hand-frame point where thumb, index and middle tips meet in the precision synergy
#: (sim.hand: "about (0.10, -0.019, 0.055)"): fingertips close on it along the hand's x axis,
#: thumb from -x, fingers from +x.
PINCH_POINT = (0.10, -0.019, 0.055)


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
        Identity; ``kind`` is the orientation kind of SPEC §5 (``"watson"`` or ``"girdle"``), ``synergy`` the hand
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
        hand_s = self.hand_s0 + aperture
        obj_p_hand = obj_ref - R.apply(hand_s)
        return FamilyPoses(
            obj_p_hand=obj_p_hand,
            obj_q_hand=canonicalize(R.as_quat(scalar_first=True)),
            obj_ref_points=obj_ref,
            hand_s=hand_s,
        )

    def sweep_poses(self, sweep: Sweep) -> FamilyPoses:
        """:meth:`poses` of every frame of a :class:`~sim.teacher.variability.Sweep`."""
        return self.poses(sweep.theta, sweep.u, sweep.roll, sweep.tilt, sweep.aperture)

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


def _place(obj_R_hand: np.ndarray, hand_point, obj_point, obj_ref) -> np.ndarray:
    """hand_s0 such that the hand-frame landmark ``hand_point`` lands on ``obj_point``."""
    obj_p_hand = np.asarray(obj_point, float) - obj_R_hand @ np.asarray(hand_point, float)
    return obj_R_hand.T @ (np.asarray(obj_ref, float) - obj_p_hand)


_X, _Y, _Z = np.eye(3)


def _tuned(obj_R_hand: np.ndarray, rotvec_deg) -> np.ndarray:
    """A geometric orientation followed by a hand-side correction found against physics."""
    return obj_R_hand @ Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()


# Each entry: the geometric construction (hand landmark on an object feature), then the
# correction (rotation about the hand's own axes in degrees, shift of hand_s0 in metres) that
# sim.teacher.calibration.tune_family found to keep the posture holding under the teacher's
# variability (the corrections stay within ~30 deg and ~3 cm of the construction), or the
# known-good posture of tests/sim/fixtures/known_good/ where a family built on it held as well.


def _hammer() -> list[dict]:
    d = OBJECTS["hammer"].dims
    r = d["handle_radius"]
    # Palm facing the handle axis from +x at theta = 0, handle across the palm (hand y),
    # thumb toward the head (hand -y = object +z).
    R = _frame(x_axis=_Y, z_axis=-_X)
    axis = dict(axis=_Z, axis_point=np.zeros(3), ref0=np.zeros(3), ref_dir=_Z)
    return [
        dict(
            name="precision",
            synergy="precision",
            # The handle through the pinch point, fingertips closing across it.
            obj_R_hand0=_tuned(R, (-9.64, 9.98, -20.59)),
            hand_s0=np.array(PINCH_POINT) + (-0.0112, 0.001, -0.0129),
            band=(d["precision_band_min"], d["precision_band_max"]),
            **axis,
        ),
        dict(
            name="power",
            synergy="power",
            # The handle lies on the palm (axis r + 1 mm above the skin) across the wrap line;
            # the correction turns it diagonally across the palm, as people hold a hammer.
            obj_R_hand0=_tuned(R, (-14.62, 27.48, -13.26)),
            hand_s0=np.array([PALM_WRAP_X, 0.0, r + 0.001]) + (0.0063, -0.0042, 0.0078),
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
    rb, hw = d["body_radius"], 0.5 * d["head_width"]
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
            # ring and little round the neck below it (the known-good posture).
            obj_R_hand0=_frame(x_axis=(0.96853, -0.24724, -0.02866), z_axis=(0.24286, 0.96396, -0.10865)),
            ref0=neck_c,
            hand_s0=np.array([0.06278, -0.00385, 0.02688]),
            band=(-0.004, 0.004),
            **axis,
        ),
        dict(
            name="neck_precision",
            synergy="precision",
            # Fingertips round the neck from behind, palm facing +x: the known-good posture
            # with the palm 1 mm further off the neck (as for the spoon's tip grasp). The tips
            # pinch the neck's lower part, 2.25 cm above the shoulder, below the trigger.
            obj_R_hand0=_frame(x_axis=(-0.08096, -0.99338, 0.08145), z_axis=(0.96515, -0.09854, -0.24245)),
            ref0=np.array([0.0, 0.0, neck_lo + 0.0225]),
            hand_s0=np.array([0.08429, -0.02602, 0.03786]),
            band=(-0.004, 0.004),
            **axis,
        ),
        dict(
            name="top_left",
            synergy="power",
            # Palm on the head's left face (hand on +y, facing -y), fingers up over the top
            # and down its right face; thumb toward the nozzle.
            obj_R_hand0=_tuned(_frame(x_axis=_Z, z_axis=-_Y), (10.03, -7.78, 21.81)),
            ref0=head_c,
            hand_s0=np.array([PALM_WRAP_X, 0.0, hw + 0.002]) + (-0.0003, -0.009, 0.0123),
            band=(-0.003, 0.003),
            **flat,
            **axis,
        ),
        dict(
            name="top_right",
            synergy="power",
            # The mirror image: palm on the head's right face (hand on -y, facing +y).
            obj_R_hand0=_tuned(_frame(x_axis=_Z, z_axis=_Y), (6.57, -8.67, 22.66)),
            ref0=head_c,
            hand_s0=np.array([PALM_WRAP_X, 0.0, hw + 0.002]) + (0.0026, -0.0129, 0.0138),
            band=(-0.003, 0.003),
            **flat,
            **axis,
        ),
        dict(
            name="base_front",
            synergy="power",
            # Palm on the body near the base from the front, body axis across the palm,
            # turned up the body: the known-good posture.
            obj_R_hand0=_frame(x_axis=(-0.10384, 0.89933, 0.42476), z_axis=(-0.95664, 0.02654, -0.29005)),
            ref0=base_c,
            hand_s0=np.array([0.04812, -0.00134, rb + 0.0189]),
            band=(-0.01, 0.01),
            **axis,
        ),
        dict(
            name="base_back",
            synergy="power",
            # The same from behind: the known-good posture.
            obj_R_hand0=_frame(x_axis=(0.07125, -0.94883, 0.30764), z_axis=(0.98349, 0.01539, -0.18031)),
            ref0=base_c,
            hand_s0=np.array([0.06225, 0.00441, rb + 0.01324]),
            band=(-0.01, 0.01),
            **axis,
        ),
    ]


def _plate() -> list[dict]:
    d = OBJECTS["plate"].dims
    centre = np.array([0.0, 0.0, 0.5 * d["height"]])
    rim_mid = d["radius"] - 0.5 * d["rim_width"]
    rim_z = d["height"] - 0.5 * d["thickness"]
    axis = dict(axis=_Z, axis_point=np.zeros(3), ref0=centre, ref_dir=_X)
    # Rim pinch at theta = 0 on the +x edge: palm facing the centre, fingers pointing down so
    # that the pinch closes vertically (thumb above the rim, fingertips below).
    R_rim = _frame(x_axis=-_Z, z_axis=-_X)
    return [
        dict(
            name="rim",
            synergy="precision",
            obj_R_hand0=_tuned(R_rim, (-0.03, -4.71, -17.88)),
            hand_s0=_place(R_rim, PINCH_POINT, [rim_mid, 0.0, rim_z], centre) + (-0.0284, 0.0045, -0.0074),
            band=(0.0, 0.0),
            **axis,
        ),
        dict(
            name="palm",
            synergy="power",
            # Resting on the palm: palm up under the plate, fingers pointing out past the edge
            # and curling up round the rim (the plate lies on the palm, held by the fingers);
            # the known-good posture: wrist end 5 cm from the axis, fingers ~52 deg from the
            # radial direction, tilted ~10 deg
            obj_R_hand0=_frame(x_axis=(-0.61521, -0.77334, 0.15317), z_axis=(0.03209, 0.16956, 0.985)),
            hand_s0=np.array([-0.026, -0.03663, 0.03325]),
            band=(0.0, 0.0),
            roll_axis=_Z,
            **axis,
        ),
    ]


def _spoon() -> list[dict]:
    d = OBJECTS["spoon"].dims
    axis = dict(axis=_Z, axis_point=np.zeros(3), ref0=np.zeros(3), ref_dir=_Z)
    t = d["handle_thickness"]
    return [
        dict(
            name="side",
            synergy="precision",
            # Pencil-like pinch across the handle's thickness, the hand beside the handle
            # (on its -y side, palm facing +y), fingers along -x.
            obj_R_hand0=_tuned(_frame(x_axis=-_X, z_axis=_Y), (-9.97, -17.81, -12.96)),
            hand_s0=np.array(PINCH_POINT) + (-0.0063, -0.0229, -0.0069),
            band=(0.06, 0.08),
            **axis,
        ),
        dict(
            name="behind",
            synergy="precision",
            # Fingertips across the handle's width from behind (the bowl's convex, -x side,
            # palm facing +x), thumb toward the bowl.
            obj_R_hand0=_tuned(_frame(x_axis=-_Y, z_axis=_X), (11.17, -14.12, -21.87)),
            hand_s0=np.array(PINCH_POINT) + (0.028, 0.014, -0.0312),
            band=(0.06, 0.08),
            **axis,
        ),
        dict(
            name="tip",
            synergy="power",
            # Fist round the handle's end, the handle across the palm, bowl up past the thumb
            # (stirring): the known-good posture with the palm 1 mm further off the handle
            # (fewer starts deeper than the 2 mm penetration limit under the aperture wobble).
            obj_R_hand0=_frame(x_axis=(-0.00076, 0.9948, -0.10187), z_axis=(0.99873, 0.00588, 0.04997)),
            hand_s0=np.array([0.06625, 0.00628, 0.5 * t + 0.005]),
            band=(0.035, 0.05),
            **axis,
        ),
    ]


_BUILDERS = {"hammer": _hammer, "spray_bottle": _spray_bottle, "plate": _plate, "spoon": _spoon}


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
