"""graspaff.pipeline.step_convergence: settings against a finer step, on a small mix."""

from __future__ import annotations

import json

import pytest

from graspaff.pipeline import step_convergence as sc


def test_a_sweep_compares_each_setting_with_its_own_finer_step_and_reuses_its_runs(tmp_path):
    result = sc.sweep(tmp_path, ["spoon"], 6, 0, ["", "contact_timeconst=0.01"], refinement=2.0, n_threads=1)
    rows = {r["setting"]: r for r in result["rows"]}
    assert list(rows) == ["default", "contact_timeconst=0.01", "chaos floor"]
    assert rows["default"]["reference"] == "default:timestep=0.0005"
    assert rows["contact_timeconst=0.01"]["reference"] == "default:contact_timeconst=0.01,timestep=0.0005"
    assert rows["chaos floor"]["reference"] == "default:timestep=0.0010005"
    for r in rows.values():
        s = r["summary"]
        assert s["n"] == 6 and s["criteria"] == sc.CONVERGENCE_CRITERIA
        assert s["candidate"].endswith("timestep=0.001")
        assert s["protocols"]["reference"]["timestep"] == pytest.approx(float(r["reference"].rsplit("=", 1)[1]))
    assert rows["contact_timeconst=0.01"]["summary"]["protocols"]["candidate"]["contact_timeconst"] == 0.01
    table = (tmp_path / "convergence.md").read_text()
    assert table.count("\n| ") == 4 and "chaos floor" in table
    assert json.loads((tmp_path / "convergence.json").read_text())["refinement"] == 2.0

    runs = sorted(tmp_path.glob("results-*.json"))
    assert len(runs) == 5  # the default's coarse run serves its own row and the floor's
    again = sc.sweep(tmp_path, ["spoon"], 6, 0, [""], refinement=2.0, n_threads=1)
    assert sorted(tmp_path.glob("results-*.json")) == runs
    assert again["rows"][0]["summary"]["agreement"] == rows["default"]["summary"]["agreement"]


def test_bad_settings_and_refinements_are_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match="settings: 'contact_timeconst=soft'"):
        sc.sweep(tmp_path, ["spoon"], 6, 0, ["contact_timeconst=soft"])
    with pytest.raises(ValueError, match="refinement"):
        sc.sweep(tmp_path, ["spoon"], 6, 0, [""], refinement=1.0)
    assert not list(tmp_path.iterdir())
