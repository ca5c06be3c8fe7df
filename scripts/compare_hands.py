"""Does an affordance demonstrated by a person hold in a robot's hand? The same postures, closed by each hand.

The grasp test of the same postures (the teacher's, as placed and with a robot's approach, random
postures, and samples of learned models) with every hand: ``graspaff.pipeline.hand_comparison``.

Usage::

    python scripts/compare_hands.py --out runs/hands --per-type 20 --floor 200 \\
        --models runs/hands_models --samples 200
"""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.pipeline.arguments import csv_list, object_list, script_status
from graspaff.pipeline.hand_comparison import Comparison, compare
from sim.objects import OBJECTS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...")
    parser.add_argument("--hands", type=csv_list, default=("human", "shadow"), metavar="A,B",
                        help="hands: built-in names or hand folders (default human,shadow)")
    parser.add_argument("--per-type", type=int, default=20, help="teacher postures per grasp type (default 20)")
    parser.add_argument("--floor", type=int, default=200, help="random postures per object (default 200)")
    parser.add_argument("--models", type=Path, default=None,
                        help="learned models: a folder of OBJECT.json (graspaff fit) or an experiment's folder "
                        "(graspaff experiment; --run, --algorithm pick the model); none: no model rows")
    parser.add_argument("--run", type=int, default=0, help="the experiment's run whose models are sampled (default 0)")
    parser.add_argument("--algorithm", default="learned", help="the experiment's algorithm (default learned)")
    parser.add_argument("--samples", type=int, default=200, help="postures sampled per model (default 200)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=None, help="rollout threads (default: all CPUs)")
    parser.add_argument("--out", type=Path, required=True, help="output folder (results.jsonl, comparison.md)")
    args = parser.parse_args(argv)
    plan = Comparison(out=args.out, objects=tuple(args.objects), hands=tuple(args.hands), per_type=args.per_type,
                      floor=args.floor, models=args.models, samples=args.samples, run=args.run,
                      algorithm=args.algorithm, seed=args.seed,
                      threads=args.threads)
    return script_status(lambda: compare(plan))


if __name__ == "__main__":
    raise SystemExit(main())
