"""The statistics: Wilson intervals, summaries and t-tests, against closed forms."""

import math

import numpy as np
import pytest
from scipy import stats

from graspaff.statistics import compare_algorithms, summarize, wilson_bounds, wilson_interval


def test_wilson_matches_closed_form():
    k, n, z = 37, 120, stats.norm.ppf(0.975)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(centre - half, rel=1e-9) and hi == pytest.approx(centre + half)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(5, 3)


def test_summary_and_ttest():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0.8, 0.1, 30), rng.normal(0.6, 0.1, 30)
    s = summarize(list(a) + [None])
    assert s["n"] == 30 and s["mean"] == pytest.approx(a.mean()) and s["std"] == pytest.approx(a.std(ddof=1))
    one = summarize([0.25])
    assert one["mean"] == 0.25 and one["n"] == 1 and math.isnan(one["std"])
    t = compare_algorithms(a, b)
    # independent computation of the pooled-variance t statistic
    sp = math.sqrt(((a.var(ddof=1) + b.var(ddof=1)) / 2) * (2 / 30))
    assert t["statistic"] == pytest.approx((a.mean() - b.mean()) / sp)
    assert t["pvalue"] < 1e-6
    same = compare_algorithms(rng.normal(0, 1, 30), rng.normal(0, 1, 30))
    assert same["pvalue"] > 1e-3
    assert math.isnan(compare_algorithms([1.0], [2.0, 3.0])["pvalue"])
    assert math.isnan(compare_algorithms([1.0, 1.0], [1.0, 1.0])["pvalue"])
    assert compare_algorithms([1.0, 1.0], [0.5, 0.5])["pvalue"] == 0.0


@pytest.mark.parametrize("confidence", [0.95, 0.99])
def test_the_wilson_bounds_are_the_librarys_to_the_last_bit(confidence):
    n = np.array([n for n in (1, 2, 3, 7, 20, 61, 250) for _ in range(n + 1)])
    k = np.concatenate([np.arange(m + 1) for m in (1, 2, 3, 7, 20, 61, 250)])
    lo, hi = wilson_bounds(k, n, confidence)
    expected = np.array([wilson_interval(int(a), int(b), confidence) for a, b in zip(k, n)])
    assert np.array_equal(lo, expected[:, 0]) and np.array_equal(hi, expected[:, 1])
    assert np.isnan(wilson_bounds(np.array([0]), np.array([0]))[1]).all()
