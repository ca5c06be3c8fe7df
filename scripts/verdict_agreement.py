#!/usr/bin/env python
"""Verdict agreement of a grasp protocol with the reference, on a kept mix of postures.

The measure, its posture mix and its criteria are :mod:`graspaff.pipeline.verdict_agreement`'s.
This prints the tables and exits 1 when a criterion fails.

    .venv/bin/python scripts/verdict_agreement.py --out runs/verdict_agreement
    .venv/bin/python scripts/verdict_agreement.py --candidate "reference:push_load=0" --n 40 --out /tmp/v

``--candidate`` and ``--reference`` are names of ``sim.grasp_protocol.PROTOCOLS`` or
``NAME:field=value,...`` (that grasp protocol with some fields replaced). Every stage is one
file in ``--out`` (the mix ``mix-OBJECT.npz``, each grasp protocol's results
``results-OBJECT-KEY.json``, the summary ``agreement.json`` and ``agreement.md``); a rerun
reuses every file whose inputs are unchanged, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from graspaff.pipeline.arguments import object_list
from graspaff.pipeline.verdict_agreement import SOURCES, markdown, measure
from sim.grasp_protocol import parse_protocol
from sim.objects import OBJECTS


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...",
                    help="objects, comma separated (default: all)")
    ap.add_argument("--n", type=int, default=800, help="postures per object (default 800)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--candidate", default="default")
    ap.add_argument("--reference", default="reference")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    if args.n < len(SOURCES):
        ap.error(f"--n: at least {len(SOURCES)} postures per object, got {args.n}")
    protocols = {}
    for role in ("reference", "candidate"):
        text = getattr(args, role)
        try:
            protocols[role] = (text, parse_protocol(text))
        except ValueError as exc:
            ap.error(f"--{role}: {exc}")
    summary = measure(args.out, args.objects, args.n, args.seed, protocols["reference"], protocols["candidate"],
                      args.threads)
    print(markdown(summary))
    return 0 if summary["passed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
