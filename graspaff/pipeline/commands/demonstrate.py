"""``graspaff demonstrate``: generate a demonstration data set (and optionally its tracker log).

::

    graspaff demonstrate --object hammer --out runs/hammer.npz [--seed 0] [--n-per-type 1000]
        [--no-noise] [--validate-in-sim] [--log runs/hammer.log] [--log-orientation euler]
        [--log-units in] [--artefact]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from graspaff.pipeline.commands._args import add_command, check_at_least

NAME = "demonstrate"
HELP = "generate synthetic teacher demonstrations of an object"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from sim.objects import OBJECTS

    p = add_command(subparsers, NAME, HELP, run,
                    description="Generate synthetic demonstrations (NPZ data set, optional tracker log).")
    # not argparse choices: an imported object's folder gets the teacher's own one-line refusal
    p.add_argument("--object", required=True, help=f"object name ({', '.join(OBJECTS)})")
    p.add_argument("--out", required=True, help="output data set (.npz)")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--n-per-type", type=int, default=None,
                   help="frames per grasp type (default: the counts of docs/spec.md §5 for the object)")
    p.add_argument("--no-noise", action="store_true", help="switch the tracker noise off")
    p.add_argument("--validate-in-sim", action="store_true",
                   help="keep only postures that pass the physical grasp test")
    p.add_argument("--artefact", action="store_true", help="switch the cable artefact on")
    p.add_argument("--log", default=None, help="also write the session's tracker log here")
    p.add_argument("--log-units", choices=("cm", "in"), default="cm", help="length unit of the log")
    p.add_argument("--log-orientation", choices=("quaternion", "euler"), default="quaternion",
                   help="orientation columns of the log")
    p.add_argument("--threads", type=int, default=None, help="grasp-test threads (default: all cores)")
    return p


def run(args: argparse.Namespace) -> int:
    """Run the sub-command; prints a JSON summary and returns the exit status (0 = success)."""
    from graspaff.demonstrations import npz_path
    from graspaff.exceptions import InputError
    from graspaff.files import check_output_file
    from sim.teacher.generate import demonstrate_with_recording
    from sim.teacher.tracker import CableArtefact
    from sim.teacher.tracker_log import write_log

    check_at_least(args, 1, "n_per_type", "threads")
    check_at_least(args, 0, "seed")
    out = check_output_file(npz_path(args.out), "out")
    if args.log:
        check_output_file(args.log, "log")
        if Path(args.log).absolute() == out.absolute():
            raise InputError(f"{args.log} is also the --out file", field="log")
    demo, recording = demonstrate_with_recording(
        args.object,
        args.n_per_type,
        seed=args.seed,
        noise=not args.no_noise,
        validate_in_sim=args.validate_in_sim,
        artefact=CableArtefact() if args.artefact else None,
        n_threads=args.threads,
    )
    if args.log:  # the log first: a failure there leaves no data set without its log
        write_log(args.log, recording, units=args.log_units, orientation=args.log_orientation)
    path = demo.save(out)
    summary = {"out": str(path), "object": demo.object_name, "n": len(demo), "counts": demo.counts()}
    if args.validate_in_sim:
        summary["sim_success_rate"] = dict(zip(demo.grasp_names, demo.sim_success_rate.tolist()))
    if args.log:
        summary["log"] = args.log
    print(json.dumps(summary))
    return 0
