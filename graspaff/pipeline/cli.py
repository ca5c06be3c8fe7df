"""Command-line entry point: ``graspaff <command>`` (also ``python -m graspaff``).

Commands (one module each in :mod:`graspaff.pipeline.commands`)
-------------------------------------------------------------
demo
    The main job: hammer demonstrations -> reduced experiment (both algorithms) -> sampled-back
    physics -> report, in a few minutes on two cores.
demonstrate, fit, evaluate, experiment, report
    The pipeline's stages, one file format between each (see ``graspaff <command> --help``).
import-object
    An object folder from a user's OBJ/STL/PLY mesh (``sim.mesh_import``), which every
    ``--object`` of the testbed's commands takes.
tworings
    Fit the affordance model (learned and fixed offset) on the synthetic two-ring set and
    print the learned components next to the truth (no simulator needed).

Only the command being run builds its full parser, so a command that needs only the learning
library (``report``, ``tworings``) never imports the testbed ``sim`` (and so MuJoCo).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Sequence

from graspaff.exceptions import InputError
from graspaff.pipeline.commands import MODULES


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with one subparser per command.

    Parameters
    ----------
    command : str, optional
        Build only this command's flags in full (the others get their name and help line);
        ``None`` or an unknown name builds every command.
    """
    parser = argparse.ArgumentParser(prog="graspaff", description="Learned grasp affordances.")
    sub = parser.add_subparsers(dest="command", required=True)
    full = command if command in {m.NAME for m in MODULES} else None
    for module in MODULES:
        if full is None or module.NAME == full:
            module.add_parser(sub)
        else:
            sub.add_parser(module.NAME, help=module.HELP)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    A bad argument or input file (:class:`graspaff.exceptions.InputError`) ends the command with
    one line ``graspaff <command>: error: <message>`` on stderr and exit status 2, as argparse
    does for malformed flags. Ctrl-C or SIGTERM ends it with exit status 130 after its cleanup
    (an experiment logs the invocation; every finished task is already on disk). Any other
    exception is a bug and keeps its traceback.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    # the top-level parser has no flags but --help, so the first other word names the command
    parser = build_parser(next((a for a in argv if not a.startswith("-")), None))
    args = parser.parse_args(argv)
    previous = _interrupt_on_sigterm()
    try:
        return args.func(args)
    except InputError as exc:
        parser.exit(2, f"graspaff {args.command}: error: {exc}\n")
    except KeyboardInterrupt:
        print(f"graspaff {args.command}: interrupted; everything finished is kept: run the same command "
              "again to resume", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _interrupt_on_sigterm():
    """Handle SIGTERM (``kill``, a cluster scheduler's end of job) as Ctrl-C, so a long run's
    ``finally`` blocks (the invocation log, the executor's shutdown) still run; returns the
    handler it replaced (None off the main thread, where signals cannot be handled)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


if __name__ == "__main__":
    sys.exit(main())
