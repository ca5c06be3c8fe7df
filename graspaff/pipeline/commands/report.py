"""``graspaff report DIR --out REPORT_DIR``: Markdown report with PNG figures of an experiment."""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.pipeline.commands._args import add_command

NAME = "report"
HELP = "write the Markdown report of an experiment folder"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = add_command(subparsers, NAME, HELP, run, description="Write REPORT_DIR/report.md with bar charts, "
                    "the t-test table, the physics table and model figures of the experiment in DIR. "
                    "Needs only the learning library and matplotlib.")
    p.add_argument("dir", type=Path, help="experiment folder (written by 'graspaff experiment')")
    p.add_argument("--out", type=Path, default=None, help="report folder (default: DIR/report)")
    return p


def run(args: argparse.Namespace) -> int:
    from graspaff.exceptions import InputError
    from graspaff.pipeline.report import recorded_versions, write_report

    if not args.dir.is_dir():
        raise InputError(f"{args.dir} is not a folder", field="dir")
    path = write_report(args.dir, args.out if args.out is not None else args.dir / "report")
    print(f"library versions: {'; '.join(recorded_versions(args.dir))}")
    print(path)
    return 0
