"""How often does racing (the opt-in shortcut of ``select_model(race=...)``) change the
selected model? Runs the experiment's own draws of one object (demonstrations, 1000 / 250 /
250 sets and selection seeds as ``graspaff experiment`` makes them) with and without
racing, and writes one JSON line per run and algorithm: both selected combinations, their
ICL on validation set B, whether the kept model is the same optimum (ICL equal to 1e-9
relative: the same model, perhaps with its components in another order) and the very same
parameters, and the CPU time of each selection (BLAS on one thread).

Run: ``python scripts/race_agreement.py --object spray_bottle --runs 0-29 --out race.jsonl``
(several processes on disjoint ``--runs`` ranges append to the same file safely, one line
per write); ``--summary race.jsonl`` prints the table of docs/mixture.md.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

import numpy as np
from threadpoolctl import threadpool_limits


def _runs(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def measure(name: str, runs: list[int], race: tuple[int, int], out: str, algorithms: list[str]) -> None:
    """Append one line per (run, algorithm) to ``out``."""
    from graspaff.pipeline.config import DEFAULT_DRAW
    from graspaff.pipeline.seeds import draw_indices, stage_seed
    from graspaff.selection import select_model
    from sim.objects import get_object
    from sim.teacher import demonstrate

    demos = demonstrate(name, None, seed=stage_seed(0, name, "demonstrations"))
    bound = get_object(name).max_components
    for run in runs:
        idx = draw_indices(demos.labels.shape[0], DEFAULT_DRAW, stage_seed(0, name, "draw", run))
        sets = [(demos.obj_p_hand[idx[k]], demos.obj_q_hand[idx[k]]) for k in ("train", "val_a", "val_b")]
        for alg in algorithms:
            kw = dict(random_state=stage_seed(0, name, f"select_{alg}", run), offset=alg,
                      fixed_offset=np.asarray(demos.fixed_offset, dtype=float), n_init=60, max_iter=20)
            record = {"object": name, "run": run, "algorithm": alg, "race": list(race)}
            models = {}
            for label, r in (("exact", None), ("raced", race)):
                t0 = time.process_time()
                models[label], table = select_model(*sets, bound, race=r, **kw)
                record[f"{label}_cpu_s"] = time.process_time() - t0
                record[f"{label}_choice"] = [models[label].n_watson, models[label].n_girdle]
                record[f"{label}_icl_val_b"] = min(row.icl_val_b for row in table)
            a, b = models["exact"], models["raced"]
            record["same_choice"] = record["exact_choice"] == record["raced_choice"]
            record["same_optimum"] = bool(
                record["same_choice"]
                and abs(record["exact_icl_val_b"] - record["raced_icl_val_b"]) <= 1e-9 * abs(record["exact_icl_val_b"])
            )
            record["same_parameters"] = bool(
                record["same_choice"] and np.allclose(a.means_, b.means_, rtol=1e-6, atol=1e-9)
            )
            with open(out, "a") as fh:
                fh.write(json.dumps(record) + "\n")
            print(json.dumps(record), flush=True)


def summary(path: str) -> None:
    """Print agreement and CPU time per object and algorithm."""
    groups = defaultdict(list)
    with open(path) as fh:
        for line in fh:
            r = json.loads(line)
            groups[(r["object"], r["algorithm"], tuple(r["race"]))].append(r)
    print("| object | algorithm | race (steps, keep) | runs | same combination | same optimum | "
          "same parameters | raced ICL_B - exact (mean, max) | exact CPU s | raced CPU s | speed-up |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for (obj, alg, race), rs in sorted(groups.items()):
        ex, ra = np.mean([r["exact_cpu_s"] for r in rs]), np.mean([r["raced_cpu_s"] for r in rs])
        worse = [r["raced_icl_val_b"] - r["exact_icl_val_b"] for r in rs]
        n = len(rs)
        print(f"| {obj} | {alg} | {race} | {n} | {sum(r['same_choice'] for r in rs)}/{n} | "
              f"{sum(r['same_optimum'] for r in rs)}/{n} | {sum(r['same_parameters'] for r in rs)}/{n} | "
              f"{np.mean(worse):.2f}, {np.max(worse):.2f} | {ex:.1f} | {ra:.1f} | {ex / ra:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="spray_bottle")
    parser.add_argument("--runs", default="0-29", help="run numbers, e.g. 0-29 or 7")
    parser.add_argument("--race", type=int, nargs=2, default=(5, 15), metavar=("STEPS", "KEEP"))
    parser.add_argument("--algorithms", nargs="+", default=["learned", "fixed"])
    parser.add_argument("--out", default="race_agreement.jsonl")
    parser.add_argument("--summary", default=None, help="print the table of a results file and exit")
    args = parser.parse_args()
    if args.summary:
        summary(args.summary)
        return
    with threadpool_limits(limits=1):
        measure(args.object, _runs(args.runs), tuple(args.race), args.out, args.algorithms)


if __name__ == "__main__":
    main()
