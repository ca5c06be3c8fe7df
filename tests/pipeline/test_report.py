"""The Markdown/PNG report on a synthetic results folder (no physics needed).

The folder is written as folders were before the success count was stored and the run task
judged (``sim_success``, ``sim_n``, no judgement, ``baselines/``), as the published study is;
:func:`test_a_folder_in_the_present_format_gives_the_same_report` rewrites it in the present
format."""

import json
import re

import numpy as np
import pytest
from scipy import stats

from graspaff.algorithms import ALGORITHMS, offset_errors, offset_mode
from graspaff.files import atomic_write_json, atomic_write_text, read_jsonl, to_jsonable
from graspaff.matching import count_sampled_back, judge_physically, match_components
from graspaff.mixture import AffordanceMixture
from graspaff.pipeline.layout import bounds_path, read_bounds, read_results, type_ceilings
from graspaff.pipeline.records import ResultsRecord
from graspaff.pipeline.report import write_report
from graspaff.pipeline.report.analysis import aggregate, representative
from graspaff.pipeline.report.figures import girdle_ring, plot_model
from graspaff.statistics import wilson_interval
from graspaff.synthetic import two_rings


TRUE_OFFSETS = np.array([[0.0, 0.0, 0.03], [0.0, 0.0, 0.06]])


def _record(obj, run, alg, rng, data):
    model = AffordanceMixture(0, 2 if alg == "learned" else 3, offset=offset_mode(alg), n_init=2, max_iter=5,
                              random_state=run).fit(data.obj_p_hand, data.obj_q_hand)
    match = match_components(data.labels, model.predict(data.obj_p_hand, data.obj_q_hand),
                             model.kinds_, ["girdle", "girdle"])
    sp, sq, slab = model.sample(40, random_state=run)
    # the learned models' component 0 mostly fails: a true positive the physical judgement demotes
    ok = rng.random(40) < (np.where(slab == 0, 0.3, 0.9) if alg == "learned" else 0.4)
    judge_physically(count_sampled_back(match, slab, ok))
    k = int(ok.sum())
    return {
        "object": obj, "run": run, "algorithm": alg, "seed": 0, "code_version": "test",
        "params": {"draw": [10, 5, 5, 5], "attempts": 2}, "stage_seeds": {"draw": 1},
        "model_path": f"models/{obj}/run{run:03d}_{alg}.json",
        "n_components": model.n_components, "n_watson": 0, "n_girdle": model.n_components,
        "kinds": model.kinds_, "weights": model.weights_.tolist(), "grasp_names": ["power", "precision"],
        "tpr": match.tpr, "prc": match.prc, "ari": match.ari, "test_cll": float(model.cll(data.obj_p_hand, data.obj_q_hand)),
        "physical_tpr": match.physical_tpr, "physical_prc": match.physical_prc,
        "sim_success": k / 40, "sim_success_ci": wilson_interval(k, 40), "sim_n": 40,
        "sim_reasons": {"slip": 40 - k},
        "sim_per_component": [{"component": j, "n": int((slab == j).sum()), "successes": int(ok[slab == j].sum()),
                               "success": None, "ci": [None, None],
                               "contact_classes": {"pinch": int(ok[slab == j].sum()) * (j == 0),
                                                   "wrap": int(ok[slab == j].sum()) * (j != 0), "other": 0}}
                              for j in range(model.n_components)],
        "match": match.to_dict(),
        "offset_error": offset_errors(alg, model.offsets_, match.type_to_component, TRUE_OFFSETS,
                                      data.obj_q_hand, data.labels),
        "timing": {"select_s": 1.0, "score_s": 0.1, "sim_s": 2.0, "total_s": 3.1},
    }


@pytest.fixture(scope="module")
def results_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp")
    data = two_rings(n_per_ring=60, random_state=0)
    rng = np.random.default_rng(1)
    lines = [_record(obj, run, alg, rng, data) for obj in ("hammer", "plate") for run in range(3) for alg in ALGORITHMS]
    atomic_write_text(out / "results.jsonl", "".join(json.dumps(to_jsonable(r), sort_keys=True) + "\n" for r in lines))
    atomic_write_json(out / "baselines" / "hammer.json", {
        "object": "hammer", "samples": 40,
        "ceiling_auto": {"n": 40, "success": 0.875, "ci": [0.7, 0.95], "reasons": {"slip": 5},
                         "per_group": [{"component": 0, "n": 20, "successes": 19, "success": 0.95, "ci": [0.76, 0.99]},
                                       {"component": 1, "n": 20, "successes": 16, "success": 0.8, "ci": [0.58, 0.92]}]},
        "ceiling_own": {"n": 40, "success": 0.925, "ci": [0.8, 0.97], "reasons": {},
                        "per_group": [{"component": 0, "n": 20, "successes": 19, "success": 0.95, "ci": [0.76, 0.99]},
                                      {"component": 1, "n": 20, "successes": 18, "success": 0.9, "ci": [0.7, 0.97]}]},
        "grasp_names": ["power", "precision"],
        "floor": {"n": 40, "success": 0.025, "ci": [0.0, 0.1], "reasons": {"no_contact": 39}},
    })
    (out / "invocations.jsonl").write_text(json.dumps({"wall_s": 12.5, "tasks": 12}) + "\n"
                                           + json.dumps({"wall_s": 2.0, "machine": "Test CPU, 2 CPUs",
                                                         "status": "finished"}) + "\n"
                                           + json.dumps({"wall_s": 1.5, "status": "running"}) + "\n")
    return out


