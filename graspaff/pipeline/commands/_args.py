"""The subcommands' parser helpers: the subcommand parser and value checks (the argument types
they share with the scripts are :mod:`graspaff.pipeline.arguments`)."""

from __future__ import annotations

import argparse
import math
from typing import Callable


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Append ``(default: X)`` to a flag's help unless the help states its default itself."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            "default" in text
            or action.default is None
            or action.default is False  # a store_true flag (0 is a default to show)
            or action.default == argparse.SUPPRESS
            or not action.option_strings
        ):
            return text
        return text + " (default: %(default)s)"


def add_command(subparsers: argparse._SubParsersAction, name: str, help: str,
                run: Callable[[argparse.Namespace], int], *, description: str) -> argparse.ArgumentParser:
    """Add subcommand ``name`` (one-line ``help``, ``description`` for its ``--help``) that runs ``run``.

    Every flag's help gets its default appended (:class:`Formatter`).
    """
    p = subparsers.add_parser(name, help=help, description=description, formatter_class=Formatter)
    p.set_defaults(func=run)
    return p


def check_at_least(args: argparse.Namespace, low: float, *flags: str) -> None:
    """Refuse (before any work) a flag of ``args`` that is given and below ``low`` or not finite.

    Raises
    ------
    InputError
        Naming the flag (as its ``args`` attribute) and the value.
    """
    from graspaff.exceptions import InputError

    for flag in flags:
        value = getattr(args, flag)
        if value is not None and not (math.isfinite(value) and value >= low):
            raise InputError(f"must be >= {low:g}, got {value!r}", field=flag)
