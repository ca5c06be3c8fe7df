"""The teacher's acceptance criterion: its postures must hold, as their type, with a human grip.

A teacher whose postures fail the grasp test would make the ceiling (and every learned model
sampled against it) measure the teacher, not the learning. :func:`calibrate_object` runs
:func:`sim.teacher.calibration.physics_calibration` on one object, tracker noise off and on;
:func:`judge` applies the criterion to the noise-off run, where a failure is the family's and
not the tracker's:

- holding: of the object's postures, at least :data:`OVERALL_MIN` hold *as their type* (a
  precision type as a ``pinch``, a power type as a ``wrap``), and at least
  :data:`PER_TYPE_MIN` of every type's, so that no type is carried by the others; a type the
  grasp test cannot judge (``GraspType.not_judgeable``) is reported and left out of both counts;
- grip: the median grip force after the settle over the successes of every type is at most
  ``GRIP_LIMIT_WEIGHTS x m g + GRIP_LIMIT_FLOOR``, the range of a person's grip on an object of
  that weight: a test the teacher passes only by squeezing harder would accept grasps no person
  makes, and an object's median would let one type squeeze beyond it while the others carry it.

The table also reports, per type, the median of the largest grip in any push (the grip under
the load) and how far the closing fingers moved the held object (not judged).

:func:`markdown` writes the table of a calibration (docs/teacher.md).
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any, Mapping

from sim.grasp_protocol import GRAVITY, GraspProtocol
from sim.objects import get_object
from sim.teacher.calibration import physics_calibration

OVERALL_MIN = 0.90
PER_TYPE_MIN = 0.80
#: Median grip limit, N: 10 m g + 10 N per object.
GRIP_LIMIT_WEIGHTS, GRIP_LIMIT_FLOOR = 10.0, 10.0


def judge(calibration: dict, weight: float, exempt: Mapping[str, str] = MappingProxyType({})
          ) -> tuple[bool, bool, float]:
    """(holding passes, grip passes, grip limit in N) of one object's noise-off calibration.

    Parameters
    ----------
    calibration : dict
        :func:`~sim.teacher.calibration.physics_calibration` with the noise off: type-true
        must reach :data:`OVERALL_MIN` of all its postures and :data:`PER_TYPE_MIN` of every
        type's; every type's median grip over its successes must be at most the limit (a type
        without successes, a NaN median, fails it).
    weight : float
        The object's weight ``m g``, N.
    exempt : mapping of str to str
        Grasp types left out of the holding criterion (both its counts), with the reason; the grip
        criterion still applies to them.
    """
    unknown = sorted(set(exempt) - set(calibration["types"]))
    if unknown:
        raise ValueError(f"exempt: no grasp type {unknown} in the calibration (types: {sorted(calibration['types'])})")
    judged = [t for name, t in calibration["types"].items() if name not in exempt]
    held, trials = sum(t["n_type_true"] for t in judged), sum(t["trials"] for t in judged)
    holding = held >= OVERALL_MIN * trials and all(t["n_type_true"] >= PER_TYPE_MIN * t["trials"] for t in judged)
    limit = GRIP_LIMIT_WEIGHTS * weight + GRIP_LIMIT_FLOOR
    grip = all(t["median_grip_force"] <= limit for t in calibration["types"].values())
    return bool(holding), bool(grip), float(limit)


def calibrate_object(object_name: str, n_per_type: int, *, seed: int = 0, n_threads: int | None = None,
                     grasp_protocol: str | GraspProtocol = "default") -> dict[str, Any]:
    """One object's calibration (noise off and on) and its verdict.

    Returns
    -------
    dict
        ``noise_off`` and ``noise_on`` (:func:`~sim.teacher.calibration.physics_calibration`),
        ``pass`` (holding), ``grip_pass`` and ``grip_limit`` (N) of :func:`judge`, and
        ``holding_exempt`` (type -> why the grasp test cannot judge it, ``GraspType.not_judgeable``).
    """

    runs = {key: physics_calibration(object_name, n_per_type, noise=noise, seed=seed, n_threads=n_threads,
                                     grasp_protocol=grasp_protocol)
            for key, noise in (("noise_off", False), ("noise_on", True))}
    spec = get_object(object_name)
    exempt = spec.not_judgeable
    ok, grip_ok, limit = judge(runs["noise_off"], spec.mass * GRAVITY, exempt)
    return {**runs, "pass": ok, "grip_limit": limit, "grip_pass": grip_ok, "holding_exempt": exempt}


def cell(s: dict) -> str:
    """``success% [low, high]`` of a calibration summary (Wilson 95 % interval)."""
    return f"{100 * s['success']:.0f}% [{100 * s['wilson_low']:.0f}, {100 * s['wilson_high']:.0f}]"


def _auto(s: dict) -> str:
    return f"{s['auto']['n_own_synergy']} / {s['auto']['n_type_true']}"


def _failures(s: dict) -> str:
    bad = {k: v for k, v in s["reasons"].items() if k != "ok" and v}
    return ", ".join(f"{k} {v}" for k, v in sorted(bad.items(), key=lambda kv: -kv[1])) or "-"


def _peak_and_close(s: dict) -> str:
    """Median peak grip in a push and the close's motion of a summary (``-`` where absent)."""
    peak, moved, turned = (s.get(k, float("nan")) for k in
                           ("median_peak_grip_force", "median_close_displacement", "median_close_rotation"))
    if peak != peak and moved != moved:  # results written before these were recorded
        return "- | -"
    return f"{peak:.1f} | {1000 * moved:.1f} / {math.degrees(turned):.1f}"


