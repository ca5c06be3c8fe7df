"""Retargeting a hand's synergies: a hand onto itself recovers its own targets; the Shadow Hand's
published synergies are the search's best from the retargeted start (docs/results/hands/)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from graspaff.files import read_jsonl
from sim.hand_contract import get_hand
from sim.retargeting import _couplings, _Pads, retarget
from sim.scene import load_scene


@pytest.fixture(scope="module")
def onto_shadow():
    return retarget("human", "shadow")


def test_a_hand_retargeted_onto_itself_gets_its_own_pads_back():
    targets, residual = retarget("human", "human", starts=2)
    human = get_hand("human")
    pads = _Pads(human, 0.5)
    for name in ("open", "precision", "power"):
        own = np.array([human.synergy(name)[a] for a in human.actuators])
        assert residual[name] < 1e-3                                        # within a millimetre
        assert np.abs(pads.at(targets[name]) - pads.at(own)).max() < 2e-3


def test_the_shadow_hands_synergies_are_the_searchs_best_from_the_retargeted_start(onto_shadow):
    targets, residual = onto_shadow
    log = read_jsonl(Path(__file__).parents[2] / "docs" / "results" / "hands" / "shadow_tuning.jsonl")
    for name in ("precision", "power"):
        # the search (scripts/tune_synergies.py) started from the retargeted targets ...
        assert log[0][name] == pytest.approx(targets[name].tolist(), abs=2e-3), name   # rounded to 1e-3
        assert residual[name] < 0.02        # the longer robot fingers end within 2 cm of the person's
    # ... and hand.json holds its best candidate, rounded to 1e-3
    best = max(log, key=lambda line: (line["score"], line["candidate"]))
    shadow = get_hand("shadow")
    for name in ("precision", "power"):
        assert [shadow.synergy(name)[a] for a in shadow.actuators] == pytest.approx(best[name], abs=5e-4)
    # open is the robot's own rest (straight), not retargeted: matching straight human fingers
    # would curl the longer robot fingers into where objects lie
    assert set(shadow.synergy("open").values()) == {0.0}


def test_the_shadow_hands_distal_joints_follow_their_tendon():
    scene = load_scene("hammer_handle", "shadow")
    couplings = _couplings(scene)
    assert len(couplings) == 4                                  # FF, MF, RF, LF: J0 follows J1
    for driven, driving, ratio, _ in couplings:
        assert ratio == pytest.approx(0.00805 / 0.00705)
