"""Which half of a learned component costs its sampled-back success: print the decomposition.

For every component of one learned model of a finished experiment, five posture sets (the
teacher's, the teacher's shuffled, and the three that take the reference point or the
orientation from the model) go through the grasp test: :mod:`graspaff.pipeline.decomposition`.

Usage (the models and demonstrations of a finished experiment, e.g. the full study remade with
the command its report prints)::

    python scripts/component_decomposition.py --results runs/full-study --object hammer \\
        --run 0 --n 150 --seed 0

About 6 min for a two-component model at n = 150 on one core (2.5 min with ``--threads 2``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.pipeline.arguments import script_status
from graspaff.pipeline.decomposition import decompose


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, required=True, help="folder of a finished experiment")
    ap.add_argument("--object", required=True, help="object name")
    ap.add_argument("--run", type=int, default=0, help="run whose learned model is decomposed")
    ap.add_argument("--n", type=int, default=150, help="postures per set")
    ap.add_argument("--seed", type=int, default=0, help="seed of the draws and of the grasp test")
    ap.add_argument("--threads", type=int, default=1, help="grasp-test threads")
    args = ap.parse_args(argv)
    for name in ("run", "seed"):
        if getattr(args, name) < 0:
            ap.error(f"--{name}: must be >= 0, got {getattr(args, name)}")
    for name in ("n", "threads"):
        if getattr(args, name) < 1:
            ap.error(f"--{name}: must be >= 1, got {getattr(args, name)}")

    def work() -> None:
        for line in decompose(args.results, args.object, args.run, args.n, args.seed, args.threads):
            print(line, flush=True)

    return script_status(work)


if __name__ == "__main__":
    raise SystemExit(main())
