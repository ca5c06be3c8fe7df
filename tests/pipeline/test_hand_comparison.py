"""The hand comparison: identical postures for every hand, resumable, refusing mixed settings."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from graspaff.exceptions import InputError
from graspaff.files import read_jsonl
from graspaff.pipeline import hand_comparison
from graspaff.pipeline.hand_comparison import Comparison, compare


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    plan = Comparison(out=tmp_path_factory.mktemp("hands"), objects=("hammer_handle",), per_type=2, floor=3,
                      threads=1)
    return plan, compare(plan)


def test_every_hand_is_tested_on_the_same_postures(run):
    plan, lines = run
    assert {(x["source"], x["hand"]) for x in lines} == {(s, h) for s in ("teacher", "teacher_approach", "floor")
                                                         for h in ("human", "shadow")}
    floor = [x for x in lines if x["source"] == "floor"]
    assert [x["trials"] for x in floor] == [3, 3]
    teacher = [x for x in lines if x["source"] == "teacher"]
    assert [g["group"] for g in teacher[0]["groups"]] == ["precision", "power"]
    assert all(g["trials"] == 2 for x in teacher for g in x["groups"])


def test_the_hands_receive_identical_postures(tmp_path, monkeypatch):
    import sim.grasp_test

    calls = []
    real = sim.grasp_test.evaluate_postures

    def spy(name, p, q, **kwargs):
        calls.append((kwargs["hand"], kwargs["grasp_protocol"].approach, np.array(p), np.array(q)))
        return real(name, p, q, **kwargs)

    monkeypatch.setattr(sim.grasp_test, "evaluate_postures", spy)
    compare(Comparison(out=tmp_path, objects=("hammer_handle",), per_type=1, floor=2, threads=1))
    assert [c[0] for c in calls] == ["human", "shadow"] * 3
    for human, shadow in zip(calls[::2], calls[1::2]):
        assert human[1] == shadow[1] and np.array_equal(human[2], shadow[2]) and np.array_equal(human[3], shadow[3])
    assert [c[1] for c in calls[::2]] == [False, True, False]   # teacher, teacher_approach, floor


def test_a_rerun_resumes_and_the_table_has_every_line(run, monkeypatch):
    plan, lines = run

    def never(*args, **kwargs):
        raise AssertionError("a finished line was simulated again")

    monkeypatch.setattr(hand_comparison, "run_one", never)
    assert compare(plan) == lines
    table = (plan.out / "comparison.md").read_text()
    assert "| hammer_handle | teacher | power |" in table and "| object | source | group | human | shadow |" in table
    assert len(read_jsonl(plan.out / "results.jsonl")) == 6


def test_other_settings_and_missing_models_are_refused(run, tmp_path):
    plan, _ = run
    with pytest.raises(InputError, match="results.jsonl: holds results of other settings"):
        compare(Comparison(out=plan.out, objects=plan.objects, per_type=3, floor=3))
    with pytest.raises(InputError, match="models: no model hammer_handle.json in the models folder"):
        compare(Comparison(out=tmp_path, objects=("hammer_handle",), models=tmp_path))
    with pytest.raises(InputError, match="hand: unknown hand 'robot'"):
        compare(Comparison(out=tmp_path, objects=("hammer_handle",), hands=("human", "robot")))


def test_models_come_from_a_fit_folder_or_an_experiment_folder(tmp_path):
    fits = Comparison(out=tmp_path, models=tmp_path / "fits")
    assert fits.model_path("hammer") == tmp_path / "fits" / "hammer.json"
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "config.json").write_text("{}")
    study = Comparison(out=tmp_path, models=tmp_path / "study", run=3, algorithm="fixed")
    assert study.model_path("hammer") == tmp_path / "study" / "models" / "hammer" / "run003_fixed.json"
    with pytest.raises(InputError, match=r"models: no model models/hammer/run003_fixed.json in the models folder"):
        compare(dataclasses.replace(study, objects=("hammer",)))


def test_the_published_comparison_is_the_table_of_its_results():
    folder = Path(__file__).parents[2] / "docs" / "results" / "hands"
    lines = read_jsonl(folder / "results.jsonl")
    assert (folder / "comparison.md").read_text() == hand_comparison.table(lines, ["human", "shadow"])
    assert {(x["object"], x["source"]) for x in lines} == {(o, s) for o in
                                                           ("hammer", "spray_bottle", "plate", "spoon", "hammer_handle")
                                                           for s in hand_comparison.SOURCES}
