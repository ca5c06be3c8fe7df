"""The rest criterion's sweep judges recorded pushes as the grasp test would end them: a grasp that
rests shorter than the rest time and then gives way stays a slip; a shorter rest time passes it,
and that posture is the rest time's edge."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from graspaff.pipeline.rest_sweep import edge_postures, judge, sweep
from sim.grasp_protocol import DEFAULT_PROTOCOL

DT = 0.002
STEPS = 500


def _records() -> dict[str, np.ndarray]:
    """Two postures: one at rest in every push; one that rests 0.08 s in its first push and then
    runs away at 0.5 m/s (the reference: ok and slip)."""
    shape = (2, 6, STEPS)
    moved, turned = np.zeros(shape), np.zeros(shape)
    displacement, rotation = np.full(shape, 0.001), np.full(shape, 0.01)
    rests = 40  # steps: shorter than the default's 0.1 s, longer than 0.05 s
    moved[1, 0, rests:] = 0.5 * DT
    displacement[1, 0, rests:] = 0.001 + np.cumsum(moved[1, 0, rests:])
    return {"reason": np.array(["ok", "slip"]), "settle": np.full((2, 2), 0.001), "moved": moved, "turned": turned,
            "displacement": displacement, "rotation": rotation}


def test_a_grasp_that_gives_way_after_a_short_rest_stays_a_slip_under_the_default():
    arrays = _records()
    verdict = judge(arrays, DEFAULT_PROTOCOL, DT)
    assert list(verdict["reason"]) == ["ok", "slip"]
    assert (verdict["kept"][0] == round(DEFAULT_PROTOCOL.rest_time / DT)).all()  # decided once rested
    assert verdict["kept"][1, 0] == STEPS  # never at rest long enough: run to its end
    shorter = judge(arrays, dataclasses.replace(DEFAULT_PROTOCOL, rest_time=0.05), DT)
    assert list(shorter["reason"]) == ["ok", "ok"] and shorter["kept"][1, 0] == 25


def test_the_sweep_counts_agreement_and_steps_and_the_edge_is_that_posture():
    arrays = _records()
    rows, lines = sweep({"hammer": arrays}, [(DEFAULT_PROTOCOL.rest_speed, DEFAULT_PROTOCOL.rest_turn_rate)],
                        [DEFAULT_PROTOCOL.rest_time, 0.05], [DEFAULT_PROTOCOL.rest_margin], DT)
    assert [r["agreement"] for r in rows] == [1.0, 0.5]
    assert rows[1]["objects"]["hammer"] == {"agreement": 0.5, "success_change": 0.5, "flips": 1}
    assert rows[0]["push_steps_left"] == pytest.approx((6 * 50 + 5 * 50 + STEPS) / (12 * STEPS))
    assert len(lines) == 4 and lines[3].startswith("| 1 | 0.01 | 0.05 | 0.75 | 50.00 % | hammer 50.00 % | +50.00 |")
    mixes = {"hammer": {"obj_p_hand": np.zeros((2, 3)), "obj_q_hand": np.tile([1.0, 0, 0, 0], (2, 1)),
                        "synergy": np.array(["auto", "power"])}}
    (edge,) = edge_postures({"hammer": arrays}, mixes, DT)
    assert (edge["lever"], edge["index"], edge["reason"], edge["weakened_reason"]) == ("rest_time", 1, "slip", "ok")
    assert edge["weakened"] == {"rest_time": DEFAULT_PROTOCOL.rest_time * 0.5} and edge["synergy"] == "power"
