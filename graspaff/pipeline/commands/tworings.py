"""``graspaff tworings``: the model on the synthetic two-ring set, next to the truth (no simulator)."""

from __future__ import annotations

import argparse

import numpy as np

from graspaff.pipeline.commands._args import add_command, check_at_least
from graspaff.pipeline.defaults import estimator_default

NAME = "tworings"
HELP = "fit the model on the synthetic two-ring set"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = add_command(subparsers, NAME, HELP, run, description="Fit the affordance model (learned and "
                    "fixed offset) on the synthetic two-ring set and print the learned components next "
                    "to the truth.")
    p.add_argument("--n-per-ring", type=int, default=1000, help="samples per grasp type")
    p.add_argument("--n-init", type=int, default=estimator_default("n_init"), help="EM attempts")
    p.add_argument("--max-iter", type=int, default=estimator_default("max_iter"), help="EM steps per attempt")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--save", metavar="PREFIX", help="write the models to PREFIX_<offset>.json")
    return p


def run(args: argparse.Namespace) -> int:
    from graspaff.mixture import OFFSET_MODES, AffordanceMixture
    from graspaff.files import check_output_file
    from graspaff.synthetic import two_rings

    check_at_least(args, 1, "n_per_ring", "n_init")
    check_at_least(args, 0, "max_iter", "seed")
    if args.save:
        for offset in OFFSET_MODES:
            check_output_file(f"{args.save}_{offset}.json", "save")
    train = two_rings(args.n_per_ring, random_state=args.seed)
    test = two_rings(args.n_per_ring, random_state=args.seed + 1)
    s_avg = train.hand_s.mean(axis=0)
    print(
        f"two-ring set: {2 * args.n_per_ring} training poses, true offsets (hand frame, cm) "
        f"{np.round(100 * train.hand_s, 2).tolist()}, true means (cm) "
        f"{np.round(100 * train.obj_mu, 2).tolist()}"
    )
    for offset in OFFSET_MODES:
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
