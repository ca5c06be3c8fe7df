"""``graspaff report DIR [DIR ...] --out REPORT_DIR``: Markdown report with PNG figures of an
experiment (several folders: one report, each object from the folder that ran it)."""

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
    p.add_argument("dir", type=Path, nargs="+",
                   help="experiment folder (written by 'graspaff experiment'); several that share no "
                        "object make one report, each object's numbers from its own folder")
    p.add_argument("--out", type=Path, default=None, help="report folder (default: DIR/report; "
                   "needed with several folders)")
    return p


def run(args: argparse.Namespace) -> int:
    from graspaff.exceptions import InputError
    from graspaff.pipeline.report import recorded_versions, write_report

    for folder in args.dir:
        if not folder.is_dir():
            raise InputError(f"{folder} is not a folder", field="dir")
    if args.out is None and len(args.dir) > 1:
        raise InputError("several folders make one report: give its folder with --out", field="out")
    path = write_report(args.dir, args.out if args.out is not None else args.dir[0] / "report")
    versions = sorted({v for folder in args.dir for v in recorded_versions(folder)})
    print(f"library versions: {'; '.join(versions)}")
    print(path)
    return 0
