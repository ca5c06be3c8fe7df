#!/usr/bin/env python
"""Sweep the rest criterion that ends a decided push, on the verdict-agreement mix.

The measure and its records are :mod:`graspaff.pipeline.rest_sweep`'s: the reference grasp
protocol runs once per object on the kept mix of ``scripts/verdict_agreement.py`` (``--mix-dir``,
drawn there when missing) with every push step recorded (``--out``/``steps-OBJECT.npz``; a rerun
reuses them), and every criterion of the grid is applied to those records. This prints the table
and writes it to ``--out``/``sweep.md`` and ``sweep.json``. ``--fixture PATH`` also writes the
postures at the edges of the default protocol's criterion (``tests/sim/fixtures/rest_edges.json``,
which ``tests/sim/test_rest.py`` replays in the simulator).

    .venv/bin/python scripts/rest_sweep.py --mix-dir runs/verdict_agreement --out runs/rest_sweep
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from graspaff.files import atomic_write_text
from graspaff.pipeline.arguments import object_list
from graspaff.pipeline.rest_sweep import edge_postures, load_or_record, record_step, sweep
from graspaff.pipeline.verdict_agreement import load_or_make_mix
from sim.objects import OBJECTS


def _numbers(text: str) -> list[float]:
    return [float(x) for x in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mix-dir", type=Path, required=True, help="the verdict agreement's folder (its mix-*.npz)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...")
    ap.add_argument("--n", type=int, default=800, help="postures per object of the mix (default 800)")
    ap.add_argument("--seed", type=int, default=0, help="the mix's seed")
    ap.add_argument("--speeds", type=_numbers, default="0.0005,0.001,0.002,0.001,0.002,0.01", help="rest speeds, m/s")
    ap.add_argument("--turn-rates", type=_numbers, default="0.005,0.01,0.01,0.02,0.02,0.01",
                    help="rest turn rates, rad/s, one per rest speed")
    ap.add_argument("--rest-times", type=_numbers, default="0.05,0.1,0.2", help="s")
    ap.add_argument("--margins", type=_numbers, default="0.5,0.75,1", help="fractions of the motion limits")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--fixture", type=Path, default=None, help="write the criterion's edge postures here")
    args = ap.parse_args(argv)
    if len(args.speeds) != len(args.turn_rates):
        ap.error(f"--turn-rates: one per rest speed ({len(args.speeds)}), got {len(args.turn_rates)}")
    args.out.mkdir(parents=True, exist_ok=True)
    data, mixes = {}, {}
    for obj in args.objects:
        mixes[obj] = load_or_make_mix(args.mix_dir, obj, args.n, args.seed)
        data[obj] = load_or_record(args.out, obj, mixes[obj], args.threads)
    dt = record_step(args.objects[0])
    if args.fixture is not None:
        edges = edge_postures(data, mixes, dt)
        atomic_write_text(args.fixture, json.dumps({"format": "graspaff-rest-edges/1", "mix": {"n": args.n,
                          "seed": args.seed}, "postures": edges}, indent=1) + "\n")  # fmt: skip
    rows, lines = sweep(data, list(zip(args.speeds, args.turn_rates)), args.rest_times, args.margins, dt)
    atomic_write_text(args.out / "sweep.json", json.dumps(rows, indent=1))
    atomic_write_text(args.out / "sweep.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
