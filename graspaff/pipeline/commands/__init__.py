"""Subcommands of the ``graspaff`` console script (wired into :mod:`graspaff.pipeline.cli`).

Every module here has ``add_parser(subparsers)``, which adds its subcommand and sets
``func=run`` as the parser default, and ``run(args) -> int``. Bad arguments and bad input files
raise :class:`graspaff.exceptions.InputError` (the message names the flag, or the file and its field)
before anything is written; the CLI turns that into one line ``error: ...`` and exit status 2.
"""

from __future__ import annotations

import argparse

from graspaff.pipeline.commands import demonstrate, evaluate, experiment, fit, report

MODULES = (demonstrate, fit, evaluate, experiment, report)


def add_subcommands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``demonstrate``, ``fit``, ``evaluate``, ``experiment`` and ``report``."""
    for module in MODULES:
        module.add_parser(subparsers)
