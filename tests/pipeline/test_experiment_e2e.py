"""The experiment end to end at tiny sizes: CLI -> results -> report, resume, bad arguments."""

import json
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from graspaff.algorithms import ALGORITHMS
from graspaff.files import read_jsonl
from graspaff.pipeline.cli import main as cli
from graspaff.pipeline.layout import demonstrations_path, machine, read_bounds, type_ceilings
from graspaff.pipeline.records import ResultsRecord
from graspaff.pipeline.registry import load_demonstrations

#: Two objects, two runs, tiny sizes (hidden test flags --n-per-type / --draw).
TINY = ["--objects", "hammer,spoon", "--runs", "2", "--attempts", "2", "--steps", "3",
        "--max-components", "2", "--samples-back", "6", "--n-per-type", "30", "--draw", "24,8,8,12",
        "--seed", "7", "--quiet"]


def comparable(records):
    """Records without wall times, keyed and sorted."""
    out = {}
    for r in records:
        r = dict(r)
        r.pop("timing")
        out[(r["object"], r["run"], r["algorithm"])] = r
    return out


# Session scope, though only this module uses it: a module fixture would keep the module's many
# slow tests on one worker (tests/conftest.py); this way each worker builds the run once.
@pytest.fixture(scope="session")
def full_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    assert cli(["experiment", *TINY, "--workers", "2", "--out", str(out)]) == 0
    return out


def test_results_lines(full_run):
    records = read_jsonl(full_run / "results.jsonl")
    keys = {(r["object"], r["run"], r["algorithm"]) for r in records}
    assert keys == {(o, r, a) for o in ("hammer", "spoon") for r in (0, 1) for a in ALGORITHMS}
    for r in records:
        for field in ("tpr", "prc", "test_cll", "n_watson", "n_girdle", "success", "success_ci",
                      "model_path", "seed", "code_version", "params"):
            assert field in r
        assert 0 <= r["tpr"] <= 1 and 0 <= r["prc"] <= 1 and np.isfinite(r["test_cll"])
        assert 1 <= r["n_watson"] + r["n_girdle"] <= 2
        assert r["trials"] == 6 and sum(c["trials"] for c in r["per_component"]) == 6
        assert r["params"]["attempts"] == 2 and r["params"]["draw"] == [24, 8, 8, 12] and r["seed"] == 7
        assert (full_run / r["model_path"]).is_file()
        assert len(r["selection_table"]) == 5  # (1,0) (0,1) (2,0) (1,1) (0,2)
        lo, hi = r["success_ci"]
        assert lo <= r["success"] <= hi
        assert len(r["offset_error"]) == len(r["grasp_names"]) and len(r["offsets"]) == r["n_components"]
        calibrated = load_demonstrations(demonstrations_path(full_run, r["object"])).fixed_offset
        if r["algorithm"] == "fixed-best":  # its own offset, fitted on the run's training draw
            assert not np.allclose(r["fixed_offset"], calibrated)
            np.testing.assert_allclose(r["offsets"], np.tile(r["fixed_offset"], (r["n_components"], 1)))
        else:
            np.testing.assert_allclose(r["fixed_offset"], calibrated)
    for obj in ("hammer", "spoon"):
        b = json.loads((full_run / "bounds" / f"{obj}.json").read_text())
        assert b["ceiling_auto"]["trials"] == b["ceiling_own"]["trials"] == b["floor"]["trials"] == 6


def test_every_results_line_carries_the_success_count_and_the_physical_judgement(full_run):
    """A reader of results.jsonl sees physical TPR/PRC without running the report: the run task
    judged against the object's per-type ceilings, which the runner computed first."""
    bounds = read_bounds(full_run)
    for r in read_jsonl(full_run / "results.jsonl"):
        assert r["successes"] == sum(c["successes"] for c in r["per_component"]) and r["success"] == r["successes"] / 6
        assert r["physical_tpr"] is not None and r["physical_prc"] is not None and r["match"]["rule"] == "purity"
        assert all(c["physical_status"] for c in r["match"]["components"])
        # the judgement the line carries is the one its counts and the bounds' ceilings give
        rec = ResultsRecord.from_dict(r)
        fresh = ResultsRecord.from_dict({**r, "match": {**r["match"], "components": [
            {**c, "physical_status": ""} for c in r["match"]["components"]]}})
        judged = fresh.judged(type_ceilings(bounds[r["object"]]))
        assert (judged.physical_tpr, judged.physical_prc) == (rec.physical_tpr, rec.physical_prc)
        assert judged.match.to_dict() == rec.match.to_dict()


