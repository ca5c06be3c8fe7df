"""graspaff.pipeline.seeds.run_draw is the experiment's draw: the run task's sets, seeds and
offset, and what the scripts that repeat a run (race agreement, fixed-best offsets) select from,
for every algorithm, fixed-best included."""

from __future__ import annotations

import numpy as np
import pytest

from graspaff.algorithms import ALGORITHMS
from graspaff.files import read_jsonl
from graspaff.offsets import best_fixed_offset
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.layout import demonstrations_path
from graspaff.pipeline.racing import race_record, summary_table
from graspaff.pipeline.registry import load_demonstrations
from graspaff.pipeline.runner import run_experiment
from graspaff.pipeline.seeds import DRAW_NAMES, run_draw, stage_seed

TINY = ExperimentConfig(objects=("hammer",), runs=1, attempts=2, steps=3, max_components=2, samples_back=0,
                        n_per_type=12, draw=(10, 4, 4, 6), seed=3)


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    """A tiny experiment without physics: its demonstrations and its results lines by algorithm."""
    out = tmp_path_factory.mktemp("draw")
    run_experiment(TINY, out, executor="serial", progress=False, use_cache=False)
    lines = {r["algorithm"]: r for r in read_jsonl(out / "results.jsonl")}
    return load_demonstrations(demonstrations_path(out, "hammer")), lines


def test_the_draw_is_disjoint_of_the_configured_sizes_and_seeded_per_stage(experiment):
    demos, _ = experiment
    draw = run_draw(demos, "hammer", 0, "learned", TINY.seed, TINY.draw)
    assert [len(draw.indices[k]) for k in DRAW_NAMES] == list(TINY.draw)
    assert len(np.unique(np.concatenate(list(draw.indices.values())))) == sum(TINY.draw)
    assert draw.seeds == {stage: stage_seed(TINY.seed, "hammer", name, 0) for stage, name in
                          (("draw", "draw"), ("select", "select_learned"), ("sample", "sample_learned"),
                           ("sim", "sim_learned"))}
    other = run_draw(demos, "hammer", 1, "learned", TINY.seed, TINY.draw)
    assert not np.array_equal(other.indices["train"], draw.indices["train"])
    p, q = draw.sets(demos)["test"]
    np.testing.assert_array_equal(p, demos.obj_p_hand[draw.indices["test"]])
    np.testing.assert_array_equal(q, demos.obj_q_hand[draw.indices["test"]])


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_run_task_records_the_draws_seeds_and_offset(experiment, algorithm):
    demos, lines = experiment
    draw = run_draw(demos, "hammer", 0, algorithm, TINY.seed, TINY.draw)
    line = lines[algorithm]
    assert line["stage_seeds"] == {"draw": draw.seeds["draw"], "select": draw.seeds["select"]}
    np.testing.assert_array_equal(line["fixed_offset"], draw.offset)
    train = draw.indices["train"]
    expected = (best_fixed_offset(demos.obj_p_hand[train], demos.obj_q_hand[train], demos.labels[train],
                                  demos.fixed_offset)
                if algorithm == "fixed-best" else demos.fixed_offset)
    np.testing.assert_array_equal(draw.offset, expected)
    assert draw.offset_mode == ("learned" if algorithm == "learned" else "fixed")


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_race_agreement_selects_the_experiments_model(experiment, algorithm):
    """Its exact selection is the run's (fixed-best included: it once passed ``offset="fixed-best"``)."""
    demos, lines = experiment
    record = race_record(demos, "hammer", 0, algorithm, (1, 1), TINY)
    line = lines[algorithm]
    assert record["exact_choice"] == [line["n_watson"], line["n_girdle"]]
    assert record["exact_icl_val_b"] == min(row["icl_val_b"] for row in line["selection_table"])
    assert record["same_optimum"] <= record["same_choice"] and record["same_parameters"] <= record["same_choice"]
    (row,) = summary_table([record])[2:]
    assert row.startswith(f"| hammer | {algorithm} | (1, 1) | 1 | ")
