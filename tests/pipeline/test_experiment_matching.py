"""The matching rule is a recorded experiment setting: flag -> config -> records -> report."""

import json

import pytest

from graspaff.pipeline.cli import main as cli
from graspaff.files import read_jsonl
from graspaff.matching import match_components
from sim.objects import get_object

#: One object, one run, no physics: only the matching changes between the two rules.
TINY = ["--objects", "hammer", "--runs", "1", "--attempts", "2", "--steps", "3", "--max-components", "2",
        "--samples-back", "0", "--n-per-type", "30", "--draw", "24,8,8,12", "--seed", "3", "--quiet"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for rule in ("purity", "majority"):
        out[rule] = tmp_path_factory.mktemp(rule)
        extra = [] if rule == "purity" else ["--matching", rule]  # purity is the default
        assert cli(["experiment", *TINY, *extra, "--out", str(out[rule])]) == 0
    return out


def test_rule_is_recorded_and_applied(runs):
    for rule, folder in runs.items():
        assert json.loads((folder / "config.json").read_text())["fingerprint"]["matching"] == rule
        for r in read_jsonl(folder / "results.jsonl"):
            assert r["params"]["matching"] == rule and r["match"]["rule"] == rule
            assert -1 <= r["ari"] <= 1
    # same draws and models under both rules: the hard assignment, hence the ARI, is the same
    purity, majority = (sorted(read_jsonl(runs[k] / "results.jsonl"), key=lambda r: r["algorithm"])
                        for k in ("purity", "majority"))
    assert [r["ari"] for r in purity] == [r["ari"] for r in majority]
    assert [r["test_cll"] for r in purity] == [r["test_cll"] for r in majority]
    # each record's TPR and PRC are its rule's, recomputed from its own label table
    for rule, recs in (("purity", purity), ("majority", majority)):
        for r in recs:
            y, a = [], []
            for c in r["match"]["components"]:
                for k, n in enumerate(c["type_counts"]):
                    y += [k] * n
                    a += [c["component"]] * n
            m = match_components(y, a, r["kinds"], get_object("hammer").kinds, rule=rule)
            assert (m.tpr, m.prc) == (r["tpr"], r["prc"])
            assert [c.status for c in m.components] == [c["status"] for c in r["match"]["components"]]


def test_report_names_the_rule(runs, tmp_path):
    for rule, folder in runs.items():
        assert cli(["report", str(folder), "--out", str(tmp_path / rule)]) == 0
        text = (tmp_path / rule / "report.md").read_text()
        assert f"Matching rule `{rule}`:" in text and "| hammer | ARI |" in text


def test_changing_the_rule_is_refused(runs, capsys):
    with pytest.raises(SystemExit):
        cli(["experiment", *TINY, "--matching", "majority", "--out", str(runs["purity"])])
    assert "different configuration (differs in ['matching'])" in capsys.readouterr().err


def test_unknown_rule_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli(["experiment", *TINY, "--matching", "strict", "--out", str(tmp_path / "never")])
    assert exc.value.code == 2 and "--matching" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()
