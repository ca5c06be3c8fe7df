"""Power analysis behind ``graspaff experiment --samples-back``: print its three tables.

The tables and what they measure are :mod:`graspaff.pipeline.power`'s; the third reads a
finished experiment's folder (``--study``, default the published ``docs/results/full-study``).

Run: ``python scripts/power_samples_back.py [--study DIR] [--runs 30]`` (45 s on one core, no
simulator).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.pipeline.arguments import script_status
from graspaff.pipeline.power import power_tables

DEFAULT_STUDY = Path(__file__).resolve().parents[1] / "docs" / "results" / "full-study"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30, help="runs per object and algorithm")
    ap.add_argument("--study", type=Path, default=DEFAULT_STUDY,
                    help="results folder of a finished experiment (bounds/, results.jsonl)")
    args = ap.parse_args(argv)
    if args.runs < 2:
        ap.error(f"--runs: need at least 2 runs for a t-test, got {args.runs}")
    return script_status(lambda: print(power_tables(args.study, args.runs), end=""))


if __name__ == "__main__":
    raise SystemExit(main())
