"""Command-line entry point: ``graspaff <command>`` (also ``python -m graspaff``).

Commands
--------
demo
    Fit the affordance model (learned and fixed offset) on the synthetic two-ring set and
    print the learned components next to the truth.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

import numpy as np


def _demo(args: argparse.Namespace) -> int:
    from graspaff.mixture import AffordanceMixture
    from graspaff.synthetic import two_rings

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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one subparser per command."""
    parser = argparse.ArgumentParser(prog="graspaff", description="Learned grasp affordances.")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="fit the model on the synthetic two-ring set")
    demo.add_argument("--n-per-ring", type=int, default=1000, help="samples per grasp type")
    demo.add_argument("--n-init", type=int, default=60, help="EM attempts")
    demo.add_argument("--max-iter", type=int, default=20, help="EM steps per attempt")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--save", metavar="PREFIX", help="write the models to PREFIX_<offset>.json")
    demo.set_defaults(func=_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
