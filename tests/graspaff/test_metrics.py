"""The SPEC §4 matching rule, the physical judgement and the statistics, on hand-made tables."""

import math

import numpy as np
import pytest
from scipy import stats

from graspaff.metrics import (
    compare_algorithms,
    match_components,
    physical_judgement,
    summarize,
    wilson_interval,
)


def _labels(table):
    """(true, assigned) label arrays from a {(component, type): count} table."""
    true, assigned = [], []
    for (j, k), c in table.items():
        true += [k] * c
        assigned += [j] * c
    return np.array(true), np.array(assigned)


def test_perfect_recovery():
    y, a = _labels({(0, 1): 40, (1, 0): 60})
    m = match_components(y, a, ["girdle", "girdle"], ["girdle", "girdle"])
    assert (m.tp, m.fp, m.fn) == (2, 0, 0)
    assert m.tpr == 1.0 and m.prc == 1.0
    assert m.type_to_component == {1: 0, 0: 1}
    assert [c.status for c in m.components] == ["tp", "tp"]


def test_impure_component_is_false_positive():
    # component 1 holds types 1 and 2 equally: no majority ("more than half") -> impure
    y, a = _labels({(0, 0): 50, (1, 1): 25, (1, 2): 25})
    m = match_components(y, a, ["watson"] * 2, ["watson"] * 3)
    assert [c.status for c in m.components] == ["tp", "impure"]
    assert m.components[1].majority_type is None
    assert m.components[1].purity == pytest.approx(0.5)
    assert (m.tp, m.fp, m.fn) == (1, 1, 2)
    assert m.tpr == pytest.approx(1 / 3) and m.prc == pytest.approx(1 / 2)


def test_bare_majority_counts():
    y, a = _labels({(0, 0): 26, (0, 1): 25})
    m = match_components(y, a, ["watson"], ["watson", "watson"])
    assert m.components[0].status == "tp" and m.components[0].matched_type == 0


def test_split_grasp_largest_wins():
    # type 0 split over components 0 (30) and 2 (70): the larger (2) is the TP, 0 a split
    y, a = _labels({(0, 0): 30, (1, 1): 100, (2, 0): 70})
    m = match_components(y, a, ["girdle"] * 3, ["girdle", "girdle"])
    assert [c.status for c in m.components] == ["split", "tp", "tp"]
    assert m.type_to_component == {0: 2, 1: 1}
    assert (m.tp, m.fp, m.fn) == (2, 1, 0)
    assert m.prc == pytest.approx(2 / 3)


def test_wrong_family_not_rescued_by_split():
    # largest type-0 component has the wrong family; the smaller correct-family one stays a split
    y, a = _labels({(0, 0): 80, (1, 0): 20, (2, 1): 50})
    m = match_components(y, a, ["watson", "girdle", "girdle"], ["girdle", "girdle"])
    assert [c.status for c in m.components] == ["wrong_family", "split", "tp"]
    assert (m.tp, m.fp, m.fn) == (1, 2, 1)
    assert m.tpr == 0.5 and m.prc == pytest.approx(1 / 3)


def test_empty_component_is_false_positive():
    y, a = _labels({(0, 0): 10, (1, 1): 10})
    m = match_components(y, a, ["watson"] * 3, ["watson"] * 2)
    assert m.components[2].status == "empty" and m.components[2].n_assigned == 0
    assert math.isnan(m.components[2].purity)
    assert m.prc == pytest.approx(2 / 3)
    d = m.to_dict()
    assert d["components"][2]["purity"] is None


def test_bad_input_messages():
    with pytest.raises(ValueError, match="kinds"):
        match_components([0], [0], ["vonmises"], ["watson"])
    with pytest.raises(ValueError, match="assigned"):
        match_components([0, 0], [0], ["watson"], ["watson"])
    with pytest.raises(ValueError, match="true_labels"):
        match_components([3], [0], ["watson"], ["watson"])
    with pytest.raises(ValueError, match="assigned"):
        match_components([0], [2], ["watson"], ["watson"])


def test_physical_judgement_demotes_failing_tp():
    y, a = _labels({(0, 0): 50, (1, 1): 50, (2, 1): 10})
    m = match_components(y, a, ["girdle"] * 3, ["girdle", "girdle"])
    assert m.tp == 2
    # component 0 succeeds 8/10, component 1 only 4/10 (mostly fails), 2 gets no samples
    labels = np.array([0] * 10 + [1] * 10)
    ok = np.array([1] * 8 + [0] * 2 + [1] * 4 + [0] * 6, dtype=bool)
    physical_judgement(m, labels, ok)
    c0, c1, c2 = m.components
    assert (c0.sim_n, c0.sim_successes, c0.physical_status) == (10, 8, "tp")
    assert (c1.sim_n, c1.sim_successes, c1.physical_status) == (10, 4, "sim_fail")
    assert c2.sim_n == 0 and c2.physical_status == "split" and math.isnan(c2.sim_success)
    assert m.physical_tp == 1 and m.physical_tpr == 0.5 and m.physical_prc == pytest.approx(1 / 3)
    # exactly half is not "mostly fail"
    m2 = match_components(y, a, ["girdle"] * 3, ["girdle", "girdle"])
    physical_judgement(m2, [1, 1], [True, False])
    assert m2.components[1].physical_status == "tp"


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