def test_report_holds_the_results(full_run, tmp_path):
    assert cli(["report", str(full_run), "--out", str(tmp_path / "rep")]) == 0
    text = (tmp_path / "rep" / "report.md").read_text()
    assert (tmp_path / "rep" / "metrics.png").is_file() and (tmp_path / "rep" / "physics.png").is_file()
    assert f"Machine: {machine()}" in text
    for obj in ("hammer", "spoon"):
        for alg in ALGORITHMS:
            assert (tmp_path / "rep" / f"model_{obj}_{alg}.png").stat().st_size > 5000
    records = read_jsonl(full_run / "results.jsonl")
    for obj in ("hammer", "spoon"):
        for field, spec in (("tpr", ".3f"), ("prc", ".3f"), ("test_cll", ".1f"), ("success", ".3f")):
            cells = []
            for alg in ALGORITHMS:
                v = [r[field] for r in records if r["object"] == obj and r["algorithm"] == alg]
                cells.append(f"{np.mean(v):{spec}} ± {np.std(v, ddof=1):{spec}}")
            assert any(ln.startswith(f"| {obj} |") and all(c in ln for c in cells) for ln in text.splitlines()), \
                (obj, field, cells)
        b = json.loads((full_run / "bounds" / f"{obj}.json").read_text())
        assert re.search(rf"\| {obj} \| learned \| {b['ceiling_auto']['success']:.3f} ", text)


def test_resume_after_interruption_matches(full_run, tmp_path):
    out = tmp_path / "resumed"
    # stop after the two demonstration sets and three more tasks, as if killed; serial executor
    assert cli(["experiment", *TINY, "--executor", "serial", "--stop-after", "5", "--out", str(out)]) == 0
    partial = read_jsonl(out / "results.jsonl")
    assert 1 <= len(partial) < 12
    assert cli(["experiment", *TINY, "--executor", "serial", "--out", str(out)]) == 0
    resumed = read_jsonl(out / "results.jsonl")
    assert len(resumed) == 12  # 2 objects x 2 runs x 3 algorithms
    # same numbers as the uninterrupted run with two local workers, and nothing recomputed
    assert comparable(resumed) == comparable(read_jsonl(full_run / "results.jsonl"))
    assert comparable(resumed[: len(partial)]) == comparable(partial)
    for r in resumed:
        assert (out / r["model_path"]).read_bytes() == (full_run / r["model_path"]).read_bytes()


