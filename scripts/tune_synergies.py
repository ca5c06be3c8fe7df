"""Tune a hand's precision and power synergies on the teacher's postures (sim.synergy_tuning).

Usage::

    python scripts/tune_synergies.py --hand shadow --per-type 8 --tuning-seed 1 \\
        --iterations 80 --grasp-protocol default:approach=true --out runs/shadow_tuning

Writes ``OUT/candidates.jsonl`` (one line per candidate, as it is scored; a rerun with the same
arguments replays it and continues) and ``OUT/synergies.json`` (the best ``precision`` and
``power``, to paste into the hand's ``hand.json``). Report the tuned hand on other seeds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.files import atomic_write_json
from graspaff.pipeline.arguments import object_list, script_status
from sim.grasp_protocol import parse_protocol
from sim.objects import OBJECTS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hand", default="shadow", help="a built-in hand or a hand folder (default shadow)")
    parser.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...")
    parser.add_argument("--per-type", type=int, default=8, help="teacher postures per grasp type (default 8)")
    parser.add_argument("--tuning-seed", type=int, default=1, help="seed of the teacher's postures (default 1)")
    parser.add_argument("--iterations", type=int, default=80, help="candidates after the start (default 80)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the search (default 0)")
    parser.add_argument("--grasp-protocol", default="default",
                        help="the grasp test's protocol, NAME[:field=value,...] (default: default)")
    parser.add_argument("--threads", type=int, default=None, help="rollout threads (default: all CPUs)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    args = parser.parse_args(argv)
    try:
        args.grasp_protocol = parse_protocol(args.grasp_protocol)
    except ValueError as exc:
        parser.error(f"--grasp-protocol: {exc}")
    return script_status(lambda: _tune(args))


def _tune(args: argparse.Namespace) -> None:
    from graspaff.exceptions import InputError
    from sim.hand_contract import get_hand
    from sim.synergy_tuning import tune
    from sim.teacher.generate import demonstrate

    get_hand(args.hand)  # a bad hand is refused before anything is written

    for key in ("per_type", "iterations"):
        if getattr(args, key) < 1:
            raise InputError(f"must be >= 1, got {getattr(args, key)}", field=key.replace("_", "-"))
    args.out.mkdir(parents=True, exist_ok=True)
    demos = {name: demonstrate(name, args.per_type, seed=args.tuning_seed) for name in args.objects}
    hand, lines = tune(args.hand, demos, iterations=args.iterations, seed=args.seed,
                       grasp_protocol=args.grasp_protocol, log=args.out / "candidates.jsonl", n_threads=args.threads)
    best = next(line for line in reversed(lines)
                if all(line[n] == [round(hand.synergy(n)[a], 6) for a in hand.actuators] for n in ("precision", "power")))
    atomic_write_json(args.out / "synergies.json", {"hand": hand.name, "score": best["score"],
                                                    "candidate": best["candidate"],
                                                    **{n: best[n] for n in ("precision", "power")}})
    print(f"best candidate {best['candidate']} of {len(lines) - 1}: score {best['score']:.3f} "
          f"(start {lines[0]['score']:.3f}); {args.out / 'synergies.json'}")


if __name__ == "__main__":
    raise SystemExit(main())
