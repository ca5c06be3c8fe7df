#!/usr/bin/env python
"""Verdict agreement of a grasp protocol with the reference, on a kept mix of postures.

The measure, its posture mix and its criteria are :mod:`graspaff.pipeline.verdict_agreement`'s.
This prints the tables and exits 1 when a criterion fails.

    .venv/bin/python scripts/verdict_agreement.py --out runs/verdict_agreement
    .venv/bin/python scripts/verdict_agreement.py --candidate "reference:push_load=0" --n 40 --out /tmp/v

``--criteria convergence`` checks the bounds of a converged time step instead of those of an
equivalent cheaper test (``graspaff.pipeline.verdict_agreement.CONVERGENCE_CRITERIA``):

    .venv/bin/python scripts/verdict_agreement.py --reference "default:timestep=0.0005" \
        --criteria convergence --out runs/step_convergence

``--divergence`` keeps every trial's motion and adds where the two tests part: how far apart the
object is at the end of each phase (on a few hundred postures: about 65 kB of results a trial):

    .venv/bin/python scripts/verdict_agreement.py --objects spoon --n 150 --divergence \
        --reference default --candidate "default:timestep=0.002001" --criteria convergence --out runs/chaos

``--candidate`` and ``--reference`` are names of ``sim.grasp_protocol.PROTOCOLS`` or
``NAME:field=value,...`` (that grasp protocol with some fields replaced). Every stage is one
file in ``--out`` (the mix ``mix-OBJECT.npz``, each grasp protocol's results
``results-OBJECT-KEY.json``, the summary ``agreement.json`` and ``agreement.md``); a rerun
reuses every file whose inputs are unchanged, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import argparse

from graspaff.pipeline.verdict_agreement import CRITERIA_SETS, add_mix_arguments, markdown, measure
from sim.grasp_protocol import parse_protocol


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_mix_arguments(ap)
    ap.add_argument("--candidate", default="default")
    ap.add_argument("--reference", default="reference")
    ap.add_argument("--criteria", choices=sorted(CRITERIA_SETS), default="equivalence",
                    help="equivalence: a cheaper test gives the reference's verdicts (default); convergence: the "
                         "reference is the same test at a finer step or another contact model")
    ap.add_argument("--divergence", action="store_true",
                    help="record every trial and report how far apart the object is at the end of each phase")
    args = ap.parse_args(argv)
    protocols = {}
    for role in ("reference", "candidate"):
        text = getattr(args, role)
        try:
            protocols[role] = (text, parse_protocol(text))
        except ValueError as exc:
            ap.error(f"--{role}: {exc}")
    summary = measure(args.out, args.objects, args.n, args.seed, protocols["reference"], protocols["candidate"],
                      args.threads, CRITERIA_SETS[args.criteria], args.divergence)
    print(markdown(summary))
    return 0 if summary["passed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
