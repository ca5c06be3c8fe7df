"""How often does racing (the opt-in shortcut of ``select_model(race=...)``) change the
selected model? Selects the experiment's own runs of one object (its demonstrations, draws,
selection seeds and parameters, as ``graspaff experiment`` makes them with the default
configuration and ``--seed``) with and without racing, and writes one JSON line per run and
algorithm (:func:`graspaff.pipeline.racing.race_record`; BLAS on one thread).

Run: ``python scripts/race_agreement.py --object spray_bottle --runs 0-29 --out race.jsonl``
(several processes on disjoint ``--runs`` ranges append to the same file safely, one line
per write); ``--summary race.jsonl`` prints the table of docs/mixture.md.
"""

from __future__ import annotations

import argparse
import json

from threadpoolctl import threadpool_limits

from graspaff.algorithms import ALGORITHMS
from graspaff.files import read_jsonl
from graspaff.pipeline.arguments import csv_list, script_status
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.racing import race_record, summary_table
from graspaff.pipeline.seeds import stage_seed


def _runs(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="spray_bottle")
    parser.add_argument("--runs", default="0-29", help="run numbers, e.g. 0-29 or 7")
    parser.add_argument("--race", type=int, nargs=2, default=(5, 15), metavar=("STEPS", "KEEP"))
    parser.add_argument("--algorithms", type=csv_list, default=("learned", "fixed"), metavar="A,B,...",
                        help=f"offset algorithms, comma separated (of {', '.join(ALGORITHMS)})")
    parser.add_argument("--seed", type=int, default=0, help="the experiment's master seed")
    parser.add_argument("--out", default="race_agreement.jsonl")
    parser.add_argument("--summary", default=None, help="print the table of a results file and exit")
    args = parser.parse_args(argv)
    if args.summary:
        print("\n".join(summary_table(read_jsonl(args.summary))))
        return 0
    config = ExperimentConfig(objects=(args.object,), algorithms=tuple(args.algorithms), seed=args.seed)
    if status := script_status(config.validate):
        return status
    from sim.teacher import demonstrate

    demos = demonstrate(args.object, config.n_per_type, seed=stage_seed(config.seed, args.object, "demonstrations"))
    with threadpool_limits(limits=1):
        for run in _runs(args.runs):
            for alg in config.algorithms:
                record = race_record(demos, args.object, run, alg, tuple(args.race), config)
                with open(args.out, "a") as fh:
                    fh.write(json.dumps(record) + "\n")
                print(json.dumps(record), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