@pytest.mark.filterwarnings("ignore:Precision loss occurred")
def test_report_tables_hold_the_numbers(results_dir, tmp_path):
    path = write_report(results_dir, tmp_path / "rep")
    text = path.read_text()
    assert (tmp_path / "rep" / "metrics.png").stat().st_size > 1000
    assert (tmp_path / "rep" / "physics.png").stat().st_size > 1000
    records = read_jsonl(results_dir / "results.jsonl")
    for obj in ("hammer", "plate"):
        for field in ("tpr", "prc", "ari", "test_cll", "sim_success"):
            vals = {alg: [r[field] for r in records if r["object"] == obj and r["algorithm"] == alg] for alg in ALGORITHMS}
            spec = ".1f" if field == "test_cll" else ".3f"
            cells = [f"{np.mean(v):{spec}} ± {np.std(v, ddof=1):{spec}}" for v in vals.values()]
            row = [ln for ln in text.splitlines() if ln.startswith(f"| {obj} |") and " | ".join(cells) in ln]
            assert row, f"no row with {cells} for {obj} {field}"
            for b in ("fixed", "fixed-best"):  # learned against each comparison, in that order
                a, v = vals["learned"], vals[b]
                if np.ptp(a) > 0 or np.ptp(v) > 0:
                    p = stats.ttest_ind(a, v).pvalue
                    assert (f"{p:.4f}" if p >= 1e-4 else f"{p:.1e}") in row[0]
    assert "| object | measure | learned offset | fixed offset | fixed-best offset | t (learned − fixed) |" in text
    # offsets: the fixed algorithms' one offset against each type's truth, every run
    fixed = [r for r in records if r["object"] == "hammer" and r["algorithm"] == "fixed"]
    err = [1000 * r["offset_error"][1] for r in fixed]
    assert re.search(rf"\| hammer \| precision \| [^|]+ \| {np.mean(err):.1f} ± {np.std(err):.1f} \(3/3\) \|", text)
    # physics table: ceiling, own synergy and floor of the hammer
    assert re.search(r"\| hammer \| learned \| 0\.875 \[0\.700, 0\.950\] \| 0\.925 \|.*\| 0\.025 ", text)
    assert re.search(r"Regenerate the folder.*`graspaff experiment --objects hammer,plate --algorithms "
                     r"learned,fixed,fixed-best --runs 3 --attempts 2 .*--draw 10,5,5,5 .*--out DIR`", text)
    assert "no_contact 39" in text and "16.0 s (3 invocation(s), 1 killed without warning or still running" in text and "Machine: Test CPU, 2 CPUs" in text
    # how each component's successes closed (a precision component closing as wraps shows)
    assert "| closed as |" in text and re.search(r"\| (pinch|wrap) [1-9]\d* \|", text)
    assert "(no figure: model or demonstrations file missing" in text
    assert "Matching rule `purity`: a component is a candidate for a grasp type when at least 80%" in text


def _judged_by_hand(rec, ceiling):
    """Physical TPR of ``rec`` under the purity rule, computed from its own per-component counts."""
    lo_hi = {c["component"]: wilson_interval(c["successes"], c["n"]) for c in rec["sim_per_component"] if c["n"]}
    tp = 0
    for c in rec["match"]["components"]:
        if c["status"] == "tp":
            j = c["component"]
            tp += not (j in lo_hi and lo_hi[j][1] < 0.8 * ceiling[c["matched_type"]])
    return tp / rec["match"]["n_types"]


