"""Argument types shared by the subcommands."""

from __future__ import annotations

import argparse


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Append ``(default: X)`` to a flag's help unless the help states its default itself."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            "default" in text
            or action.default in (None, argparse.SUPPRESS, False)
            or not action.option_strings
        ):
            return text
        return text + " (default: %(default)s)"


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
    """``"0,0.01,0.05"`` -> ``(0.0, 0.01, 0.05)``."""
    try:
        return tuple(float(s) for s in csv_list(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