def _signal_mid_run(out, sig, after_lines: int) -> tuple[subprocess.Popen, str]:
    """Run the serial TINY experiment in a subprocess and send it ``sig`` once ``after_lines``
    results are stored; returns the ended process and its stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "graspaff", "experiment", *TINY, "--executor", "serial",
                             "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    results = out / "results.jsonl"
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if results.exists() and results.read_text().count("\n") >= after_lines:
            proc.send_signal(sig)
            break
        time.sleep(0.02)
    _, err = proc.communicate(timeout=60)
    return proc, err


def test_killed_run_loses_nothing_finished(full_run, tmp_path):
    out = tmp_path / "killed"
    results = out / "results.jsonl"
    _signal_mid_run(out, signal.SIGKILL, 2)
    killed = read_jsonl(results)  # every line complete: the reader would warn on a torn one
    assert 2 <= len(killed) < 8, "the run was not killed mid-way"
    assert all(json.loads(ln) for ln in results.read_text().splitlines())
    (log,) = read_jsonl(out / "invocations.jsonl")  # written as it ran: the kill left it behind
    assert log["status"] == "running" and log["tasks"] >= len(killed) and log["wall_s"] > 0
    assert cli(["experiment", *TINY, "--executor", "serial", "--out", str(out)]) == 0
    resumed = read_jsonl(results)
    assert comparable(resumed[: len(killed)]) == comparable(killed)
    assert comparable(resumed) == comparable(read_jsonl(full_run / "results.jsonl"))
    first, second = read_jsonl(out / "invocations.jsonl")
    assert first == log and second["status"] == "finished"


def test_a_terminated_run_logs_its_invocation_and_resumes(full_run, tmp_path):
    """SIGTERM (a scheduler ending a job) is handled as Ctrl-C: exit 130, the invocation logged."""
    out = tmp_path / "terminated"
    results = out / "results.jsonl"
    proc, err = _signal_mid_run(out, signal.SIGTERM, 1)
    assert proc.returncode == 130 and "interrupted; everything finished is kept" in err
    (logged,) = read_jsonl(out / "invocations.jsonl")
    assert logged["tasks"] >= len(read_jsonl(results)) >= 1 and logged["wall_s"] > 0
    assert logged["status"] == "interrupted"
    assert cli(["experiment", *TINY, "--executor", "serial", "--out", str(out)]) == 0
    assert comparable(read_jsonl(results)) == comparable(read_jsonl(full_run / "results.jsonl"))


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--objects", "hammer,teapot"], r"objects?.*teapot"),
        (["--runs", "0"], r"runs: must be an integer >= 1"),
        (["--n-per-type", "5", "--draw", "24,8,8,12"], r"draw: object 'hammer' has 10 demonstrations"),
        (["--executor", "dask"], r"executor"),
        (["--samples-back", "-1"], r"samples_back"),
    ],
)
def test_bad_arguments_fail_before_work(tmp_path, capsys, extra, match):
    out = tmp_path / "never"
    argv = ["experiment", *TINY, "--out", str(out)]
    for i in range(0, len(extra), 2):  # the later value of a repeated flag wins in argparse
        argv += extra[i:i + 2]
    with pytest.raises(SystemExit) as exc:
        cli(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("graspaff experiment: error: ") and re.search(match, err), err
    assert not out.exists()


def test_changed_configuration_is_refused(full_run, capsys):
    argv = ["experiment", *TINY, "--out", str(full_run)]
    argv[argv.index("--attempts") + 1] = "3"
    with pytest.raises(SystemExit):
        cli(argv)
    assert re.search("different configuration.*attempts", capsys.readouterr().err)


def test_fit_and_evaluate_commands(full_run, tmp_path, capsys):
    demos = full_run / "demonstrations" / "hammer.npz"
    model = tmp_path / "hammer.json"
    assert cli(["fit", str(demos), "--out", str(model), "--attempts", "2", "--steps", "3",
                "--max-components", "2", "--draw", "24,8,8", "--seed", "1"]) == 0
    table = json.loads(model.with_suffix(".table.json").read_text())
    assert [(r["n_watson"], r["n_girdle"]) for r in table] == [(1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]
    chosen = min(table, key=lambda r: r["icl_val_b"])
    fitted = json.loads(model.read_text())
    assert fitted["params"]["n_watson"] == chosen["n_watson"] and fitted["params"]["n_girdle"] == chosen["n_girdle"]
    one = tmp_path / "one.json"
    assert cli(["fit", str(demos), "--out", str(one), "--offset", "fixed", "--n-watson", "0", "--n-girdle", "2",
                "--attempts", "2", "--steps", "3", "--draw", "24,8,8"]) == 0
    one_fit = json.loads(one.read_text())
    assert one_fit["fitted"]["kinds"] == ["girdle", "girdle"] and one_fit["params"]["offset"] == "fixed"
    with pytest.raises(SystemExit):
        cli(["fit", str(demos), "--out", str(one), "--n-watson", "1"])
    assert "n_watson, n_girdle: give both" in capsys.readouterr().err
    out = tmp_path / "eval.json"
    assert cli(["evaluate", str(model), "--object", "hammer", "--samples", "5", "--threads", "1",
                "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["trials"] == 5 and sum(c["trials"] for c in res["per_group"]) == 5
    assert f"{res['successes']}/5 succeed" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        cli(["evaluate", str(model), "--object", "teapot"])
    assert "teapot" in capsys.readouterr().err
    res = json.loads(out.read_text())
    assert res["versions"]["numpy"] == np.__version__
    assert json.loads(model.read_text())["object"] == "hammer"


def test_evaluate_takes_a_hand(full_run, tmp_path, capsys):
    """``evaluate --hand``: the Shadow Hand runs and is recorded; the human hand, by name or by its
    folder, gives what no ``--hand`` gives, output included."""
    from sim.hand_contract import HANDS

    model = full_run / "models" / "hammer" / "run000_learned.json"
    base = ["evaluate", str(model), "--object", "hammer", "--samples", "4", "--threads", "1", "--quiet"]
    shadow = tmp_path / "shadow.json"
    assert cli([*base, "--hand", "shadow", "--out", str(shadow)]) == 0
    res = json.loads(shadow.read_text())
    assert res["hand"] == "shadow" and res["trials"] == 4 and sum(c["trials"] for c in res["per_group"]) == 4
    assert capsys.readouterr().out.startswith(f"hammer (shadow hand): {res['successes']}/4 succeed")

    runs = {}
    for name, hand in [("default", []), ("human", ["--hand", "human"]), ("folder", ["--hand", str(HANDS["human"])])]:
        out = tmp_path / f"{name}.json"
        assert cli([*base, *hand, "--out", str(out)]) == 0
        runs[name] = (json.loads(out.read_text()), capsys.readouterr().out.replace(str(out), "OUT"))
    summary, printed = runs["default"]
    assert summary["hand"] == "human" and printed.startswith(f"hammer: {summary['successes']}/4 succeed")
    assert runs["human"] == runs["folder"] == runs["default"]


def test_every_file_records_the_library_versions(full_run, tmp_path, capsys):
    from graspaff.provenance import format_versions, library_versions

    installed = library_versions()
    assert set(installed) == {"mujoco", "numpy", "scipy"} and installed["numpy"] == np.__version__
    assert json.loads((full_run / "config.json").read_text())["versions"] == installed
    for r in read_jsonl(full_run / "results.jsonl"):
        assert r["versions"] == installed
        model = json.loads((full_run / r["model_path"]).read_text())
        assert model["versions"] == installed and model["object"] == r["object"] and model["version"] == 3
    for obj in ("hammer", "spoon"):
        assert json.loads((full_run / "bounds" / f"{obj}.json").read_text())["versions"] == installed
        from sim.teacher import Demonstrations

        assert Demonstrations.load(full_run / "demonstrations" / f"{obj}.npz").params["versions"] == installed
    assert cli(["report", str(full_run), "--out", str(tmp_path / "rep")]) == 0
    assert f"library versions: {format_versions(installed)}" in capsys.readouterr().out
    assert f"Library versions: `{format_versions(installed)}`" in (tmp_path / "rep" / "report.md").read_text()


def _tampered_copy(full_run, tmp_path, edit):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(full_run, out)
    path = out / "bounds" / "hammer.json"
    b = json.loads(path.read_text())
    edit(b)
    path.write_text(json.dumps(b))
    return out


@pytest.mark.parametrize("edit, match", [
    (lambda b: b.__setitem__("samples", 7), r"hammer.json: bounds: samples is 7, this run has 6"),
    (lambda b: b.__setitem__("object", "spoon"), r"hammer.json: bounds: object is 'spoon', this run has 'hammer'"),
    (lambda b: b["versions"].__setitem__("scipy", "0.1"), r"hammer.json: bounds: versions: made with .*scipy 0.1"),
    (lambda b: b["floor"].__setitem__("trials", 3), r"hammer.json: floor: must be the summary of 6 postures"),
])
def test_resume_refuses_tampered_bounds(full_run, tmp_path, capsys, edit, match):
    out = _tampered_copy(full_run, tmp_path, edit)
    before = (out / "results.jsonl").read_bytes()
    with pytest.raises(SystemExit) as exc:
        cli(["experiment", *TINY, "--out", str(out)])
    assert exc.value.code == 2
    assert re.search(match, capsys.readouterr().err)
    assert (out / "results.jsonl").read_bytes() == before


def test_resume_of_a_finished_folder_recomputes_nothing(full_run, tmp_path):
    import shutil

    out = tmp_path / "again"
    shutil.copytree(full_run, out)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != "invocations.jsonl"}
    assert cli(["experiment", *TINY, "--out", str(out)]) == 0
    assert {p: p.read_bytes() for p in before} == before


def test_long_evaluations_are_simulated_in_chunks(full_run, monkeypatch, capsys):
    import graspaff.pipeline.tasks as experiment
    from graspaff.mixture import AffordanceMixture

    model = AffordanceMixture.load(full_run / "models" / "hammer" / "run000_learned.json", object_name="hammer")
    whole, labels, success = experiment.sample_back(model, "hammer", 5, 11, 12)
    sizes = []
    evaluate = experiment._evaluate
    monkeypatch.setattr(experiment, "_evaluate", lambda o, p, q, *a: sizes.append(len(p)) or evaluate(o, p, q, *a))
    chunked, labels2, success2 = experiment.sample_back(model, "hammer", 5, 11, 12, chunk=2, progress=True)
    assert sizes == [2, 2, 1]
    assert chunked == whole
    np.testing.assert_array_equal(labels, labels2)
    np.testing.assert_array_equal(success, success2)
    err = capsys.readouterr().err
    assert "hammer grasp test" in err and "postures 5/5" in err


def test_the_sequential_judgement_simulates_a_prefix_of_each_components_postures(full_run):
    """Its success is the first postures' fraction; every component's counts are those of its
    first postures of the fixed design, as many as its judgement needed, all of them where it
    stayed open; a component without a bar gets only its share of the first postures."""
    import graspaff.pipeline.tasks as experiment
    from graspaff.mixture import AffordanceMixture
    from graspaff.pipeline.samples_back import sequential_decision

    model = AffordanceMixture.load(full_run / "models" / "hammer" / "run000_learned.json", object_name="hammer")
    k = len(model.kinds_)
    fixed, labels, success = experiment.sample_back(model, "hammer", 40, 11, 12)
    unjudged, lab0, ok0 = experiment.sample_back(model, "hammer", 40, 11, 12, sequential=(10, 5))
    assert unjudged["simulated"] == 10 and unjudged["trials"] == 10
    np.testing.assert_array_equal(lab0, labels[:10])
    np.testing.assert_array_equal(ok0, success[:10])
    assert unjudged["successes"] == int(success[:10].sum())

    bars = np.full(k, 0.5)
    bars[0] = np.nan
    summary, lab, ok = experiment.sample_back(model, "hammer", 40, 11, 12, sequential=(10, 5), bars=bars)
    assert summary["trials"] == 10 and summary["successes"] == int(success[:10].sum())
    assert 10 < summary["simulated"] == lab.size == ok.size  # open components got more of their own
    cap = np.bincount(labels, minlength=k)
    for j, group in enumerate(summary["per_group"]):
        m = group["trials"]
        assert m == int((lab == j).sum()) and group["successes"] == int(ok[lab == j].sum())
        assert group["successes"] == int(success[labels == j][:m].sum())  # the fixed design's first m
        if j == 0:
            assert m == int((labels[:10] == 0).sum())
        else:
            assert sequential_decision(group["successes"], m, 0.5, cap[j], 0.999) != 0
            assert m == cap[j] or (m - int((labels[:10] == j).sum())) % 5 == 0  # whole batches, or all of its own
    with pytest.raises(Exception, match="bars"):
        experiment.sample_back(model, "hammer", 40, 11, 12, sequential=(10, 5), bars=np.full(k + 1, 0.5))


def test_an_experiment_with_the_sequential_judgement_records_it(tmp_path):
    argv = ["--objects", "hammer", "--algorithms", "learned", "--runs", "1", "--attempts", "2", "--steps", "3",
            "--max-components", "2", "--samples-back", "16", "--n-per-type", "30", "--draw", "24,8,8,12",
            "--seed", "7", "--quiet"]
    out = tmp_path / "sequential"
    assert cli(["experiment", *argv, "--sequential", "6,3", "--out", str(out)]) == 0
    (record,) = read_jsonl(out / "results.jsonl")
    assert record["params"]["sequential"] == [6, 3]
    assert record["trials"] == 6 and 0 <= record["successes"] <= 6
    simulated = sum(c["trials"] for c in record["per_component"])
    assert 6 <= simulated <= 16
    judged = [c for c in record["match"]["components"] if c["status"] == "tp"]
    assert all(c["trials"] == next(p["trials"] for p in record["per_component"] if p["component"] == c["component"])
               for c in judged)
    fixed = tmp_path / "fixed"
    assert cli(["experiment", *argv, "--sequential", "off", "--out", str(fixed)]) == 0
    (whole,) = read_jsonl(fixed / "results.jsonl")
    assert "sequential" not in whole["params"] and whole["trials"] == 16
    assert {k: v for k, v in whole.items() if k in ("tpr", "prc", "test_cll", "weights")} == {
        k: v for k, v in record.items() if k in ("tpr", "prc", "test_cll", "weights")}