@pytest.mark.filterwarnings("ignore:Precision loss occurred")
def test_physical_judgement_uses_the_type_ceilings(results_dir, tmp_path):
    records = read_jsonl(results_dir / "results.jsonl")
    bounds = json.loads((results_dir / "baselines" / "hammer.json").read_text())
    hammer = [r for r in records if r["object"] == "hammer"]
    # lines written before the run task judged: under the purity rule they hold no judgement
    assert all(r["physical_tpr"] is None for r in hammer)
    judged = [ResultsRecord.from_dict(r).judged(type_ceilings(bounds)) for r in hammer]
    expected = [_judged_by_hand(r, [0.95, 0.8]) for r in hammer]
    assert [j.physical_tpr for j in judged] == pytest.approx(expected)
    assert 0 < sum(c.physical_status == "sim_fail" for j in judged for c in j.match.components) < 6
    assert judged[0].match.rule == "purity"
    # reading the folder judges them, against its bounds
    read = {r.key: r for r in read_results(results_dir, read_bounds(results_dir))}
    assert [read[j.key] for j in judged] == judged
    # without a ceiling split by type (the plate has no bounds) nothing is judged
    plate = next(r for r in records if r["object"] == "plate")
    assert ResultsRecord.from_dict(plate).judged(None).physical_tpr is None
    assert read[("plate", 0, "learned")].physical_tpr is None
    text = write_report(results_dir, tmp_path / "rep").read_text()
    learned = [j.physical_tpr for j in judged if j.algorithm == "learned"]
    cell = f"{np.mean(learned):.3f} ± {np.std(learned, ddof=1):.3f}"
    assert any(ln.startswith("| hammer | TPR (physical) |") and cell in ln for ln in text.splitlines()), cell


def test_aggregate_and_representative(results_dir):
    records = read_results(results_dir, read_bounds(results_dir))
    s = aggregate(records)
    vals = [r.tpr for r in records if r.object == "plate" and r.algorithm == "fixed"]
    assert s["plate"]["tpr"]["fixed"]["mean"] == pytest.approx(np.mean(vals))
    rep = representative(records, "hammer", "learned")
    cll = sorted(r.test_cll for r in records if r.object == "hammer" and r.algorithm == "learned")
    assert rep.test_cll == cll[1]  # the median of three


def test_empty_results_dir_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="results_dir"):
        write_report(tmp_path, tmp_path / "rep")


def test_model_figure(tmp_path):
    data = two_rings(n_per_ring=100, random_state=3)
    model = AffordanceMixture(1, 2, n_init=3, max_iter=10, random_state=0).fit(data.obj_p_hand, data.obj_q_hand)
    path = plot_model(model, data.obj_p_hand, data.obj_q_hand, tmp_path / "m.png", "two rings")
    assert path.stat().st_size > 5000


