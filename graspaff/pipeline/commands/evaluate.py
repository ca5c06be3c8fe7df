"""``graspaff evaluate MODEL.json --object NAME``: sampled-back physics of a saved model."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from graspaff.pipeline.commands._args import add_command, check_at_least

NAME = "evaluate"
HELP = "sample postures from a saved model and run the physical grasp test"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from graspaff.pipeline.config import ExperimentConfig
    from sim.grasp_protocol import PROTOCOLS
    from sim.hand import CLOSING_STRATEGIES
    from sim.hand_contract import DEFAULT_HAND, HANDS
    from sim.objects import OBJECTS

    p = add_command(subparsers, NAME, HELP, run, description="Sample postures from MODEL and run each "
                    "through the grasp test of docs/spec.md §7 (close, six perturbations). Prints the success "
                    "fraction with its Wilson 95% interval, per component, and the failure reasons.")
    p.add_argument("model", type=Path, help="model JSON (graspaff fit / experiment)")
    p.add_argument("--object", required=True, help=f"object the model was learned for ({', '.join(OBJECTS)}, or "
                   "a folder of graspaff import-object; the model file must name it)")
    p.add_argument("--samples", type=int, default=ExperimentConfig.samples_back, help="postures to sample")
    p.add_argument("--hand", default=DEFAULT_HAND,
                   help=f"the hand that grasps: {', '.join(HANDS)}, or a hand folder / hand.json "
                   "(docs/hands.md)")
    p.add_argument("--synergy", default=CLOSING_STRATEGIES[0],
                   help=f"closing strategy: {', '.join(CLOSING_STRATEGIES)}")
    p.add_argument("--seed", type=int, default=0, help="seed of the samples")
    p.add_argument("--grasp-protocol", choices=list(PROTOCOLS), default=ExperimentConfig.grasp_protocol,
                   help="the grasp test's protocol (sim.grasp_protocol.PROTOCOLS)")
    p.add_argument("--threads", type=int, default=None, help="simulation threads (default: all cores)")
    p.add_argument("--out", type=Path, default=None, help="also write the summary as JSON here")
    p.add_argument("--quiet", action="store_true", help="no progress line per simulated chunk")
    return p


def run(args: argparse.Namespace) -> int:
    from graspaff.exceptions import InputError
    from graspaff.pipeline.tasks import sample_back
    from graspaff.mixture import AffordanceMixture
    from graspaff.files import atomic_write_json, check_output_file, to_jsonable
    from graspaff.provenance import library_versions
    from sim.hand import CLOSING_STRATEGIES
    from sim.hand_contract import DEFAULT_HAND, get_hand
    from sim.objects import get_object
    from sim.scene import load_scene

    spec = get_object(args.object)
    check_at_least(args, 1, "samples", "threads")
    check_at_least(args, 0, "seed")
    if args.synergy not in CLOSING_STRATEGIES:
        raise InputError(f"unknown closing strategy {args.synergy!r}; choose from {list(CLOSING_STRATEGIES)}",
                         field="synergy")
    if args.out is not None:
        check_output_file(args.out, "out")
    # the hand is refused before the model is loaded or anything simulated: its description
    # (get_hand), then whether it holds in its MJCF (the scene, compiled once and cached)
    hand = get_hand(args.hand)
    load_scene(args.object, hand)
    model = AffordanceMixture.load(args.model, object_name=spec.name)
    seeds = np.random.SeedSequence(args.seed).generate_state(2)
    summary, _, _ = sample_back(model, args.object, args.samples, int(seeds[0]), int(seeds[1]),
                                synergy=args.synergy, n_threads=args.threads, progress=not args.quiet,
                                grasp_protocol=args.grasp_protocol, hand=args.hand)
    lo, hi = summary["ci"]
    with_hand = "" if hand == get_hand(DEFAULT_HAND) else f" ({hand.name} hand)"
    print(f"{args.object}{with_hand}: {summary['successes']}/{summary['trials']} succeed = {summary['success']:.3f} "
          f"[{lo:.3f}, {hi:.3f}] (Wilson 95%)")
    for c in summary["per_group"]:
        j = c["component"]
        rate = "—" if c["success"] is None else f"{c['success']:.3f}"
        print(f"  component {j} ({model.kinds_[j]}, weight {model.weights_[j]:.3f}): "
              f"{c['successes']}/{c['trials']} = {rate}")
    print("failure reasons: " + (", ".join(f"{k} {v}" for k, v in summary["reasons"].items()) or "none"))
    if args.out is not None:
        atomic_write_json(args.out, to_jsonable({"model": str(args.model), "object": args.object,
                                                 "hand": hand.name, "synergy": args.synergy, "seed": args.seed,
                                                 "grasp_protocol": args.grasp_protocol,
                                                 "versions": library_versions(), **summary}))
        print(json.dumps({"written": str(args.out)}))
    return 0
