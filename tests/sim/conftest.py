"""Fixtures shared by the sim tests."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Callable

import pytest

KNOWN_GOOD = Path(__file__).parent / "fixtures" / "known_good"


@pytest.fixture(scope="session")
def hammer_known_good() -> Callable[[str | None], list[dict]]:
    """``pick(grasp_type=None)``: the hammer's fixture postures known good under the reference
    protocol (and so the default), in the file's order, those of ``grasp_type`` if given; each call
    returns fresh copies, so a test may change them."""
    postures = [x for x in json.loads((KNOWN_GOOD / "hammer.json").read_text())["postures"]
                if "reference" in x["protocols"]]

    def pick(grasp_type: str | None = None) -> list[dict]:
        return copy.deepcopy([x for x in postures if grasp_type in (None, x["grasp_type"])])

    return pick