def test_girdle_ring_is_the_circle_of_hand_positions_about_the_axis():
    axis = np.array([0.0, 0.6, 0.8])
    u = np.cross(axis, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    t = np.random.default_rng(0).uniform(0, 2 * np.pi, 200)
    mean = np.array([0.1, 0.2, 0.3])
    hands = mean + 0.02 * axis + 0.07 * (np.outer(np.cos(t), u) + np.outer(np.sin(t), v))
    ring = girdle_ring(mean, 3 * axis, hands)
    d = ring - mean
    np.testing.assert_allclose(d @ axis, 0.02, atol=1e-12)  # in the hands' plane
    np.testing.assert_allclose(np.linalg.norm(d - np.outer(d @ axis, axis), axis=1), 0.07, atol=1e-12)


@pytest.mark.filterwarnings("ignore:Precision loss occurred")
def test_each_types_true_positives_are_pooled_beside_its_ceiling(results_dir, tmp_path):
    text = write_report(results_dir, tmp_path / "rep").read_text()
    records = read_jsonl(results_dir / "results.jsonl")
    ceiling = [0.95, 0.8]
    for k, name in enumerate(["power", "precision"]):
        cells = []
        for alg in ALGORITHMS:
            n = s = failed = runs = 0
            for r in records:
                if r["object"] != "hammer" or r["algorithm"] != alg or r["match"]["type_to_component"].get(str(k)) is None:
                    continue
                j = r["match"]["type_to_component"][str(k)]
                comp = next(c for c in r["sim_per_component"] if c["component"] == j)
                n, s, runs = n + comp["n"], s + comp["successes"], runs + 1
                failed += comp["n"] > 0 and wilson_interval(comp["successes"], comp["n"])[1] < 0.8 * ceiling[k]
            cells.append(f"{s / n:.3f} ({failed}/{runs} failed)" if n else "—")
        assert f"| hammer | {name} | {ceiling[k]:.3f} | " + " | ".join(cells) + " |" in text
    assert "| plate | power |" not in text.split("### Sampled-back success per grasp type")[1].split("###")[0]


@pytest.mark.filterwarnings("ignore:Precision loss occurred")
def test_a_folder_in_the_present_format_gives_the_same_report(results_dir, tmp_path):
    """The same folder rewritten as the run task and the bounds task write it now: every line
    holds its success count and its judgement, the bounds are in ``bounds/``."""
    new = tmp_path / "new"
    bounds = read_bounds(results_dir)
    records = read_results(results_dir, bounds)
    atomic_write_text(new / "results.jsonl", "".join(json.dumps(r.to_dict(), sort_keys=True) + "\n" for r in records))
    atomic_write_json(bounds_path(new, "hammer"), bounds["hammer"])
    (new / "invocations.jsonl").write_text((results_dir / "invocations.jsonl").read_text())
    lines = read_jsonl(new / "results.jsonl")
    old = {(r["object"], r["run"], r["algorithm"]): r for r in read_jsonl(results_dir / "results.jsonl")}
    for line in lines:
        was = old[(line["object"], line["run"], line["algorithm"])]
        assert not {"sim_success", "sim_n", "sim_success_ci"} & set(line)
        assert (line["trials"], line["success"]) == (was["sim_n"], was["sim_success"])
        assert line["successes"] == sum(c["successes"] for c in was["sim_per_component"])
        assert (line["physical_tpr"] is None) == (line["object"] == "plate")  # the plate has no bounds
    assert json.loads(bounds_path(new, "hammer").read_text())["floor"]["trials"] == 40
    assert read_results(new, read_bounds(new)) == records
    texts = [write_report(d, tmp_path / f"rep_{d.name}").read_text().splitlines() for d in (results_dir, new)]
    same = [[ln for ln in t if not ln.startswith(("Results folder:", "Report written in"))] for t in texts]
    assert same[0] == same[1]


@pytest.mark.filterwarnings("ignore:Precision loss occurred")
def test_folders_that_share_no_object_make_the_report_of_their_union(results_dir, tmp_path):
    """The module's folder split by object (the hammer with its bounds and invocations, the plate
    alone) reports every table and figure as the whole folder does, and names both folders with
    their own regenerating commands; an object in two folders is refused, naming both."""
    lines = read_jsonl(results_dir / "results.jsonl")
    parts = {obj: tmp_path / obj for obj in ("hammer", "plate")}
    for obj, folder in parts.items():
        atomic_write_text(folder / "results.jsonl", "".join(json.dumps(r, sort_keys=True) + "\n"
                                                            for r in lines if r["object"] == obj))
        (folder / "invocations.jsonl").write_text(json.dumps({"wall_s": 4.0 if obj == "plate" else 12.5}) + "\n")
    atomic_write_json(bounds_path(parts["hammer"], "hammer"), read_bounds(results_dir)["hammer"])
    whole = write_report(results_dir, tmp_path / "rep_whole").read_text()
    union = write_report([parts["plate"], parts["hammer"]], tmp_path / "rep_union").read_text()

    def body(text):
        return [ln for ln in text.split("Log-likelihoods are w.r.t.")[1].splitlines() if not ln.startswith("Report written")]

    assert body(union) == body(whole)
    assert sorted(p.name for p in (tmp_path / "rep_union").iterdir()) == sorted(p.name for p in (tmp_path / "rep_whole").iterdir())
    assert f"## Folder `{parts['plate']}`: plate" in union and f"## Folder `{parts['hammer']}`: hammer" in union
    assert "--objects plate --algorithms learned,fixed,fixed-best --runs 3" in union
    assert "--objects hammer --algorithms learned,fixed,fixed-best --runs 3" in union
    assert "Wall time of the invocations: 4.0 s" in union and "Wall time of the invocations: 12.5 s" in union
    with pytest.raises(ValueError, match=rf"'hammer' has results in both {re.escape(str(results_dir))} and "
                                         rf"{re.escape(str(parts['hammer']))}"):
        write_report([results_dir, parts["hammer"]], tmp_path / "rep_overlap")
    assert not (tmp_path / "rep_overlap").exists()


@pytest.mark.filterwarnings("ignore:Precision loss occurred")
def test_a_folder_whose_objects_reached_different_runs_is_regenerated_as_it_is(results_dir, tmp_path):
    """The plate's last run left out: one command per number of runs, each with its objects, so
    that running them regenerates the folder rather than extending the plate to the hammer's runs."""
    lines = read_jsonl(results_dir / "results.jsonl")
    partial = tmp_path / "partial"
    atomic_write_text(partial / "results.jsonl", "".join(json.dumps(r, sort_keys=True) + "\n" for r in lines
                                                         if not (r["object"] == "plate" and r["run"] == 2)))
    (partial / "invocations.jsonl").write_text(json.dumps({"wall_s": 1.0}) + "\n")
    text = write_report(partial, tmp_path / "rep").read_text()
    assert "Runs per object: hammer 3, plate 2" in text
    assert re.search(r"`graspaff experiment --objects hammer --algorithms learned,fixed,fixed-best --runs 3 [^`]*--out DIR` "
                     r"then `graspaff experiment --objects plate --algorithms learned,fixed,fixed-best --runs 2 [^`]*--out DIR`",
                     text), [ln for ln in text.splitlines() if "Regenerate" in ln]
