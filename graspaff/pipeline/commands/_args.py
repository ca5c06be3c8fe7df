"""The one argument-parsing helper of the subcommands: the subcommand parser, argument types, checks."""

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


def csv_list(text: str) -> tuple[str, ...]:
    """``"a,b"`` -> ``("a", "b")``."""
    items = tuple(s.strip() for s in text.split(",") if s.strip())
    if not items:
        raise argparse.ArgumentTypeError("expected a comma-separated list")
    return items


def csv_ints(text: str) -> tuple[int, ...]:
    """``"1000,250"`` -> ``(1000, 250)``."""
    try:
        return tuple(int(s) for s in csv_list(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None


def csv_floats(text: str) -> tuple[float, ...]:
    """``"0,0.01,0.05"`` -> ``(0.0, 0.01, 0.05)`` (finite numbers only)."""
    try:
        values = tuple(float(s) for s in csv_list(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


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
