"""``graspaff demo``: hammer demonstrations -> reduced experiment -> physics -> report."""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.pipeline.commands._args import add_command

NAME = "demo"
HELP = "hammer demonstrations -> reduced experiment -> physics -> report (the main job)"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = add_command(subparsers, NAME, HELP, run, description="The reduced experiment of "
                    "graspaff.pipeline.demo.DEMO_CONFIG on the hammer (3 runs, 10 EM attempts, 100 "
                    "postures sampled back per model) and its report, in a few minutes on two cores.")
    p.add_argument("--out", type=Path, default=Path("runs/demo"), help="output folder; re-running resumes")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    return p


def run(args: argparse.Namespace) -> int:
    from graspaff.pipeline.demo import run_demo

    run_demo(args.out, workers=args.workers, progress=not args.quiet)
    return 0
