"""Command-line entry point: ``graspaff <command>`` (also ``python -m graspaff``).

Commands
--------
demo
    The main job: hammer demonstrations -> reduced protocol (both algorithms) -> sampled-back
    physics -> report, in a few minutes on two cores.
demonstrate, fit, evaluate, experiment, report
    The pipeline's stages, one file format between each (see ``graspaff <command> --help``).
tworings
    Fit the affordance model (learned and fixed offset) on the synthetic two-ring set and
    print the learned components next to the truth (no simulator needed).

The command line is the pipeline layer's front end: it imports the MuJoCo testbed ``sim`` only
inside the commands that need it, and the learning library never does.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

import numpy as np


def _tworings(args: argparse.Namespace) -> int:
    from graspaff.pipeline.commands._args import check_at_least
    from graspaff.mixture import AffordanceMixture
    from graspaff.results import check_output_file
    from graspaff.synthetic import two_rings

    check_at_least(args, 1, "n_per_ring", "n_init")
    check_at_least(args, 0, "max_iter", "seed")
    if args.save:
        for offset in ("learned", "fixed"):
            check_output_file(f"{args.save}_{offset}.json", "save")
    train = two_rings(args.n_per_ring, random_state=args.seed)
    test = two_rings(args.n_per_ring, random_state=args.seed + 1)
    s_avg = train.hand_s.mean(axis=0)
    print(
        f"two-ring set: {2 * args.n_per_ring} training poses, true offsets (hand frame, cm) "
        f"{np.round(100 * train.hand_s, 2).tolist()}, true means (cm) "
        f"{np.round(100 * train.obj_mu, 2).tolist()}"
    )
    for offset in ("learned", "fixed"):
        model = AffordanceMixture(
            n_watson=0,
            n_girdle=2,
            offset=offset,
            fixed_offset=s_avg,
            n_init=args.n_init,
            max_iter=args.max_iter,
            random_state=args.seed,
        ).fit(train.obj_p_hand, train.obj_q_hand)
        labels = model.predict(test.obj_p_hand, test.obj_q_hand)
        print(f"\n{offset} offset: test CLL {model.cll(test.obj_p_hand, test.obj_q_hand):.1f} "
              f"(log 1/m^3 x uniform on S^3), {model.n_iter_} EM steps")
        print(f"  {'k':>2s} {'kind':7s} {'weight':>6s} {'kappa':>9s}  {'mean (cm)':24s} "
              f"{'offset (cm)':24s} purity")
        for j in range(model.n_components):
            mine = test.labels[labels == j]
            purity = np.bincount(mine, minlength=2).max() / max(len(mine), 1)
            print(f"  {j:2d} {model.kinds_[j]:7s} {model.weights_[j]:6.3f} "
                  f"{model.orientations_[j].kappa:9.3g}  "
                  f"{str(np.round(100 * model.means_[j], 2).tolist()):24s} "
                  f"{str(np.round(100 * model.offsets_[j], 2).tolist()):24s} {purity:.3f}")
        if args.save:
            path = f"{args.save}_{offset}.json"
            model.save(path)
            print(f"  saved {path}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from graspaff.pipeline.demo import run_demo

    run_demo(args.out, workers=args.workers, progress=not args.quiet)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one subparser per command."""
    from graspaff.pipeline.commands import add_subcommands

    parser = argparse.ArgumentParser(prog="graspaff", description="Learned grasp affordances.")
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo",
        help="hammer demonstrations -> reduced protocol -> physics -> report (the main job)",
    )
    demo.add_argument("--out", type=Path, default=Path("runs/demo"),
                      help="output folder; re-running resumes (default: runs/demo)")
    demo.add_argument("--workers", type=int, default=None,
                      help="worker processes (default: all cores)")
    demo.add_argument("--quiet", action="store_true", help="no progress output")
    demo.set_defaults(func=_demo)

    add_subcommands(sub)

    rings = sub.add_parser("tworings", help="fit the model on the synthetic two-ring set")
    rings.add_argument("--n-per-ring", type=int, default=1000, help="samples per grasp type (default: 1000)")
    rings.add_argument("--n-init", type=int, default=60, help="EM attempts (default: 60)")
    rings.add_argument("--max-iter", type=int, default=20, help="EM steps per attempt (default: 20)")
    rings.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    rings.add_argument("--save", metavar="PREFIX", help="write the models to PREFIX_<offset>.json")
    rings.set_defaults(func=_tworings)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    A bad argument or input file (:class:`graspaff.exceptions.InputError`) ends the command with
    one line ``graspaff <command>: error: <message>`` on stderr and exit status 2, as argparse
    does for malformed flags. Any other exception is a bug and keeps its traceback.
    """
    from graspaff.exceptions import InputError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        parser.exit(2, f"graspaff {args.command}: error: {exc}\n")


if __name__ == "__main__":
    sys.exit(main())
