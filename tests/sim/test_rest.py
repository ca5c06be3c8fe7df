"""A push ends once it is decided: the object at rest in the hand for the rest time, its motion
bounded inside the limits; every edge of the criterion is pinned, and on real grasps the verdicts
are the ones the pushes run to their end give."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from sim.grasp_protocol import DEFAULT_PROTOCOL, REFERENCE_PROTOCOL, PhaseSteps
from sim.rest import rest_stops

DT = DEFAULT_PROTOCOL.timestep  # 1 ms, the step the test runs at
PROTOCOL = dataclasses.replace(REFERENCE_PROTOCOL, stop_at_rest=True)
STEPS = PhaseSteps.of(PROTOCOL, DT)


def _decide(moved, turned, displacement=0.001, rotation=0.01, run=0, first_step=0, protocol=PROTOCOL):
    moved, turned = np.atleast_2d(moved), np.atleast_2d(turned)
    shape = moved.shape
    kept, rested, ended = rest_stops(moved, turned, np.broadcast_to(displacement, shape),
                                        np.broadcast_to(rotation, shape), np.array([run]), first_step,
                                        PhaseSteps.of(protocol, DT), protocol, DT)  # fmt: skip
    return int(kept[0]), int(rested[0]), bool(ended[0])


def _still(n=200, speed=None, turn=None, protocol=PROTOCOL):
    """Increments of an object creeping at exactly the rest rates (the inclusive edge)."""
    speed = protocol.rest_speed if speed is None else speed
    turn = protocol.rest_turn_rate if turn is None else turn
    return np.full(n, speed * DT), np.full(n, turn * DT)


def test_a_push_at_rest_ends_after_exactly_the_rest_time():
    assert STEPS.rest == round(PROTOCOL.rest_time / DT) > 1
    assert _decide(*_still()) == (STEPS.rest, STEPS.rest, True)


@pytest.mark.parametrize("which", ["speed", "turn"])
def test_a_step_just_faster_than_rest_restarts_the_rest(which):
    moved, turned = _still()
    moving = 10
    (moved if which == "speed" else turned)[moving] *= 1.001
    assert _decide(moved, turned)[0] == moving + 1 + STEPS.rest


@pytest.mark.parametrize("which", ["speed", "turn"])
def test_an_object_creeping_just_faster_than_rest_never_ends_its_push(which):
    moved, turned = _still()
    (moved if which == "speed" else turned)[:] *= 1.001
    assert _decide(moved, turned) == (200, 0, False)


@pytest.mark.parametrize("limit", ["displacement", "rotation"])
def test_a_rest_whose_creep_could_reach_the_margin_runs_on(limit):
    """Resting at the edge of the bound: the motion now plus the rest rate times the time left
    equals rest_margin times the limit (inclusive); a hair more and the push runs on."""
    first, n = 100, 200
    left = (STEPS.push - first - np.arange(1, n + 1)) * DT
    rate = PROTOCOL.rest_speed if limit == "displacement" else PROTOCOL.rest_turn_rate
    cap = PROTOCOL.rest_margin * (PROTOCOL.max_displacement if limit == "displacement" else PROTOCOL.max_rotation)
    edge = cap - rate * left  # the motion at which each step sits exactly on the bound
    reaches = STEPS.rest + 30  # the first step on the bound, after the object has rested long enough
    at_edge = {"displacement": 0.001, "rotation": 0.01,
               limit: np.where(np.arange(n) < reaches, edge + 1e-6, edge - 1e-12)}
    assert _decide(*_still(n), first_step=first, **at_edge)[:3:2] == (reaches + 1, True)
    above = {**at_edge, limit: edge + 1e-9}
    assert _decide(*_still(n), first_step=first, **above)[:3:2] == (n, False)


def test_a_rest_carries_over_from_the_rollout_before():
    """Where a push ends does not depend on how it is cut into rollouts."""
    moved, turned = _still(400)
    moved[37] *= 2
    whole = _decide(moved, turned)
    assert whole[2]
    for cut in (1, 40, 50, 61, 62, 63, 64):
        kept, rested, ended = _decide(moved[:cut], turned[:cut])
        if ended:
            assert kept == whole[0]
            continue
        second = _decide(moved[cut:], turned[cut:], run=rested, first_step=cut)
        assert cut + second[0] == whole[0] and second[2], cut


def test_a_diverged_step_is_not_rest():
    moved, turned = _still()
    moved[10] = np.nan
    assert _decide(moved, turned)[0] == 11 + STEPS.rest


def test_the_reference_runs_every_push_to_its_end_and_the_default_stops_at_rest():
    assert not REFERENCE_PROTOCOL.stop_at_rest and DEFAULT_PROTOCOL.stop_at_rest
    assert 0 < DEFAULT_PROTOCOL.rest_margin < 1


@pytest.mark.parametrize("field, value", [("rest_speed", 0.0), ("rest_turn_rate", -1.0), ("rest_time", float("nan")),
                                          ("rest_margin", 1.5), ("rest_margin", 0.0), ("stop_at_rest", 1)])
def test_a_bad_rest_criterion_is_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(PROTOCOL, **{field: value})


@pytest.fixture(scope="module")
def hammer_holds(hammer_known_good):
    """The hammer's known-good postures, with every step recorded, pushes run to their end and
    ended at rest (the default's segments in both, so the steps they share are the same)."""
    from sim.grasp_test import evaluate_postures

    postures = hammer_known_good()
    p = np.array([x["obj_p_hand"] for x in postures])
    q = np.array([x["obj_q_hand"] for x in postures])
    every_step = dataclasses.replace(DEFAULT_PROTOCOL, record_rate=1 / DT)
    return {label: evaluate_postures("hammer", p, q, synergy=[x["synergy"] for x in postures], record=True,
                                     grasp_protocol=dataclasses.replace(every_step, stop_at_rest=rest))
            for label, rest in (("to_end", False), ("at_rest", True))}  # fmt: skip


def test_holding_pushes_end_at_rest_with_the_verdict_of_the_pushes_run_to_their_end(hammer_holds):
    to_end, at_rest = hammer_holds["to_end"], hammer_holds["at_rest"]
    assert to_end.success.all()
    np.testing.assert_array_equal(at_rest.reason, to_end.reason)
    np.testing.assert_array_equal(to_end.push_time, 1.0)
    assert int((at_rest.push_time < 1.0).sum()) >= 6  # 7 of the 18 pushes end early here
    assert (at_rest.push_time >= DEFAULT_PROTOCOL.rest_time).all()


def test_a_push_ended_at_rest_is_judged_on_the_steps_it_ran(hammer_holds):
    """The ended push is the push run to its end cut at its end time: the same steps, and its
    motion is the worst over them."""
    from sim.kinematics import motion_from
    from sim.scene import load_scene

    scene = load_scene("hammer")
    to_end, at_rest = hammer_holds["to_end"], hammer_holds["at_rest"]
    for k in range(len(to_end)):
        full, cut = to_end.records[k], at_rest.records[k]
        for d, phase in enumerate(("push_+x", "push_-x", "push_+y", "push_-y", "push_+z", "push_-z")):
            mine, theirs = cut.phase == phase, full.phase == phase
            ran = int(mine.sum())
            assert ran == round(at_rest.push_time[k, d] / DT)
            np.testing.assert_array_equal(cut.hand_p_obj[mine], full.hand_p_obj[theirs][:ran])
            pose = np.concatenate([full.hand_p_obj, full.hand_q_obj], axis=1)
            disp, rot = motion_from(scene, pose[0], pose[theirs][:ran])
            assert at_rest.push_displacement[k, d] == disp.max() and at_rest.push_rotation[k, d] == rot.max()


EDGES = json.loads((Path(__file__).parent / "fixtures" / "rest_edges.json").read_text())["postures"]


@pytest.mark.parametrize("edge", EDGES, ids=[e["lever"] for e in EDGES])
def test_a_weaker_rest_criterion_ends_a_push_before_its_grasp_gives_way(edge):
    """Postures of the verdict-agreement mix at the edges of the default's criterion
    (``scripts/rest_sweep.py --fixture``): the default ends their pushes late enough to see the
    grasp give way, as the reference does; a shorter rest, a wider margin or faster rest rates end
    a push at a standstill the grasp then breaks out of, and pass it."""
    from sim.grasp_test import evaluate_postures

    p, q = np.array([edge["obj_p_hand"]]), np.array([edge["obj_q_hand"]])
    for grasp_protocol, expected in ((DEFAULT_PROTOCOL, edge["reason"]),
                                     (dataclasses.replace(DEFAULT_PROTOCOL, **edge["weakened"]), "ok")):  # fmt: skip
        result = evaluate_postures(edge["object"], p, q, synergy=edge["synergy"], grasp_protocol=grasp_protocol)
        assert result.reason[0] == expected, (grasp_protocol, result.push_time)


def test_the_default_rest_rates_are_the_documented_ones():
    """Translation alone at just above 1 mm/s, or turning alone at just above 0.01 rad/s, never
    rests (docs/sim.md: the turn rate binds in the sweep; the speed guards a grasp sliding
    without turning)."""
    for speed, turn, decided in ((0.001, 0.0, True), (0.00101, 0.0, False), (0.0, 0.01, True), (0.0, 0.0101, False)):
        assert _decide(*_still(speed=speed, turn=turn), protocol=DEFAULT_PROTOCOL)[2] is decided
    assert PhaseSteps.of(DEFAULT_PROTOCOL, DT).rest == 100 and DEFAULT_PROTOCOL.rest_margin == 0.75
