"""Would a finished study's conclusions change with fewer postures sampled back? Print the tables.

Replays the study (``--study``, default the published ``docs/results/full-study``) at each of
``--sizes`` postures per model, ``--replications`` times, by each of ``--methods``, and prints
how often each of the report's comparisons changes its winner and how far every physical
TPR/PRC and success mean moves, and the smallest size that keeps them
(:func:`graspaff.pipeline.samples_back.simulate`); then the sequential judgement
(:func:`graspaff.pipeline.samples_back.simulate_sequential`) for each of ``--confidence``.
Numpy on one thread; the numbers follow from ``--seed`` and ``--replications``.

Run: ``python scripts/samples_back_conclusions.py`` (about 1 min on one core, no simulator).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from threadpoolctl import threadpool_limits

from graspaff.pipeline import samples_back
from graspaff.pipeline.arguments import csv_floats, csv_ints, csv_list, script_status

DEFAULT_STUDY = Path(__file__).resolve().parents[1] / "docs" / "results" / "full-study"


def _work(args: argparse.Namespace) -> None:
    with threadpool_limits(limits=1):
        counts = samples_back.read_study(args.study)
        sim = samples_back.simulate(counts, args.sizes, args.replications, args.seed, args.methods)
        print(samples_back.format_simulation(sim, os.path.relpath(args.study), full=not args.summary), end="")
        if args.no_sequential:
            return
        runs = {c: samples_back.simulate_sequential(counts, args.first, args.batch, c, args.replications, args.seed)
                for c in args.confidence}
        print()
        print(samples_back.format_sequential(runs, args.first, args.batch, args.replications, full=not args.summary),
              end="")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--study", type=Path, default=DEFAULT_STUDY,
                    help="folder of a finished experiment (results.jsonl, bounds/)")
    ap.add_argument("--sizes", type=csv_ints, default=samples_back.SIZES, metavar="S,...",
                    help="postures per model to replay, comma separated")
    ap.add_argument("--replications", type=int, default=samples_back.REPLICATIONS, help="simulated studies per size")
    ap.add_argument("--seed", type=int, default=samples_back.SEED, help="seed of every simulated study")
    ap.add_argument("--methods", type=csv_list, default=samples_back.METHODS, metavar="M,...",
                    help=f"of {', '.join(samples_back.METHODS)}; tables 4 and 5 show the first")
    ap.add_argument("--first", type=int, default=250, help="sequential design: postures per model from the model")
    ap.add_argument("--batch", type=int, default=25, help="sequential design: postures per look at a component")
    ap.add_argument("--confidence", type=csv_floats, default=(0.99, 0.999), metavar="C,...",
                    help="sequential design: levels of the interval that stops early")
    ap.add_argument("--no-sequential", action="store_true", help="only the fixed sizes")
    ap.add_argument("--summary", action="store_true",
                    help="only the summaries, the winners that change and the physical means that move")
    args = ap.parse_args(argv)
    if min(args.sizes) < 1:
        ap.error(f"--sizes: need at least 1 posture per model, got {min(args.sizes)}")
    for name in ("replications", "first", "batch"):
        if getattr(args, name) < 1:
            ap.error(f"--{name}: need at least 1, got {getattr(args, name)}")
    if any(not 0 < c < 1 for c in args.confidence):
        ap.error(f"--confidence: need levels in (0, 1), got {list(args.confidence)}")
    unknown = [m for m in args.methods if m not in samples_back.METHODS]
    if unknown:
        ap.error(f"--methods: unknown {unknown}; choose from {list(samples_back.METHODS)}")
    return script_status(lambda: _work(args))


if __name__ == "__main__":
    raise SystemExit(main())
