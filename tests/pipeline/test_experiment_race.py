"""Model selection's race is a recorded experiment setting: flag -> config -> select_model ->
records; an exact selection keeps the fingerprint of the folders made before racing."""

import json
from pathlib import Path

import pytest

from graspaff.exceptions import InputError
from graspaff.files import read_jsonl
from graspaff.pipeline.cli import main as cli
from graspaff.pipeline.config import DEFAULT_RACE, DEFAULT_SEQUENTIAL, ExperimentConfig
from graspaff.pipeline.layout import demonstrations_path
from graspaff.pipeline.racing import race_record, replay_record, replay_table
from graspaff.pipeline.registry import load_demonstrations
from graspaff.pipeline.seeds import run_draw
from graspaff.selection import select_model

#: One object, one run, no physics; 4 attempts, so that a race keeping 1 of them after 1 step
#: ends elsewhere than the exact selection.
TINY = ["--objects", "hammer", "--algorithms", "learned,fixed", "--runs", "1", "--attempts", "4", "--steps", "3",
        "--max-components", "2", "--samples-back", "0", "--n-per-type", "30", "--draw", "24,8,8,12", "--seed", "3",
        "--executor", "serial", "--quiet"]
FULL_STUDY = Path(__file__).resolve().parents[2] / "docs" / "results" / "full-study"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for name, race in (("raced", "1,1"), ("exact", "off")):
        out[name] = tmp_path_factory.mktemp(name)
        assert cli(["experiment", *TINY, "--race", race, "--out", str(out[name])]) == 0
    return out


def _tables(folder: Path, race):
    """Each algorithm's results-line table, and the table select_model gives its draw with ``race``."""
    demos = load_demonstrations(demonstrations_path(folder, "hammer"))
    for line in read_jsonl(folder / "results.jsonl"):
        draw = run_draw(demos, "hammer", 0, line["algorithm"], 3, (24, 8, 8, 12))
        sets = draw.sets(demos)
        _, table = select_model(sets["train"], sets["val_a"], sets["val_b"], 2, race=race,
                                **draw.select_params(4, 3, 4.0))
        yield line["selection_table"], [row.to_dict() for row in table]


def test_the_race_is_recorded_and_passed_to_model_selection(runs):
    fingerprints = {k: json.loads((f / "config.json").read_text())["fingerprint"] for k, f in runs.items()}
    assert fingerprints["raced"]["race"] == [1, 1] and "race" not in fingerprints["exact"]
    for line in read_jsonl(runs["raced"] / "results.jsonl"):
        assert line["params"]["race"] == [1, 1]
    raced = list(_tables(runs["raced"], (1, 1)))
    exact = list(_tables(runs["exact"], None))
    assert all(stored == selected for stored, selected in raced + exact)
    # able to fail: the race changes what the selection finds
    assert [stored for stored, _ in raced] != [stored for stored, _ in exact]


def test_changing_the_race_is_refused(runs, capsys):
    with pytest.raises(SystemExit):
        cli(["experiment", *TINY, "--race", "1,2", "--out", str(runs["raced"])])
    assert "different configuration (differs in ['race'])" in capsys.readouterr().err


def test_a_race_that_changes_nothing_is_the_exact_selection(runs, capsys):
    """A race keeping at least as many attempts as there are, or starting after the last step,
    is the exact selection: its fingerprint is the exact one's, so the exact folder resumes
    under it (and an old folder of a small experiment under a default that races)."""
    assert ExperimentConfig(attempts=4, steps=3, race=(3, 10)).selection_race() is None
    assert ExperimentConfig(attempts=4, steps=3, race=(3, 2)).selection_race() is None
    assert ExperimentConfig(attempts=4, steps=3, race=(2, 3)).selection_race() == (2, 3)
    assert (ExperimentConfig(attempts=4, steps=3, race=(3, 10)).fingerprint()
            == ExperimentConfig(attempts=4, steps=3, race=None).fingerprint())
    argv = [a for a in TINY if a != "--quiet"]
    assert cli(["experiment", *argv, "--race", "1,4", "--out", str(runs["exact"])]) == 0
    assert "2 results in" in capsys.readouterr().out


