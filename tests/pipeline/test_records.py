"""The results record and its store: validated once when read, atomic appends, resume keys,
torn-line tolerance, former field names read through one mapping, the judgement it carries."""

import json

import numpy as np
import pytest

from graspaff import files as files_mod
from graspaff.matching import count_sampled_back, match_components
from graspaff.pipeline.records import OLD_FIELD_NAMES, ResultsRecord, ResultsStore
from graspaff.statistics import wilson_interval

#: Two grasp types, two girdle components; component 0's four sampled-back postures hold,
#: component 1's fail but one.
_SLAB, _OK = [0, 0, 0, 0, 1, 1, 1, 1], [True, True, True, True, True, False, False, False]


def _match():
    return count_sampled_back(match_components([0, 0, 0, 1, 1, 1], [0, 0, 0, 1, 1, 1], ["girdle"] * 2,
                                               ["girdle"] * 2), _SLAB, _OK)


#: The Wilson interval of the records' 5 successes in 8 trials.
CI = wilson_interval(5, 8)


def _record(obj="hammer", run=0, alg="learned", **extra):
    """A record as the run task builds it (numpy values included: the store normalises them)."""
    fields = dict(object=obj, run=run, algorithm=alg, tpr=np.float64(0.5), prc=1.0, test_cll=np.nan,
                  n_watson=np.int64(0), n_girdle=2, success=0.625, success_ci=CI, model_path="models/x.json",
                  seed=3, code_version="v", params={"attempts": 2, "draw": [3, 1, 1, 6]}, trials=8, successes=5,
                  match=_match(), weights=[0.5, 0.5], stage_seeds={"draw": 1},
                  timing={"select_s": 1.0, "sim_s": 1.0, "total_s": 2.0},
                  per_component=[{"component": j, "trials": 4, "successes": k} for j, k in ((0, 4), (1, 1))])
    fields.update(extra)
    return ResultsRecord(**fields)


def test_append_resume_and_types(tmp_path):
    path = tmp_path / "results.jsonl"
    store = ResultsStore(path)
    store.append(_record(run=0))
    store.append(_record(run=0, alg="fixed"))
    again = ResultsStore(path)
    assert again.finished() == {("hammer", 0, "learned"), ("hammer", 0, "fixed")}
    rec = again.records()[0]
    assert rec.tpr == 0.5 and rec.n_watson == 0 and rec.test_cll is None
    assert rec.success_ci == list(CI)
    assert again.records() == store.records()  # the store keeps what a reader of the file sees
    # every line is standard JSON
    for line in path.read_text().splitlines():
        json.loads(line)
    with pytest.raises(ValueError, match="already"):
        again.append(_record(run=0))
    bad = _record(run=5).to_dict()
    del bad["tpr"]
    with pytest.raises(ValueError, match="tpr"):
        ResultsRecord.from_dict(bad)


def test_failed_write_leaves_old_file(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    store = ResultsStore(path)
    store.append(_record(run=0))
    before = path.read_bytes()

    def crash(src, dst):
        raise KeyboardInterrupt("killed between write and rename")

    monkeypatch.setattr(files_mod.os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        store.append(_record(run=1))
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["results.jsonl"]  # no temp file left
    assert ResultsStore(path).finished() == {("hammer", 0, "learned")}


def test_torn_last_line_dropped_then_repaired(tmp_path):
    path = tmp_path / "results.jsonl"
    good = json.dumps(_record(run=0).to_dict() | {"test_cll": None, "tpr": 0.5, "n_watson": 0})
    path.write_text(good + "\n" + good[: len(good) // 2])
    with pytest.warns(RuntimeWarning, match="torn"):
        store = ResultsStore(path)
    assert store.finished() == {("hammer", 0, "learned")}
    store.append(_record(run=1))
    lines = path.read_text().splitlines()
    assert len(lines) == 2 and all(json.loads(x) for x in lines)


def _old_line():
    """A line as written before the success count was stored and the run task judged."""
    line = _record().to_dict()
    for name in ("trials", "successes", "success", "success_ci", "failure_reasons", "per_component",
                 "physical_tpr", "physical_prc"):
        del line[name]
    return line | {"sim_success": 0.625, "sim_success_ci": list(CI), "sim_n": 8, "sim_reasons": {"slip": 3},
                   "sim_per_component": [{"component": 0, "n": 4, "successes": 4, "success": 1.0},
                                         {"component": 1, "n": 4, "successes": 1, "success": 0.25}],
                   "physical_tpr": None, "physical_prc": None}


def test_a_former_line_is_read_through_the_mapping():
    rec = ResultsRecord.from_dict(_old_line())
    assert set(OLD_FIELD_NAMES.values()) <= set(rec.to_dict())
    assert (rec.trials, rec.successes, rec.success, rec.success_ci) == (8, 5, 0.625, list(CI))
    assert rec.failure_reasons == {"slip": 3}
    assert [(c["trials"], c["successes"]) for c in rec.per_component] == [(4, 4), (4, 1)]
    assert not set(OLD_FIELD_NAMES) & set(rec.to_dict())  # written back under the present names only
    assert ResultsRecord.from_dict(rec.to_dict()) == rec


def test_a_former_line_is_judged_on_reading_with_the_ceilings():
    rec = ResultsRecord.from_dict(_old_line())
    assert rec.needs_judgement and rec.physical_tpr is None
    judged = rec.judged([0.9, 0.9])
    # component 1 holds 1 of 4: the upper end of its Wilson interval is below 0.8 x 0.9
    assert wilson_interval(1, 4)[1] < 0.72 < wilson_interval(4, 4)[1]
    assert [c.physical_status for c in judged.match.components] == ["tp", "sim_fail"]
    assert (judged.physical_tpr, judged.physical_prc) == (0.5, 0.5) and not judged.needs_judgement
    assert rec.needs_judgement  # the record judged is a new one
    assert rec.judged(None).physical_tpr is None  # the purity rule needs the ceilings


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.__setitem__("successes", 9), "successes: 9 successes of 8 trials"),
    (lambda d: d.__setitem__("success", 0.5), r"success: must be successes / trials \(0.625\), got 0.5"),
    (lambda d: d.__setitem__("trials", -1), "trials: must be an integer >= 0"),
    (lambda d: d["per_component"][0].pop("trials"), "per_component: must be a list of per-component summaries"),
    (lambda d: d.__setitem__("weights", [1.0]), "weights: must be 2 weights"),
    (lambda d: d.__setitem__("success_ci", [0.6, 0.8]), "success_ci: must be the Wilson interval of successes / trials"),
])
def test_a_malformed_line_is_refused_naming_the_field(edit, match):
    line = _record().to_dict()
    edit(line)
    with pytest.raises(ValueError, match=match):
        ResultsRecord.from_dict(line)
