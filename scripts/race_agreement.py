"""How often does racing (``select_model(race=...)``, the experiment's ``--race``) change the
selected model? Selects the experiment's own runs of each object (its demonstrations, draws,
selection seeds and parameters, as ``graspaff experiment`` makes them with the default
configuration and ``--seed``) exactly and raced, and writes one JSON line per object, run and
algorithm (:func:`graspaff.pipeline.racing.race_record`: both choices and both CPU times, in
the same process; BLAS on one thread).

``--replay STEPS,... KEEP,...`` instead replays every schedule of the two lists from one exact
selection per run and algorithm (:func:`graspaff.pipeline.racing.replay_record`: which model
each would choose, and its share of the EM work; no raced timing), to choose a schedule
before timing it.

Run: ``python scripts/race_agreement.py --objects hammer,spoon --runs 0-9 --race 3 10 --out race.jsonl``
(several processes on disjoint ``--runs`` ranges append to the same file safely, one line
per write); ``--summary race.jsonl`` prints the tables of docs/mixture.md.
"""

from __future__ import annotations

import argparse
import json

from threadpoolctl import threadpool_limits

from graspaff.algorithms import ALGORITHMS
from graspaff.files import read_jsonl
from graspaff.pipeline.arguments import csv_ints, csv_list, object_list, script_status
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.racing import race_record, replay_record, replay_table, summary_table
from graspaff.pipeline.seeds import stage_seed


def _runs(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=object_list, default=("spray_bottle",), metavar="A,B,...",
                        help="objects, comma separated")
    parser.add_argument("--runs", default="0-29", help="run numbers, e.g. 0-29 or 7")
    parser.add_argument("--race", type=int, nargs=2, default=(5, 15), metavar=("STEPS", "KEEP"))
    parser.add_argument("--replay", type=csv_ints, nargs=2, default=None, metavar=("STEPS,...", "KEEP,..."),
                        help="instead of timing --race, replay every (steps, keep) of these lists from one "
                        "exact selection per run and algorithm")
    parser.add_argument("--algorithms", type=csv_list, default=("learned", "fixed"), metavar="A,B,...",
                        help=f"offset algorithms, comma separated (of {', '.join(ALGORITHMS)})")
    parser.add_argument("--seed", type=int, default=0, help="the experiment's master seed")
    parser.add_argument("--out", default="race_agreement.jsonl")
    parser.add_argument("--summary", default=None, help="print the tables of a results file and exit")
    args = parser.parse_args(argv)
    if args.summary:
        records = read_jsonl(args.summary)
        timed = [r for r in records if "schedules" not in r]
        replayed = [r for r in records if "schedules" in r]
        print("\n\n".join("\n".join(table(rs)) for table, rs in ((summary_table, timed), (replay_table, replayed))
                          if rs))
        return 0
    config = ExperimentConfig(objects=tuple(args.objects), algorithms=tuple(args.algorithms), seed=args.seed)
    if status := script_status(config.validate):
        return status
    from sim.teacher import demonstrate

    schedules = [(s, k) for s in args.replay[0] for k in args.replay[1]] if args.replay else None
    with threadpool_limits(limits=1):
        for name in config.objects:
            demos = demonstrate(name, config.n_per_type, seed=stage_seed(config.seed, name, "demonstrations"))
            for run in _runs(args.runs):
                for alg in config.algorithms:
                    if schedules:
                        record = replay_record(demos, name, run, alg, schedules, config)
                    else:
                        record = race_record(demos, name, run, alg, tuple(args.race), config)
                    with open(args.out, "a") as fh:
                        fh.write(json.dumps(record) + "\n")
                    print(json.dumps(record), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
