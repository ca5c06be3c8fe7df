"""The synergy search: seeded, clipped to the servos' ranges, improving, and resumable from its log."""

from __future__ import annotations

import numpy as np
import pytest

from graspaff.files import read_jsonl
from sim.hand_contract import get_hand
from sim.scene import load_scene
from sim.synergy_tuning import teacher_score, tune, with_synergies

DEMOS = {"hammer": None}   # the fake scores below read no postures; the scene is the hammer's


def _toward(goal: float):
    """A score that is best when every power target is ``goal`` (counts its calls)."""
    calls = []

    def score(hand, demos, grasp_protocol, n_threads):
        calls.append(1)
        power = np.array([hand.synergy("power")[a] for a in hand.actuators])
        return -float(np.abs(power - goal).sum()), {"hammer": [0, 0]}

    return score, calls


def test_the_search_improves_stays_in_range_and_is_seeded():
    score, _ = _toward(0.3)
    hand, lines = tune("human", DEMOS, iterations=40, seed=3, score=score)
    again, _ = tune("human", DEMOS, iterations=40, seed=3, score=_toward(0.3)[0])
    assert hand == again
    assert lines[-1]["candidate"] == 40 and max(x["score"] for x in lines) > lines[0]["score"]
    best = max(x["score"] for x in lines)
    assert score(hand, DEMOS, None, None)[0] == pytest.approx(best)
    scene = load_scene("hammer")
    low, high = scene.model.actuator_ctrlrange[scene.hand_act].T
    for line in lines:
        for name in ("precision", "power"):
            assert np.all(np.array(line[name]) >= low - 1e-9) and np.all(np.array(line[name]) <= high + 1e-9)
    assert hand.synergy("open") == get_hand("human").synergy("open")


def test_a_search_resumes_from_its_log_without_scoring_again(tmp_path):
    log = tmp_path / "candidates.jsonl"
    first, lines = tune("human", DEMOS, iterations=5, seed=1, score=_toward(0.5)[0], log=log)
    assert len(read_jsonl(log)) == 6
    score, calls = _toward(0.5)
    resumed, more = tune("human", DEMOS, iterations=8, seed=1, score=score, log=log)
    straight, _ = tune("human", DEMOS, iterations=8, seed=1, score=_toward(0.5)[0])
    assert len(calls) == 3 and resumed == straight and more[:6] == lines
    with pytest.raises(ValueError, match="is not what this search draws"):
        tune("human", DEMOS, iterations=8, seed=2, score=score, log=log)


def test_the_teacher_score_weighs_every_grasp_type_alike():
    from sim.teacher.generate import demonstrate

    demos = {"hammer_handle": demonstrate("hammer_handle", 2, seed=4711)}
    value, counts = teacher_score(get_hand("human"), demos, n_threads=1)
    assert counts == {"hammer_handle": [2, 2]} and value == 1.0
    limp = with_synergies(get_hand("human"), {"precision": get_hand("human").synergies[0][1],
                                              "power": get_hand("human").synergies[0][1]})
    value, counts = teacher_score(limp, demos, n_threads=1)
    assert value == 0.0          # a hand that never closes holds nothing
