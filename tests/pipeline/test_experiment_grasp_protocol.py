"""The grasp test's protocol is a recorded experiment setting: flag -> config -> tasks -> the
simulator, the records and the bounds; the default gives the reference's verdicts."""

import json

import pytest

from graspaff.exceptions import InputError
from graspaff.pipeline.cli import main as cli
from graspaff.pipeline.config import ExperimentConfig
from graspaff.files import read_json, read_jsonl

#: One object, one run, a few postures sampled back: the physics is what changes.
TINY = ["--objects", "hammer", "--runs", "1", "--attempts", "2", "--steps", "3", "--max-components", "2",
        "--samples-back", "16", "--n-per-type", "30", "--draw", "24,8,8,12", "--seed", "3", "--quiet",
        "--no-cache", "--workers", "1"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for name in ("default", "reference"):
        out[name] = tmp_path_factory.mktemp(name)
        extra = [] if name == "default" else ["--grasp-protocol", name]
        assert cli(["experiment", *TINY, *extra, "--out", str(out[name])]) == 0
    return out


def test_the_protocol_is_recorded_and_reaches_the_simulator(runs, monkeypatch):
    for name, folder in runs.items():
        assert json.loads((folder / "config.json").read_text())["fingerprint"]["grasp_protocol"] == name
        assert read_json(folder / "bounds" / "hammer.json")["grasp_protocol"] == name
        for r in read_jsonl(folder / "results.jsonl"):
            assert r["params"]["grasp_protocol"] == name
    default, reference = (sorted(read_jsonl(runs[k] / "results.jsonl"), key=lambda r: r["algorithm"])
                          for k in ("default", "reference"))
    # the same models and postures; the default stops failed trials but gives the same verdicts
    for d, r in zip(default, reference):
        assert (d["trials"], d["success"], d["failure_reasons"]) == (r["trials"], r["success"], r["failure_reasons"])
    base = {k: read_json(runs[k] / "bounds" / "hammer.json") for k in runs}
    assert base["default"]["ceiling_own"] == base["reference"]["ceiling_own"]
    assert base["default"]["floor"] == base["reference"]["floor"]


def test_changing_the_protocol_is_refused(runs, capsys):
    with pytest.raises(SystemExit):
        cli(["experiment", *TINY, "--grasp-protocol", "reference", "--out", str(runs["default"])])
    assert "differs in ['grasp_protocol']" in capsys.readouterr().err


def test_unknown_protocol_is_refused_before_any_work(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli(["experiment", *TINY, "--grasp-protocol", "fast", "--out", str(tmp_path / "never")])
    assert exc.value.code == 2 and "--grasp-protocol" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()
    with pytest.raises(InputError, match="grasp_protocol: unknown 'fast'"):
        ExperimentConfig(grasp_protocol="fast").validate()
