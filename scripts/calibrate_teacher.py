#!/usr/bin/env python
"""Calibrate the synthetic teacher against the physical grasp test: object x grasp type table.

For every object and grasp type, ``n`` teacher postures (drawn at random from a full-size
demonstration set) are closed with the type's synergy in the grasp test, once with the
tracker noise off and once with it on.  Writes ``calibration.json`` (everything, including the
failure reasons) and ``calibration.md`` (the table for the README) into ``--out``, atomically,
after every object, so an interrupted run keeps what it finished.

The criterion (issues 4 and 9): with noise off, >= 90 % of an object's postures and >= 80 % of
every type's hold *as their type* (a precision type as a ``pinch``, a power type as a ``wrap``).
The calibration runs on the SPEC seed 0; the families were tuned on other draws
(``sim.teacher.calibration.retune_family``: tuning seeds 10 and 11, held-out seed 99).

    .venv/bin/python scripts/calibrate_teacher.py --n 100 --out runs/teacher_calibration

``--tune OBJECT:TYPE`` instead re-tunes that family (``sim.teacher.calibration.retune_family``:
settle it into its own grasp, then search corrections) and prints the family's nominal pose,
for writing into ``grasps.py`` after a change of the hand, an object or the grasp test.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from graspaff.results import atomic_write_json, atomic_write_text, code_version
from sim.objects import OBJECTS, get_object
from sim.teacher.calibration import LOCAL_PASSES, RETUNE_PASSES, physics_calibration, retune_family
from sim.teacher.grasps import grasp_family

OVERALL_MIN = 0.90
PER_TYPE_MIN = 0.80
GRIP_LIMIT_WEIGHTS, GRIP_LIMIT_FLOOR = 10.0, 10.0  # issue 9: median grip <= 10 m g + 10 N per object


def judge(calibration: dict, weight: float) -> tuple[bool, bool, float]:
    """(holding passes, grip passes, grip limit in N) of one object's noise-off
    ``physics_calibration``: type-true >= :data:`OVERALL_MIN` of all its postures and >=
    :data:`PER_TYPE_MIN` of every type's, and the median grip over the successes <= 10 m g + 10 N
    (``weight`` = m g, N; no successes fail it)."""
    overall = calibration["overall"]
    holding = overall["n_type_true"] >= OVERALL_MIN * overall["n"] and all(
        t["n_type_true"] >= PER_TYPE_MIN * t["n"] for t in calibration["types"].values()
    )
    limit = GRIP_LIMIT_WEIGHTS * weight + GRIP_LIMIT_FLOOR
    return bool(holding), bool(overall["median_grip_force"] <= limit), float(limit)


def _cell(s: dict) -> str:
    return f"{100 * s['success_fraction']:.0f}% [{100 * s['wilson_low']:.0f}, {100 * s['wilson_high']:.0f}]"


def _auto(s: dict) -> str:
    return f"{s['auto']['n_own_synergy']} / {s['auto']['n_type_true']}"


def _failures(s: dict) -> str:
    bad = {k: v for k, v in s["reasons"].items() if k != "ok" and v}
    return ", ".join(f"{k} {v}" for k, v in sorted(bad.items(), key=lambda kv: -kv[1])) or "-"


def markdown(results: dict) -> str:
    """The calibration table (one row per object x grasp type, plus one per object)."""
    lines = [
        f"Physical grasp test of teacher postures, {results['n_per_type']} per type, seed "
        f"{results['seed']}, code {results['code_version']}; success with 95% Wilson interval.",
        "",
        "| object | grasp type | synergy | noise off | type-true (noise off) | noise on | type-true (noise on) "
        "| auto: own synergy / type-true (noise off) | grip N (noise off) | failures (noise off) | failures (noise on) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in results["objects"].items():
        off, on = r["noise_off"], r["noise_on"]
        for t in off["types"]:
            a, b = off["types"][t], on["types"][t]
            lines.append(
                f"| {name} | {t} | {a['synergy']} | {_cell(a)} | {a['n_type_true']}/{a['n']} | {_cell(b)} "
                f"| {b['n_type_true']}/{b['n']} | {_auto(a)} | {a['median_grip_force']:.1f} | {_failures(a)} "
                f"| {_failures(b)} |"
            )
        o, n = off["overall"], on["overall"]
        lines.append(
            f"| **{name}** | **all** | | **{_cell(o)}** | **{o['n_type_true']}/{o['n']}** | **{_cell(n)}** "
            f"| **{n['n_type_true']}/{n['n']}** | **{_auto(o)}** | **{o['median_grip_force']:.1f}** "
            f"(limit {r['grip_limit']:.1f}) "
            f"| {_failures(o)} | {_failures(n)} |"
        )
    lines += [
        "",
        f"Criteria (noise off): type-true overall >= {OVERALL_MIN:.0%}, every type >= {PER_TYPE_MIN:.0%}; median grip "
        "force over the successes <= 10 m g + 10 N. The auto column: of the type's postures, how many the test's "
        "type-blind \"auto\" closes with the type's synergy, and how many it holds as their type.",
    ]
    for name, r in results["objects"].items():
        lines.append(f"- {name}: holding {'PASS' if r['pass'] else 'FAIL'}, grip {'PASS' if r['grip_pass'] else 'FAIL'}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from sim.grasp_test import GRAVITY, PROTOCOLS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", default=list(OBJECTS), choices=list(OBJECTS))
    ap.add_argument("--n", type=int, default=100, help="postures per grasp type (default 100)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", type=Path, default=Path("runs/teacher_calibration"))
    ap.add_argument("--tune", metavar="OBJECT:TYPE", default=None, help="tune one family instead")
    ap.add_argument("--local", action="store_true",
                    help="with --tune: small steps only (LOCAL_PASSES), for a family whose contacts must stay put")
    ap.add_argument("--no-settle", action="store_true", help="with --tune: skip the settle step")
    ap.add_argument("--protocol", choices=list(PROTOCOLS), default="default",
                    help="grasp-test protocol by name (sim.PROTOCOLS; default the corrected test of issue 9)")
    args = ap.parse_args(argv)
    protocol = args.protocol
    if args.tune:
        obj, _, grasp = args.tune.partition(":")
        family, log = retune_family(grasp_family(obj, grasp), settle=not args.no_settle,
                                    passes=LOCAL_PASSES if args.local else RETUNE_PASSES,
                                    n_threads=args.threads, protocol=protocol)
        print(json.dumps({
            "log": log,
            "obj_R_hand0": {"x_axis": family.obj_R_hand0[:, 0].round(5).tolist(),
                            "z_axis": family.obj_R_hand0[:, 2].round(5).tolist()},
            "hand_s0": family.hand_s0.round(5).tolist(),
        }))
        return 0
    if args.n < 1:
        ap.error("--n must be >= 1")
    results = {"n_per_type": args.n, "seed": args.seed, "code_version": code_version(), "objects": {}}
    for name in args.objects:
        t0 = time.time()
        runs = {
            key: physics_calibration(name, args.n, noise=noise, seed=args.seed, n_threads=args.threads,
                                     protocol=protocol)
            for key, noise in (("noise_off", False), ("noise_on", True))
        }
        off = runs["noise_off"]
        ok, grip_ok, limit = judge(off, get_object(name).mass * GRAVITY)
        results["objects"][name] = {**runs, "pass": ok, "grip_limit": limit, "grip_pass": grip_ok,
                                    "seconds": time.time() - t0}
        atomic_write_json(args.out / "calibration.json", results)
        atomic_write_text(args.out / "calibration.md", markdown(results))
        print(
            f"{name}: noise off {_cell(off['overall'])}, noise on {_cell(runs['noise_on']['overall'])}, "
            f"{'PASS' if ok else 'FAIL'} ({time.time() - t0:.0f} s)",
            flush=True,
        )
    print((args.out / "calibration.md").read_text())
    return 0 if all(r["pass"] and r["grip_pass"] for r in results["objects"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
