"""The bounds cache: a hit simulates nothing, every input changes the key, a bad entry is refused."""

import json
import multiprocessing
import re

import pytest

import graspaff.pipeline.tasks as tasks
from graspaff.exceptions import InputError
from graspaff.pipeline import cache
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.runner import run_experiment
from graspaff.provenance import library_versions

TINY = ExperimentConfig(objects=("hammer",), runs=1, attempts=1, steps=2, max_components=1, samples_back=4,
                        n_per_type=12, draw=(10, 4, 4, 6), seed=3)


@pytest.fixture
def counted(monkeypatch):
    """Count the bounds simulations of the serial executor (it runs tasks in this process)."""
    calls = []
    real = tasks.bounds_task

    def wrapper(task):
        calls.append(task["object"])
        return real(task)

    monkeypatch.setattr(tasks, "bounds_task", wrapper)
    return calls


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    """One tiny experiment with its own cache: (output folder, cache folder, records)."""
    root = tmp_path_factory.mktemp("cached")
    records = run_experiment(TINY, root / "one", executor="serial", progress=False, cache_dir=root / "cache")
    return root / "one", root / "cache", records


def _entry(cache_dir):
    (path,) = (cache_dir / "bounds").glob("hammer-*.json")
    return path


def _strip(records):
    return [{k: v for k, v in r.to_dict().items() if k != "timing"} for r in records]


def test_a_second_experiment_simulates_no_baseline_and_gets_the_same_numbers(first, tmp_path, counted):
    out, cache_dir, records = first
    entry = _entry(cache_dir)
    mtime = entry.stat().st_mtime_ns
    again = run_experiment(TINY, tmp_path / "two", executor="serial", progress=False, cache_dir=cache_dir)
    assert counted == []
    assert entry.stat().st_mtime_ns == mtime
    assert _strip(again) == _strip(records)
    one = json.loads((out / "bounds" / "hammer.json").read_text())
    two = json.loads((tmp_path / "two" / "bounds" / "hammer.json").read_text())
    assert one["source"] == {"origin": "computed", "cache_entry": str(entry)}
    assert two["source"] == {"origin": "cache", "cache_entry": str(entry)}
    for part in ("ceiling_auto", "ceiling_own", "floor"):
        assert two[part] == one[part]


def test_no_cache_simulates_and_writes_nothing_to_the_cache(first, tmp_path, counted):
    _, cache_dir, records = first
    before = sorted(cache_dir.rglob("*"))
    again = run_experiment(TINY, tmp_path / "two", executor="serial", progress=False, cache_dir=cache_dir,
                           use_cache=False)
    assert counted == ["hammer"] and sorted(cache_dir.rglob("*")) == before
    assert _strip(again) == _strip(records)
    b = json.loads((tmp_path / "two" / "bounds" / "hammer.json").read_text())
    assert b["source"] == {"origin": "computed", "cache_entry": None}


def test_the_cli_flags_choose_the_cache(tmp_path, capsys):
    from graspaff.pipeline.cli import main as cli

    args = ["experiment", "--objects", "hammer", "--runs", "1", "--attempts", "1", "--steps", "2",
            "--max-components", "1", "--samples-back", "3", "--n-per-type", "12", "--draw", "10,4,4,6",
            "--quiet", "--executor", "serial"]
    assert cli([*args, "--out", str(tmp_path / "a"), "--cache-dir", str(tmp_path / "c")]) == 0
    assert len(list((tmp_path / "c" / "bounds").glob("hammer-*.json"))) == 1
    with pytest.raises(SystemExit):
        cli([*args, "--out", str(tmp_path / "b"), "--cache-dir", str(tmp_path / "c"), "--no-cache"])
    assert "not allowed with" in capsys.readouterr().err


