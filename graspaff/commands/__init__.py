"""Subcommands of the ``graspaff`` console script (wired into :mod:`graspaff.cli`).

Every module here has ``add_parser(subparsers)``, which adds its subcommand and sets
``func=run`` as the parser default, and ``run(args) -> int``. Bad arguments raise ``ValueError``
(the message names the flag); the CLI turns that into ``error: ...`` and exit status 2.
"""

from __future__ import annotations

import argparse

from graspaff.commands import demonstrate, evaluate, experiment, fit, report

MODULES = (demonstrate, fit, evaluate, experiment, report)


def add_subcommands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``demonstrate``, ``fit``, ``evaluate``, ``experiment`` and ``report``."""
    for module in MODULES:
        module.add_parser(subparsers)
