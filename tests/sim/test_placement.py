"""Placing the open hand: what :func:`sim.placement.placement_report` computes without the
constraint solve is what a full ``mj_forward`` gives."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from graspaff.rotations import quat_rotate
from sim.controls import hold_control, initial_states, set_state
from sim.hand import synergy_vector
from sim.hand_contract import OPEN
from sim.objects import OBJECTS
from sim.placement import palm_clearance_in, placement_report
from sim.scene import load_scene

FIXTURES = Path(__file__).parent / "fixtures" / "known_good"


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_placement_reads_the_poses_and_contacts_of_a_full_forward(name):
    scene = load_scene(name)
    placed, forward = mujoco.MjData(scene.model), mujoco.MjData(scene.model)
    open_hand = synergy_vector(OPEN, scene.hand_actuators, scene.hand)
    penetrating = 0
    for posture in json.loads((FIXTURES / f"{name}.json").read_text())["postures"]:
        q = np.array(posture["obj_q_hand"])
        for into in (-0.02, 0.0, 0.004, 0.012):  # clear, resting, a few millimetres and a centimetre inside
            p = np.array(posture["obj_p_hand"]) + into * quat_rotate(q, np.array([0.0, 0.0, 1.0]))
            depth, _ = placement_report(scene, placed, p, q)
            state = initial_states(scene, p[None], q[None], forward)[0]
            set_state(scene, forward, state, hold_control(scene, open_hand, 0.0, p, q, "drop"))
            assert placed.ncon == forward.ncon
            np.testing.assert_array_equal(placed.contact.dist[: placed.ncon], forward.contact.dist[: forward.ncon])
            np.testing.assert_array_equal(placed.contact.geom[: placed.ncon], forward.contact.geom[: forward.ncon])
            np.testing.assert_array_equal(placed.geom_xpos, forward.geom_xpos)
            assert palm_clearance_in(scene, placed) == palm_clearance_in(scene, forward)
            penetrating += depth > 0.0
    assert penetrating > 0  # the comparison covered penetrating placements
