"""The grip the rollouts report (the scene's ``grip`` contact sensor) is the contacts' normal force."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sim.contacts import grip_forces, hand_object_contacts, normal_force
from sim.grasp_test import close_hand
from sim.objects import OBJECTS
from sim.scene import GRIP_SENSOR_CONTACTS, load_scene

FIXTURES = Path(__file__).parent / "fixtures" / "known_good"


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_grip_sensor_sums_the_normal_force_of_every_hand_object_contact(name):
    posture = next(x for x in json.loads((FIXTURES / f"{name}.json").read_text())["postures"]
                   if x.get("family"))  # a teacher's posture, known good under the test close_hand runs
    scene, data = close_hand(name, posture["obj_p_hand"], posture["obj_q_hand"], posture["synergy"])
    expected = normal_force(scene, data)
    grip, overflow = grip_forces(scene, data.sensordata)
    assert expected > 1.0  # a grasp, not an empty hand
    assert not overflow
    assert grip == pytest.approx(expected, rel=1e-9)
    # the sensor reports twice the contacts a grasp makes at least (11 at most on the mixes, docs/sim.md)
    assert hand_object_contacts(scene, data)[0].size <= GRIP_SENSOR_CONTACTS // 2


def test_grip_is_flagged_when_a_step_has_more_contacts_than_the_sensor_reports():
    scene = load_scene("hammer")
    rows = np.zeros((2, GRIP_SENSOR_CONTACTS, 4))
    rows[:, :, 1] = 1.0  # every reported contact presses with 1 N
    rows[0, :, 0] = GRIP_SENSOR_CONTACTS  # all contacts reported
    rows[1, :, 0] = GRIP_SENSOR_CONTACTS + 1  # one more than reported
    sensordata = np.zeros((2, scene.model.nsensordata))
    sensordata[:, scene.grip_sensor_adr : scene.grip_sensor_adr + 4 * GRIP_SENSOR_CONTACTS] = rows.reshape(2, -1)
    grip, overflow = grip_forces(scene, sensordata)
    np.testing.assert_array_equal(grip, [GRIP_SENSOR_CONTACTS, GRIP_SENSOR_CONTACTS])
    np.testing.assert_array_equal(overflow, [False, True])
