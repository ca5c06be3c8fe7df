"""The JSON-lines results store: atomic appends, resume keys, torn-line tolerance."""

import json
import math
import os

import numpy as np
import pytest

from graspaff import results as results_mod
from graspaff.results import REQUIRED_FIELDS, ResultsStore, atomic_write_json, code_version, read_jsonl


def _record(obj="hammer", run=0, alg="learned", **extra):
    r = {f: None for f in REQUIRED_FIELDS}
    r.update(object=obj, run=run, algorithm=alg, tpr=np.float64(0.5), prc=1.0, test_cll=np.nan,
             n_watson=np.int64(0), n_girdle=2, sim_success=0.7, sim_success_ci=(0.6, 0.8),
             model_path="models/x.json", seed=3, code_version="v", params={"attempts": 2})
    r.update(extra)
    return r


def test_append_resume_and_types(tmp_path):
    path = tmp_path / "results.jsonl"
    store = ResultsStore(path)
    store.append(_record(run=0))
    store.append(_record(run=0, alg="fixed"))
    again = ResultsStore(path)
    assert again.finished() == {("hammer", 0, "learned"), ("hammer", 0, "fixed")}
    rec = again.records()[0]
    assert rec["tpr"] == 0.5 and rec["n_watson"] == 0 and rec["test_cll"] is None
    assert rec["sim_success_ci"] == [0.6, 0.8]
    # every line is standard JSON
    for line in path.read_text().splitlines():
        json.loads(line)
    with pytest.raises(ValueError, match="already"):
        again.append(_record(run=0))
    bad = _record(run=5)
    del bad["tpr"]
    with pytest.raises(ValueError, match="tpr"):
        again.append(bad)


def test_failed_write_leaves_old_file(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    store = ResultsStore(path)
    store.append(_record(run=0))
    before = path.read_bytes()

    def crash(src, dst):
        raise KeyboardInterrupt("killed between write and rename")

    monkeypatch.setattr(results_mod.os, "replace", crash)
    with pytest.raises(KeyboardInterrupt):
        store.append(_record(run=1))
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["results.jsonl"]  # no temp file left
    assert ResultsStore(path).finished() == {("hammer", 0, "learned")}


def test_torn_last_line_dropped_then_repaired(tmp_path):
    path = tmp_path / "results.jsonl"
    good = json.dumps(_record(run=0) | {"test_cll": None, "tpr": 0.5, "n_watson": 0})
    path.write_text(good + "\n" + good[: len(good) // 2])
    with pytest.warns(RuntimeWarning, match="torn"):
        store = ResultsStore(path)
    assert store.finished() == {("hammer", 0, "learned")}
    store.append(_record(run=1))
    lines = path.read_text().splitlines()
    assert len(lines) == 2 and all(json.loads(x) for x in lines)


def test_corrupt_middle_line_raises(tmp_path):
    path = tmp_path / "results.jsonl"
    path.write_text('{"a": 1}\n{broken\n{"b": 2}\n')
    with pytest.raises(ValueError, match="line 2"):
        read_jsonl(path)


def test_atomic_json_and_version(tmp_path):
    p = tmp_path / "sub" / "x.json"
    atomic_write_json(p, {"v": np.arange(3), "nan": math.nan})
    assert json.loads(p.read_text()) == {"v": [0, 1, 2], "nan": None}
    v = code_version()
    assert isinstance(v, str) and v
    assert not any(n.endswith(".tmp") for n in os.listdir(p.parent))