def test_the_default_cache_location(monkeypatch, tmp_path):
    monkeypatch.setenv("GRASPAFF_CACHE", str(tmp_path / "g"))
    assert cache.default_cache_dir() == tmp_path / "g"
    monkeypatch.delenv("GRASPAFF_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert cache.default_cache_dir() == tmp_path / "x" / "graspaff"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "h"))
    assert cache.default_cache_dir() == tmp_path / "h" / ".cache" / "graspaff"


@pytest.fixture(scope="module")
def demos(first):
    from graspaff.pipeline.registry import load_demonstrations

    return load_demonstrations(first[0] / "demonstrations" / "hammer.npz")


def test_every_input_changes_the_key(demos):
    import dataclasses

    from sim.grasp_protocol import DEFAULT_PROTOCOL

    base = cache.cache_key(cache.bounds_inputs("hammer", 4, 3, demos))
    assert cache.cache_key(cache.bounds_inputs("hammer", 4, 3, demos)) == base
    changed = [
        cache.bounds_inputs("hammer", 5, 3, demos),
        cache.bounds_inputs("hammer", 4, 4, demos),
        cache.bounds_inputs("spoon", 4, 3, demos),
        cache.bounds_inputs("hammer", 4, 3, demos,
                            grasp_protocol=dataclasses.replace(DEFAULT_PROTOCOL, push_load=1.5)),
        cache.bounds_inputs("hammer", 4, 3, demos, code="0" * 64),
        cache.bounds_inputs("hammer", 4, 3, demos, versions={**library_versions(), "mujoco": "0.0"}),
    ]
    demos.obj_p_hand[0, 0] += 1e-9
    try:
        changed.append(cache.bounds_inputs("hammer", 4, 3, demos))
    finally:
        demos.obj_p_hand[0, 0] -= 1e-9
    keys = [cache.cache_key(i) for i in changed]
    assert base not in keys and len(set(keys)) == len(keys)


def test_the_code_hash_covers_the_models_and_the_grasp_test():
    names = {n for n, _ in cache._code_files()}
    assert "sim/grasp_test.py" in names and "graspaff/pipeline/tasks.py" in names
    assert any(n.startswith("sim/models/mjcf/") and n.endswith(".xml") for n in names)
    assert "graspaff/pipeline/runner.py" not in names


def _edit_number(e):
    e["value"]["floor"]["success"] = 0.5 if e["value"]["floor"]["success"] != 0.5 else 0.25
    return e


def _json(edit):
    """An edit of the entry's text that parses it, applies ``edit`` and writes it back."""
    return lambda text: json.dumps(edit(json.loads(text)))


@pytest.mark.parametrize("edit, field", [
    (lambda t: t[: len(t) // 2], r"not valid JSON"),
    (_json(_edit_number), r": sha256: the value does not match its checksum"),
    (_json(lambda e: {**e, "key": "0" * 64}), r": key: is '0{64}'"),
    (_json(lambda e: {**e, "inputs": {**e["inputs"], "versions": {**e["inputs"]["versions"], "scipy": "0.1"}}}),
     r": inputs: differ in \['versions'\]"),
    (_json(lambda e: {**e, "format": "other/1"}), r": format: is 'other/1'"),
])
def test_a_bad_entry_is_refused_naming_file_and_field(first, tmp_path, counted, edit, field):
    import shutil

    _, cache_dir, _ = first
    mine = tmp_path / "cache"
    shutil.copytree(cache_dir, mine)
    entry = _entry(mine)
    entry.write_text(edit(entry.read_text()))
    with pytest.raises(InputError, match=re.escape(str(entry)) + ".*" + field):
        run_experiment(TINY, tmp_path / "out", executor="serial", progress=False, cache_dir=mine)
    assert counted == []


def _write_many(cache_dir, inputs, bounds, n):
    for _ in range(n):
        cache.bounds_cache(cache_dir).put("hammer", inputs, bounds)


def test_two_writers_of_one_key_leave_one_valid_file(first, tmp_path, demos):
    _, cache_dir, _ = first
    inputs = cache.bounds_inputs("hammer", 4, 3, demos)
    bounds = json.loads(_entry(cache_dir).read_text())["value"]
    path = cache.bounds_cache(tmp_path).entry_path("hammer", inputs)
    ctx = multiprocessing.get_context("spawn")
    writers = [ctx.Process(target=_write_many, args=(tmp_path, inputs, bounds, 40)) for _ in range(2)]
    for w in writers:
        w.start()
    for w in writers:
        w.join(timeout=120)
        assert w.exitcode == 0
    assert cache.bounds_cache(tmp_path).get("hammer", inputs)["floor"] == bounds["floor"]
    assert [p.name for p in path.parent.iterdir()] == [path.name]


def test_the_auto_ceiling_reuses_the_own_synergy_trials_and_equals_a_full_auto_run(tmp_path, monkeypatch):
    """bounds_task simulates the teacher's postures once with their own synergies and then
    only those that "auto" closes otherwise; its auto ceiling is the full auto run's."""
    import numpy as np

    from sim.teacher import demonstrate

    demos = demonstrate("spray_bottle", 40, seed=3, noise=False)
    path = demos.save(tmp_path / "bottle.npz")
    import sim.grasp_test as grasp_test

    calls = []
    real = grasp_test.evaluate_postures

    def counting(name, p, q, synergy="auto", **kw):
        calls.append((synergy if isinstance(synergy, str) else "own", len(p)))
        return real(name, p, q, synergy=synergy, **kw)

    monkeypatch.setattr(grasp_test, "evaluate_postures", counting)
    task = {"object": "spray_bottle", "samples": 12, "seed": 7, "grasp_protocol": "default", "demos": str(path),
            "path": str(tmp_path / "b.json"),
            "code_version": "test", "source": {}}
    out = tasks.bounds_task(task)
    auto_calls = [n for s, n in calls if s == "auto" and n != 12]
    assert calls[0] == ("own", 12) and auto_calls and sum(auto_calls) < 12  # the neck pinches, mostly
    idx = np.random.default_rng(tasks.stage_seed(7, "spray_bottle", "ceiling")).choice(len(demos.labels), 12, replace=False)
    full = real("spray_bottle", demos.obj_p_hand[idx], demos.obj_q_hand[idx], synergy="auto",
                seed=tasks.stage_seed(7, "spray_bottle", "ceiling", 1), n_threads=1)
    assert out["ceiling_auto"] == tasks._sim_summary(full, demos.labels[idx], len(demos.grasp_names))
    # the file names the neck pinch the test cannot judge, for the judgement and the report
    assert list(out["not_judgeable"]) == ["neck_precision"] and "fingertip forces" in out["not_judgeable"]["neck_precision"]
