"""graspaff.pipeline.power: the judgement's power is the binomial mass the rule fails, the
detectable difference is the t-test's."""

import json
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from graspaff.exceptions import InputError
from graspaff.matching import CEILING_FRACTION
from graspaff.pipeline import power
from graspaff.pipeline.layout import read_bounds
from graspaff.statistics import wilson_interval


@pytest.mark.parametrize("n, p, ceiling", [(15, 0.3, 1.0), (40, 0.5, 0.54), (40, 0.2, 0.45), (7, 0.9, 0.96)])
def test_the_judged_failing_probability_is_the_mass_of_every_failing_count(n, p, ceiling):
    brute = sum(stats.binom.pmf(x, n, p) for x in range(n + 1)
                if wilson_interval(x, n)[1] < CEILING_FRACTION * ceiling)
    assert power.judged_failing_probability(n, p, ceiling) == pytest.approx(brute, abs=1e-12)


def test_the_smallest_n_is_the_first_that_reaches_the_power():
    n = power.smallest_n(0.5, 0.96)
    assert power.judged_failing_probability(n, 0.5, 0.96) >= power.POWER
    assert power.judged_failing_probability(n - 1, 0.5, 0.96) < power.POWER


def test_the_detectable_difference_has_the_t_tests_power():
    sigma, runs = 0.05, 30
    se = sigma * np.sqrt(2 / runs)
    unpaired = power.detectable_difference(sigma, runs, paired=False)
    z = stats.norm.ppf(0.975) + stats.norm.ppf(power.POWER)  # the large-sample value
    assert z * se < unpaired < 1.03 * z * se
    assert power.detectable_difference(sigma, runs, paired=True) > unpaired
    rng = np.random.default_rng(0)
    a = rng.normal(unpaired, sigma, size=(4000, runs))
    b = rng.normal(0.0, sigma, size=(4000, runs))
    hits = stats.ttest_ind(a, b, axis=1).pvalue < power.ALPHA
    assert hits.mean() == pytest.approx(power.POWER, abs=0.025)


@pytest.mark.parametrize("sigma_b", [0.0, 0.03, 0.08])
def test_the_between_run_spread_is_recovered_from_simulated_runs(sigma_b):
    rng = np.random.default_rng(1)
    n, runs = 500, 4000
    p = np.clip(rng.normal(0.55, sigma_b, size=runs), 0.0, 1.0)
    fractions = rng.binomial(n, p) / n
    # the naive sd carries the binomial part, sqrt(0.55 * 0.45 / 500) = 0.022 at sigma_b = 0
    assert power.between_run_sd(fractions, n) == pytest.approx(sigma_b, abs=0.004)
    assert np.std(fractions, ddof=1) > power.between_run_sd(fractions, n) + 0.002


@pytest.mark.parametrize("successes, n, field", [(np.array([0.5]), 500, "successes"),
                                                  (np.ones((3, 2)), 500, "successes"),
                                                  (np.array([0.4, 0.6]), 1, "n")])
def test_the_between_run_spread_refuses_what_it_cannot_estimate(successes, n, field):
    with pytest.raises(ValueError, match=field):
        power.between_run_sd(successes, n)


def _study(tmp_path):
    (tmp_path / "bounds").mkdir()
    summary = {"success": 0.9, "ci": [0.8, 0.95], "reasons": {"slip": 2},
               "per_group": [{"n": 10, "success": 0.8, "ci": [0.5, 0.9]}, {"n": 10, "success": 1.0, "ci": [0.7, 1.0]}]}
    (tmp_path / "bounds" / "hammer.json").write_text(json.dumps({
        "object": "hammer", "grasp_names": ["precision", "power"],
        "ceiling_auto": summary, "ceiling_own": summary, "floor": {"success": 0.0, "ci": [0.0, 0.3], "reasons": {}}}))
    return tmp_path


def test_each_types_ceiling_comes_from_the_studys_bounds(tmp_path):
    study = _study(tmp_path)
    assert power.study_type_ceilings(read_bounds(study), study) == {"hammer": {"precision": 0.8, "power": 1.0}}
    assert set(power.type_shares("hammer")) == {"precision", "power"}


def test_a_folder_without_bounds_is_refused_by_name(tmp_path):
    with pytest.raises(InputError, match="--study"):
        power.study_type_ceilings(read_bounds(tmp_path), tmp_path)


def test_the_measured_table_gives_each_cells_spread_and_the_learned_lead(tmp_path):
    rng = np.random.default_rng(2)
    records = [SimpleNamespace(object="hammer", algorithm=a, run=i, trials=500,
                               success=float(rng.binomial(500, p) / 500))
               for a, p in (("learned", 0.6), ("fixed", 0.1)) for i in range(30)]
    records.append(SimpleNamespace(object="hammer", algorithm="fixed", run=30, trials=0, success=None))
    rows = {line.split()[1]: line.split() for line in power.measured_spread_table(records, tmp_path)
            if line.strip().startswith("hammer")}
    learned = np.mean([r.success for r in records[:30]])
    fixed = np.mean([r.success for r in records[30:60]])
    assert rows["learned"][2] == rows["fixed"][2] == "30"
    assert float(rows["fixed"][3]) == pytest.approx(fixed, abs=5e-4)
    assert float(rows["fixed"][-1]) == pytest.approx(learned - fixed, abs=5e-4)
    assert rows["learned"][-1] == "|"  # no lead of the learned offset over itself


@pytest.mark.parametrize("ceiling", [0.9, 0.45])
def test_the_walk_finds_the_largest_failing_count_of_every_n(ceiling):
    bar = CEILING_FRACTION * ceiling
    for n in (1, 2, 7, 40, 133):
        brute = max((x for x in range(n + 1) if wilson_interval(x, n)[1] < bar), default=-1)
        assert power.largest_failing_count(n, ceiling) == brute
