"""``graspaff experiment``: the paper's protocol with sampled-back physics (SPEC §4)."""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.pipeline.commands._args import Formatter, csv_ints, csv_list
from graspaff.metrics import MATCHING_RULES

ALL_OBJECTS = "hammer,spray_bottle,plate,spoon"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "experiment",
        help="run (or resume) the protocol: draws, model selection, scores, physics",
        description="Per object and run: draw train/val A/val B/test without replacement, select a "
        "model for the learned and the fixed offset, score it on the test draw (TPR, PRC, CLL), sample "
        "postures from it into the physical grasp test. Results go to OUT/results.jsonl, one line per "
        "(object, run, algorithm); rerunning the same command resumes.",
        formatter_class=Formatter,
    )
    p.add_argument("--objects", type=csv_list, default=ALL_OBJECTS, metavar="A,B,...",
                   help="objects, comma separated")
    p.add_argument("--runs", type=int, default=30, help="independent draws per object")
    p.add_argument("--attempts", type=int, default=60, help="EM attempts per combination")
    p.add_argument("--steps", type=int, default=20, help="EM steps per attempt")
    p.add_argument("--samples-back", type=int, default=500,
                   help="postures sampled from each chosen model (and teacher/random baselines) "
                   "for the grasp test; 0 skips physics")
    p.add_argument("--max-components", type=int, default=None,
                   help="largest n_watson + n_girdle (default: the object's B, 5 hammer, 10 others)")
    p.add_argument("--zeta", type=float, default=4.0, help="ICL penalty factor")
    p.add_argument("--seed", type=int, default=0, help="master seed")
    p.add_argument("--matching", choices=MATCHING_RULES, default=MATCHING_RULES[0],
                   help="matching rule of TPR/PRC: 'purity' (SPEC §4: candidates >= 80%% pure, the true "
                   "positive holds >= 1/3 of its type) or the literal 'majority' rule")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local executor or of a local Ray instance "
                   "(default: all cores)")
    p.add_argument("--executor", default="local",
                   help="'local' (process pool), 'serial', 'ray' or 'ray://host:port'")
    p.add_argument("--out", type=Path, required=True, help="results folder")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    # sizes for tests and quick looks; the protocol's are the defaults
    p.add_argument("--draw", type=csv_ints, default="1000,250,250,250", help=argparse.SUPPRESS)
    p.add_argument("--n-per-type", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--stop-after", type=int, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=run)
    return p


def config_from_args(args: argparse.Namespace):
    """The :class:`graspaff.pipeline.config.ExperimentConfig` of parsed arguments."""
    from graspaff.pipeline.config import ExperimentConfig

    return ExperimentConfig(
        objects=tuple(args.objects), runs=args.runs, attempts=args.attempts, steps=args.steps,
        samples_back=args.samples_back, max_components=args.max_components, seed=args.seed,
        zeta=args.zeta, draw=tuple(args.draw), n_per_type=args.n_per_type, matching=args.matching,
    )


def run(args: argparse.Namespace) -> int:
    from graspaff.pipeline.runner import run_experiment
    from graspaff.pipeline.table import summary_table

    records = run_experiment(config_from_args(args), args.out, executor=args.executor,
                             workers=args.workers, progress=not args.quiet, stop_after=args.stop_after)
    if not args.quiet:
        print(summary_table(records))
    print(f"{len(records)} results in {args.out / 'results.jsonl'}")
    return 0
