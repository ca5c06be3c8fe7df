"""Known-good grasps of all four objects pass the physical test; moved away or into the object
they fail for the right reason (issue 3, "Known-good, known-bad").

Fixtures: ``tests/sim/fixtures/known_good/<object>.json`` (format in
``docs/mjcf_conventions.md``), at least one hand-placed posture per grasp type of
``sim/objects.py``. Each object's postures and their two shifted copies run in one batch.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim.grasp_test import evaluate_postures
from sim.objects import OBJECTS

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "known_good"
AWAY = 0.15  # along the hand's -z: the open hand is far from the object
INTO = 0.03  # along the hand's +z: the hand starts inside the object


def _load(name: str) -> list[dict]:
    path = FIXTURES / f"{name}.json"
    assert path.is_file(), f"missing known-good fixture {path}"
    data = json.loads(path.read_text())
    assert data["object"] == name
    return data["postures"]


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_fixture_covers_every_grasp_type(name: str) -> None:
    postures = _load(name)
    assert {p["grasp_type"] for p in postures} == set(OBJECTS[name].grasp_names)
    for p in postures:
        assert p["synergy"] in ("auto", "precision", "power")
        assert np.linalg.norm(p["obj_q_hand"]) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_known_good_pass_and_shifted_copies_fail(name: str) -> None:
    postures = _load(name)
    p = np.array([x["obj_p_hand"] for x in postures], dtype=np.float64)
    q = np.array([x["obj_q_hand"] for x in postures], dtype=np.float64)
    synergy = [x["synergy"] for x in postures]
    hand_z = Rotation.from_quat(q, scalar_first=True).as_matrix()[:, :, 2]
    n = len(postures)
    results = evaluate_postures(
        name,
        np.concatenate([p, p - AWAY * hand_z, p + INTO * hand_z]),
        np.concatenate([q, q, q]),
        synergy=synergy * 3,
    )
    labels = [f"{x['grasp_type']} #{i}" for i, x in enumerate(postures)]
    good, away, into = results.reason[:n], results.reason[n : 2 * n], results.reason[2 * n :]
    assert list(good) == ["ok"] * n, dict(zip(labels, good))
    assert list(away) == ["no_contact"] * n, dict(zip(labels, away))
    assert list(into) == ["penetration"] * n, dict(zip(labels, into))
