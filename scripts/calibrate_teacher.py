#!/usr/bin/env python
"""Calibrate the synthetic teacher against the physical grasp test: object x grasp type table.

For every object and grasp type, ``n`` teacher postures (drawn at random from a full-size
demonstration set) are closed with the type's synergy in the grasp test, once with the
tracker noise off and once with it on, and judged by the teacher's acceptance criterion
(:mod:`sim.teacher.acceptance`: with noise off, >= 90 % of an object's postures and >= 80 % of
every type's hold *as their type*, the bottle's neck pinch left out of these counts
(``GraspType.not_judgeable``), and every type's median grip <= 10 m g + 10 N). Writes
``calibration.json`` (everything, including the failure reasons) and ``calibration.md`` (the
table) into ``--out``, atomically, after every object, so an interrupted run keeps what it
finished. The calibration runs on the seed of docs/spec.md, 0; the families were tuned on
other draws (``sim.teacher.calibration.retune_family``: tuning seeds 10 and 11, held-out seed 99).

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

from graspaff.files import atomic_write_json, atomic_write_text
from graspaff.pipeline.arguments import object_list
from graspaff.provenance import code_version
from sim.grasp_protocol import parse_protocol
from sim.objects import OBJECTS
from sim.teacher.acceptance import calibrate_object, cell, markdown
from sim.teacher.calibration import LOCAL_PASSES, RETUNE_PASSES, retune_family
from sim.teacher.grasps import grasp_family


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...",
                    help="objects, comma separated (default: all)")
    ap.add_argument("--n", type=int, default=100, help="postures per grasp type (default 100)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", type=Path, default=Path("runs/teacher_calibration"))
    ap.add_argument("--tune", metavar="OBJECT:TYPE", default=None, help="tune one family instead")
    ap.add_argument("--local", action="store_true",
                    help="with --tune: small steps only (LOCAL_PASSES), for a family whose contacts must stay put")
    ap.add_argument("--no-settle", action="store_true", help="with --tune: skip the settle step")
    ap.add_argument("--grasp-protocol", type=parse_protocol, default="default", metavar="NAME[:FIELD=VALUE,...]",
                    help="the grasp test's protocol: a name of sim.grasp_protocol.PROTOCOLS, or one with fields "
                    "replaced (sim.grasp_protocol.parse_protocol; default: the one whose verdicts are the "
                    "reference's, failed trials stopped early)")
    args = ap.parse_args(argv)
    if args.tune:
        obj, _, grasp = args.tune.partition(":")
        family, log = retune_family(grasp_family(obj, grasp), settle=not args.no_settle,
                                    passes=LOCAL_PASSES if args.local else RETUNE_PASSES,
                                    n_threads=args.threads, grasp_protocol=args.grasp_protocol)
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
        r = calibrate_object(name, args.n, seed=args.seed, n_threads=args.threads,
                             grasp_protocol=args.grasp_protocol)
        results["objects"][name] = {**r, "seconds": time.time() - t0}
        atomic_write_json(args.out / "calibration.json", results)
        atomic_write_text(args.out / "calibration.md", markdown(results))
        print(f"{name}: noise off {cell(r['noise_off']['overall'])}, noise on {cell(r['noise_on']['overall'])}, "
              f"{'PASS' if r['pass'] else 'FAIL'} ({time.time() - t0:.0f} s)", flush=True)
    print((args.out / "calibration.md").read_text())
    return 0 if all(r["pass"] and r["grip_pass"] for r in results["objects"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
