#!/usr/bin/env python
"""Calibrate the synthetic teacher against the physical grasp test: object x grasp type table.

For every object and grasp type, ``n`` teacher postures (drawn at random from a full-size
demonstration set) are closed with the type's synergy in the grasp test, once with the
tracker noise off and once with it on.  Writes ``calibration.json`` (everything, including the
failure reasons) and ``calibration.md`` (the table for the README) into ``--out``, atomically,
after every object, so an interrupted run keeps what it finished.

The criterion (issue 4): with noise off, >= 90 % success over all of an object's postures and
>= 80 % for every type.

    .venv/bin/python scripts/calibrate_teacher.py --n 100 --out runs/teacher_calibration

``--tune OBJECT:TYPE`` instead searches a correction of that family's nominal pose
(``sim.teacher.calibration.tune_family``) and prints it, for writing into ``grasps.py`` after
a change of the hand or an object.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from graspaff.results import atomic_write_json, atomic_write_text, code_version
from sim.objects import OBJECTS
from sim.teacher.calibration import physics_calibration, tune_family
from sim.teacher.grasps import grasp_family

OVERALL_MIN = 0.90
PER_TYPE_MIN = 0.80


def _cell(s: dict) -> str:
    return f"{100 * s['success_fraction']:.0f}% [{100 * s['wilson_low']:.0f}, {100 * s['wilson_high']:.0f}]"


def _failures(s: dict) -> str:
    bad = {k: v for k, v in s["reasons"].items() if k != "ok" and v}
    return ", ".join(f"{k} {v}" for k, v in sorted(bad.items(), key=lambda kv: -kv[1])) or "-"


def markdown(results: dict) -> str:
    """The calibration table (one row per object x grasp type, plus one per object)."""
    lines = [
        f"Physical grasp test of teacher postures, {results['n_per_type']} per type, seed "
        f"{results['seed']}, code {results['code_version']}; success with 95% Wilson interval.",
        "",
        "| object | grasp type | synergy | noise off | type-true (noise off) | noise on | failures (noise off) "
        "| failures (noise on) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in results["objects"].items():
        off, on = r["noise_off"], r["noise_on"]
        for t in off["types"]:
            a, b = off["types"][t], on["types"][t]
            lines.append(
                f"| {name} | {t} | {a['synergy']} | {_cell(a)} | {a['n_type_true']}/{a['n']} | {_cell(b)} "
                f"| {_failures(a)} | {_failures(b)} |"
            )
        lines.append(
            f"| **{name}** | **all** | | **{_cell(off['overall'])}** "
            f"| {off['overall']['n_type_true']}/{off['overall']['n']} | **{_cell(on['overall'])}** "
            f"| {_failures(off['overall'])} | {_failures(on['overall'])} |"
        )
    lines += ["", f"Criterion (noise off): overall >= {OVERALL_MIN:.0%}, every type >= {PER_TYPE_MIN:.0%}."]
    for name, r in results["objects"].items():
        lines.append(f"- {name}: {'PASS' if r['pass'] else 'FAIL'}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", default=list(OBJECTS), choices=list(OBJECTS))
    ap.add_argument("--n", type=int, default=100, help="postures per grasp type (default 100)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", type=Path, default=Path("runs/teacher_calibration"))
    ap.add_argument("--tune", metavar="OBJECT:TYPE", default=None, help="tune one family instead")
    ap.add_argument("--protocol", choices=("default", "placement"), default="default",
                    help="grasp-test protocol: sim.DEFAULT_PROTOCOL or sim.PLACEMENT_PROTOCOL (issue 9)")
    args = ap.parse_args(argv)
    from sim.grasp_test import DEFAULT_PROTOCOL, PLACEMENT_PROTOCOL

    protocol = {"default": DEFAULT_PROTOCOL, "placement": PLACEMENT_PROTOCOL}[args.protocol]
    if args.tune:
        obj, _, grasp = args.tune.partition(":")
        result = tune_family(grasp_family(obj, grasp), seed=args.seed, n_threads=args.threads, protocol=protocol)
        print(json.dumps(result))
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
        ok = off["overall"]["success_fraction"] >= OVERALL_MIN and all(
            t["success_fraction"] >= PER_TYPE_MIN for t in off["types"].values()
        )
        results["objects"][name] = {**runs, "pass": bool(ok), "seconds": time.time() - t0}
        atomic_write_json(args.out / "calibration.json", results)
        atomic_write_text(args.out / "calibration.md", markdown(results))
        print(
            f"{name}: noise off {_cell(off['overall'])}, noise on {_cell(runs['noise_on']['overall'])}, "
            f"{'PASS' if ok else 'FAIL'} ({time.time() - t0:.0f} s)",
            flush=True,
        )
    print((args.out / "calibration.md").read_text())
    return 0 if all(r["pass"] for r in results["objects"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