def markdown(results: dict) -> str:
    """The calibration table (one row per object x grasp type, plus one per object).

    ``results``: ``n_per_type``, ``seed``, ``code_version`` and ``objects`` (object name ->
    :func:`calibrate_object`).
    """
    lines = [
        f"Physical grasp test of teacher postures, {results['n_per_type']} per type, seed "
        f"{results['seed']}, code {results['code_version']}; success with 95% Wilson interval.",
        "",
        "| object | grasp type | synergy | noise off | type-true (noise off) | noise on | type-true (noise on) "
        "| auto: own synergy / type-true (noise off) | grip N (noise off) | peak grip in a push, N | close moved it, "
        "mm / deg | failures (noise off) | failures (noise on) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in results["objects"].items():
        off, on = r["noise_off"], r["noise_on"]
        for t in off["types"]:
            a, b = off["types"][t], on["types"][t]
            lines.append(
                f"| {name} | {t} | {a['synergy']} | {cell(a)} | {a['n_type_true']}/{a['trials']} | {cell(b)} "
                f"| {b['n_type_true']}/{b['trials']} | {_auto(a)} | {a['median_grip_force']:.1f} | {_peak_and_close(a)} "
                f"| {_failures(a)} | {_failures(b)} |"
            )
        o, n = off["overall"], on["overall"]
        lines.append(
            f"| **{name}** | **all** | | **{cell(o)}** | **{o['n_type_true']}/{o['trials']}** | **{cell(n)}** "
            f"| **{n['n_type_true']}/{n['trials']}** | **{_auto(o)}** | **{o['median_grip_force']:.1f}** "
            f"(limit {r['grip_limit']:.1f}) | {_peak_and_close(o)} "
            f"| {_failures(o)} | {_failures(n)} |"
        )
    lines += [
        "",
        f"Criteria (noise off): type-true overall >= {OVERALL_MIN:.0%}, every type >= {PER_TYPE_MIN:.0%}, over the types "
        "not exempt from holding (each object's line names its exempt types and why); every type's "
        f"median grip force after the settle over its successes <= {GRIP_LIMIT_WEIGHTS:g} m g + {GRIP_LIMIT_FLOOR:g} N. "
        "Peak grip and the close's motion are medians over the successes, reported and not judged. The auto column: of the type's postures, how many the test's "
        "type-blind \"auto\" closes with the type's synergy, and how many it holds as their type.",
    ]
    for name, r in results["objects"].items():
        exempt = r.get("holding_exempt", {})  # results written before the exemption have none
        judged = [t for k, t in r["noise_off"]["types"].items() if k not in exempt]
        counted = f"{sum(t['n_type_true'] for t in judged)}/{sum(t['trials'] for t in judged)}"
        lines.append(f"- {name}: holding {'PASS' if r['pass'] else 'FAIL'} ({counted} type-true over the judged types"
                     + "".join(f"; {k} exempt: {why}" for k, why in exempt.items())
                     + f"), grip {'PASS' if r['grip_pass'] else 'FAIL'}")
    return "\n".join(lines) + "\n"