def test_an_old_folder_reads_as_exact_and_keeps_its_fingerprint():
    """The full study was made before racing: its config.json has no race, and the exact
    selection of the same settings has exactly its fingerprint, so it resumes."""
    saved = json.loads((FULL_STUDY / "config.json").read_text())["fingerprint"]
    assert "race" not in saved and "sequential" not in saved
    assert ExperimentConfig(race=None, sequential=None).fingerprint() == saved
    assert ExperimentConfig(race=(4, 5), sequential=None).fingerprint() == {**saved, "race": [4, 5]}
    assert ExperimentConfig(race=None, sequential=(300, 25)).fingerprint() == {**saved, "sequential": [300, 25]}
    default = ExperimentConfig().fingerprint()
    assert default == {**saved, **({} if DEFAULT_RACE is None else {"race": list(DEFAULT_RACE)}),
                       **({} if DEFAULT_SEQUENTIAL is None else {"sequential": list(DEFAULT_SEQUENTIAL)})}
    line = next(iter(read_jsonl(FULL_STUDY / "results.jsonl")))
    assert "race" not in line["params"] and "sequential" not in line["params"]


@pytest.mark.parametrize("race", [(0, 10), (3, 0), (3,), (3, 10, 1), (3.0, 10), (True, 10), "3,10"])
def test_a_bad_race_is_refused_naming_it(race):
    with pytest.raises(InputError, match=r"^race: must be \(steps, keep\), two integers >= 1, or None"):
        ExperimentConfig(objects=("hammer",), race=race).validate()


@pytest.mark.parametrize("text", ["3", "3,10,1", "fast", "3,x"])
def test_a_malformed_race_flag_is_a_usage_error(text, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli(["experiment", *TINY, "--race", text, "--out", str(tmp_path / "never")])
    assert exc.value.code == 2 and "argument --race" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_a_replayed_race_chooses_what_the_race_chooses(runs):
    """One exact selection's attempts tell what each schedule would choose: what the raced
    selection itself chooses (:func:`race_record`), and the exact choice where the race never
    starts. 8 attempts of 5 steps, so that some races end elsewhere."""
    demos = load_demonstrations(demonstrations_path(runs["exact"], "hammer"))
    config = ExperimentConfig(objects=("hammer",), runs=1, attempts=8, steps=5, max_components=2, samples_back=0,
                              n_per_type=30, draw=(24, 8, 8, 12), seed=3)
    schedules = [(1, 1), (2, 1), (1, 2), (3, 2), (5, 1), (2, 8)]
    elsewhere = []
    for algorithm in ("learned", "fixed"):
        replay = replay_record(demos, "hammer", 0, algorithm, schedules, config)
        for s, got in zip(schedules, replay["schedules"]):
            raced = race_record(demos, "hammer", 0, algorithm, s, config)
            for key in ("exact_choice", "exact_icl_val_b"):
                assert replay[key] == raced[key]
            assert got["race"] == list(s) and got["choice"] == raced["raced_choice"]
            assert got["icl_val_b"] == pytest.approx(raced["raced_icl_val_b"], rel=1e-12)
            for key in ("same_choice", "same_optimum"):
                assert got[key] == raced[key]
            if got["same_choice"]:
                assert got["mean_shift_m"] == pytest.approx(raced["mean_shift_m"], rel=1e-6, abs=1e-12)
            if s[0] >= config.steps or s[1] >= config.attempts:  # never starts: the exact selection
                assert got["same_optimum"] and got["mean_shift_m"] == 0.0
            steps, keep = min(s[0], 5), min(s[1], 8)
            assert got["em_fraction"] == pytest.approx((steps * 8 + (5 - steps) * keep) / 40)
            elsewhere.append(not got["same_optimum"])
    assert any(elsewhere)  # able to fail: some race ends elsewhere
    table = replay_table([replay])
    assert table[2].startswith("| (1, 1) | 30% | 1 | ") and len(table) == 2 + len(schedules)


def test_the_default_race_keeps_a_selection_a_weaker_race_loses():
    """The experiment's own draw of the bare handle, run 23, fixed offset (docs/mixture.md,
    "Racing"): the default race keeps the exact selection's combination and its optimum (ICL on
    validation set B within 1e-6 relative, means within 0.1 mm: the decision's "same model");
    a race of 2 steps keeping 3 attempts, less EM work, chooses another combination."""
    from graspaff.pipeline.seeds import stage_seed
    from sim.teacher import demonstrate

    config = ExperimentConfig(objects=("hammer_handle",), algorithms=("fixed",))
    demos = demonstrate("hammer_handle", config.n_per_type,
                        seed=stage_seed(config.seed, "hammer_handle", "demonstrations"))
    replay = replay_record(demos, "hammer_handle", 23, "fixed", [DEFAULT_RACE, (2, 3)], config)
    default, weaker = replay["schedules"]
    assert default["same_choice"] and default["mean_shift_m"] <= 1e-4
    assert abs(default["icl_val_b"] - replay["exact_icl_val_b"]) <= 1e-6 * abs(replay["exact_icl_val_b"])
    assert not weaker["same_choice"]
