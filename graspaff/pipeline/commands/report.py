"""``graspaff report DIR --out REPORT_DIR``: Markdown report with PNG figures of an experiment."""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.pipeline.commands._args import Formatter


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "report",
        help="write the Markdown report of an experiment folder",
        description="Write REPORT_DIR/report.md with bar charts, the t-test table, the physics table "
        "and model figures of the experiment in DIR.",
        formatter_class=Formatter,
    )
    p.add_argument("dir", type=Path, help="experiment folder (written by 'graspaff experiment')")
    p.add_argument("--out", type=Path, default=None, help="report folder (default: DIR/report)")
    p.set_defaults(func=run)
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
