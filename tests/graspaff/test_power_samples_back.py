"""scripts/power_samples_back.py: the judgement's power is the binomial mass the rule fails, the
detectable difference is the t-test's."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from graspaff.metrics import CEILING_FRACTION, wilson_interval

_spec = importlib.util.spec_from_file_location(
    "power_samples_back", Path(__file__).resolve().parents[2] / "scripts" / "power_samples_back.py")
power = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(power)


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
