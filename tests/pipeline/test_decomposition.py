"""graspaff.pipeline.decomposition: each posture set takes each half (reference point,
orientation) from the source it names, under the component's own offset."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from graspaff.exceptions import InputError
from graspaff.mixture import AffordanceMixture
from graspaff.pipeline import decomposition as cd
from graspaff.rotations import quat_to_matrix
from graspaff.synthetic import two_rings

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "component_decomposition.py"


@pytest.fixture(scope="module")
def fitted():
    data = two_rings(n_per_ring=80, random_state=0)
    model = AffordanceMixture(0, 2, n_init=2, max_iter=20, random_state=0).fit(data.obj_p_hand, data.obj_q_hand)
    own = model.predict(data.obj_p_hand, data.obj_q_hand) == 0
    return model, data.obj_p_hand[own], data.obj_q_hand[own]


def _ref(p, q, s):
    return p + quat_to_matrix(q) @ s


def _same_rows(a, b):
    """Every row of ``a`` is a row of ``b`` (exactly)."""
    return all(np.any(np.all(row == b, axis=1)) for row in a)


def test_each_set_takes_each_half_from_the_source_it_names(fitted):
    model, tp, tq = fitted
    sets = cd.posture_sets(model, 0, tp, tq, 40, np.random.default_rng(1))
    assert list(sets) == list(cd.CASES)
    s = model.offsets_[0]
    p_t, q_t = sets["teacher"]
    assert _same_rows(p_t, tp) and _same_rows(q_t, tq) and len({tuple(r) for r in p_t}) == 40
    c_t = _ref(p_t, q_t, s)
    p_m, q_m = sets["model"]
    c_m = _ref(p_m, q_m, s)
    # shuffled: the teacher's reference points, the teacher's orientations in another order
    p, q = sets["teacher, shuffled"]
    np.testing.assert_allclose(_ref(p, q, s), c_t, atol=1e-12)
    assert sorted(map(tuple, q)) == sorted(map(tuple, q_t)) and not np.array_equal(q, q_t)
    p, q = sets["model c, teacher q"]
    np.testing.assert_allclose(_ref(p, q, s), c_m, atol=1e-12)
    np.testing.assert_array_equal(q, q_t)
    p, q = sets["teacher c, model q"]
    np.testing.assert_allclose(_ref(p, q, s), c_t, atol=1e-12)
    np.testing.assert_array_equal(q, q_m)
    assert not _same_rows(q_m[:1], tq)  # the component's own orientations, not the teacher's
    np.testing.assert_allclose(np.linalg.norm(q_m, axis=1), 1.0, atol=1e-12)


def test_the_models_reference_points_follow_its_gaussian(fitted):
    model, tp, tq = fitted
    rng = np.random.default_rng(2)
    c = np.concatenate([_ref(*cd.posture_sets(model, 1, tp, tq, len(tp), rng)["model"], model.offsets_[1])
                        for _ in range(40)])
    sd = np.sqrt(np.diag(model.covariances_[1]))
    np.testing.assert_allclose(c.mean(axis=0), model.means_[1], atol=4 * sd.max() / np.sqrt(len(c)))
    np.testing.assert_allclose(c.std(axis=0), sd, rtol=0.05)


def test_more_postures_than_the_teacher_has_is_refused(fitted):
    model, tp, tq = fitted
    with pytest.raises(ValueError, match="n: the type has"):
        cd.posture_sets(model, 0, tp, tq, len(tp) + 1, np.random.default_rng(0))


def test_a_run_the_results_do_not_hold_is_refused_by_name(tmp_path):
    fixed = SimpleNamespace(object="hammer", run=0, algorithm="fixed")
    with pytest.raises(InputError, match="results.jsonl: --object/--run: has no learned result of hammer run 0"):
        cd.component_types([fixed], "hammer", 0, tmp_path / "results.jsonl")
    (tmp_path / "results.jsonl").write_text("")
    with pytest.raises(InputError, match="no learned result of hammer run 0"):
        next(cd.decompose(tmp_path, "hammer", 0, 150, 0))
    script = [sys.executable, str(SCRIPT), "--results", str(tmp_path), "--object", "hammer"]
    proc = subprocess.run([*script, "--run", "0"], capture_output=True, text=True)
    assert proc.returncode == 2 and "no learned result of hammer run 0" in proc.stderr
    proc = subprocess.run([*script, "--n", "0"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--n: must be >= 1" in proc.stderr  # argparse's exit, before any work


def test_a_component_without_a_type_is_shown_empty_and_too_large_an_n_refused(tmp_path, fitted, monkeypatch):
    model, tp, tq = fitted
    monkeypatch.setattr(cd, "component_types", lambda *a: ("m.json", [None, 0]))
    monkeypatch.setattr(cd.AffordanceMixture, "load", classmethod(lambda cls, path: model))
    monkeypatch.setattr(cd.Demonstrations, "load", classmethod(
        lambda cls, path: type("D", (), {"labels": np.zeros(len(tp), dtype=int), "obj_p_hand": tp,
                                         "obj_q_hand": tq, "grasp_names": ["ring"]})()))
    lines = []
    with pytest.raises(InputError) as refused:
        lines.extend(cd.decompose(tmp_path, "hammer", 0, len(tp) + 1, 0))
    assert "| 0 | girdle | — |" + " — |" * len(cd.CASES) in lines
    assert str(refused.value).startswith(f"--n: the type has {len(tp)} teacher postures")
