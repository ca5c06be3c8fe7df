"""Known-good grasps of all four objects pass the physical test; moved away or into the object
they fail for the right reason: a shifted copy away from the object loses contact, one pushed
into it penetrates.

Fixtures: ``tests/sim/fixtures/known_good/<object>.json`` (format in
``docs/mjcf_conventions.md``), at least one hand-placed posture per grasp type of
``sim/objects.py`` known good under the default protocol (``"reference"``, the test that judges
the grasp that was placed); each posture lists the protocols of ``sim.PROTOCOLS`` it is known
good under (``"former"``: the test before the reference).
Each object's postures and their two shifted copies run in one batch per protocol.
The spray bottle's trigger grasp must also put the index finger on the trigger.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.grasp_protocol import PROTOCOLS
from sim.grasp_test import close_hand, evaluate_postures
from sim.objects import OBJECTS

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "known_good"
AWAY = 0.15  # along the hand's -z: the open hand is far from the object
INTO = 0.03  # along the hand's +z: the hand starts inside the object (a posture's "into_m" where
#             its fingertips hold the object farther from the palm)


def _load(name: str) -> list[dict]:
    path = FIXTURES / f"{name}.json"
    assert path.is_file(), f"missing known-good fixture {path}"
    data = json.loads(path.read_text())
    assert data["object"] == name
    return data["postures"]




@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_fixture_postures_are_well_formed(name: str) -> None:
    for p in _load(name):
        assert p["synergy"] in ("auto", "precision", "power")
        assert p["protocols"] and set(p["protocols"]) <= set(PROTOCOLS)
        assert np.linalg.norm(p["obj_q_hand"]) == pytest.approx(1.0, abs=1e-9)


def _coverage_cases():
    for name in sorted(OBJECTS):
        for grasp in OBJECTS[name].grasp_names:
            yield pytest.param(name, grasp, id=f"{name}-{grasp}")


@pytest.mark.parametrize("name,grasp", list(_coverage_cases()))  # pytest 10 takes collections only
def test_every_grasp_type_has_a_reference_posture(name: str, grasp: str) -> None:
    assert any(p["grasp_type"] == grasp and "reference" in p["protocols"] for p in _load(name))


@pytest.mark.parametrize("protocol", sorted(PROTOCOLS))
@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_known_good_pass_and_shifted_copies_fail(name: str, protocol: str) -> None:
    # the default protocol gives the reference's verdicts: the same postures must pass under it
    listed_as = "reference" if protocol == "default" else protocol
    postures = [x for x in _load(name) if listed_as in x["protocols"]]
    p = np.array([x["obj_p_hand"] for x in postures], dtype=np.float64)
    q = np.array([x["obj_q_hand"] for x in postures], dtype=np.float64)
    synergy = [x["synergy"] for x in postures]
    hand_z = Rotation.from_quat(q, scalar_first=True).as_matrix()[:, :, 2]
    into = np.array([x.get("into_m", INTO) for x in postures])[:, None]
    n = len(postures)
    results = evaluate_postures(
        name,
        np.concatenate([p, p - AWAY * hand_z, p + into * hand_z]),
        np.concatenate([q, q, q]),
        synergy=synergy * 3,
        grasp_protocol=PROTOCOLS[protocol],
    )
    labels = [f"{x['grasp_type']} #{i}" for i, x in enumerate(postures)]
    good, away, into = results.reason[:n], results.reason[n : 2 * n], results.reason[2 * n :]
    assert list(good) == ["ok"] * n, dict(zip(labels, good))
    assert list(away) == ["no_contact"] * n, dict(zip(labels, away))
    assert list(into) == ["penetration"] * n, dict(zip(labels, into))


def _hand_contacts(name: str, posture: dict) -> set[tuple[str, str]]:
    """(object geom, hand body) pairs in contact after the close phase of a fixture posture."""
    scene, data = close_hand(name, np.array(posture["obj_p_hand"]), np.array(posture["obj_q_hand"]), posture["synergy"])
    model = scene.model

    def names(geom: int) -> tuple[str, str]:
        body = model.geom_bodyid[geom]
        return (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom), mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body))

    pairs = set()
    for contact in data.contact[: data.ncon]:
        (g1, b1), (g2, b2) = names(contact.geom1), names(contact.geom2)
        if b1.startswith(f"{name}/") and b2.startswith("hand/"):
            pairs.add((g1, b2))
        elif b2.startswith(f"{name}/") and b1.startswith("hand/"):
            pairs.add((g2, b1))
    return pairs


@pytest.mark.parametrize(
    "posture",
    [p for p in _load("spray_bottle") if p["grasp_type"] == "trigger_power"],
    ids=lambda p: "family" if p.get("family") else "hand-placed",
)
def test_spray_bottle_trigger_power_has_the_index_on_the_trigger(posture: dict) -> None:
    pairs = _hand_contacts("spray_bottle", posture)
    on_trigger = {body for geom, body in pairs if geom == "spray_bottle/trigger"}
    on_neck = {body for geom, body in pairs if geom == "spray_bottle/neck"}
    assert on_trigger & {"hand/index_middle", "hand/index_distal"}, pairs
    assert on_neck & {"hand/ring_distal", "hand/ring_middle", "hand/little_distal", "hand/little_middle"}, pairs
