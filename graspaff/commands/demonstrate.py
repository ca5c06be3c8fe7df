"""``graspaff demonstrate``: the synthetic teacher's command (:mod:`sim.teacher.cli`), re-exported."""

from __future__ import annotations

import argparse


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the teacher's ``demonstrate`` subcommand (its flags are defined in ``sim.teacher.cli``)."""
    from sim.teacher.cli import add_demonstrate_parser

    p = add_demonstrate_parser(subparsers)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from sim.teacher.cli import run_demonstrate

    return run_demonstrate(args)
