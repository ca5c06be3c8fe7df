"""The docs/spec.md §4 matching rules, the physical judgement and the ARI, on hand-made tables."""

import math

import numpy as np
import pytest
from sklearn.metrics import adjusted_rand_score

from graspaff.matching import (
    MatchResult,
    adjusted_rand_index,
    count_sampled_back,
    judge_physically,
    match_components,
)
from graspaff.statistics import wilson_interval


def _labels(table):
    """(true, assigned) label arrays from a {(component, type): count} table."""
    true, assigned = [], []
    for (j, k), c in table.items():
        true += [k] * c
        assigned += [j] * c
    return np.array(true), np.array(assigned)


@pytest.mark.parametrize("rule", ["purity", "majority"])
def test_perfect_recovery(rule):
    y, a = _labels({(0, 1): 40, (1, 0): 60})
    m = match_components(y, a, ["girdle", "girdle"], ["girdle", "girdle"], rule=rule)
    assert (m.tp, m.fp, m.fn) == (2, 0, 0)
    assert m.tpr == 1.0 and m.prc == 1.0
    assert m.type_to_component == {1: 0, 0: 1}
    assert [c.status for c in m.components] == ["tp", "tp"]


@pytest.mark.parametrize("rule", ["purity", "majority"])
def test_impure_component_is_false_positive(rule):
    # component 1 holds types 1 and 2 equally: no type's candidate under either rule -> impure
    y, a = _labels({(0, 0): 50, (1, 1): 25, (1, 2): 25})
    m = match_components(y, a, ["watson"] * 2, ["watson"] * 3, rule=rule)
    assert [c.status for c in m.components] == ["tp", "impure"]
    assert m.components[1].majority_type is None
    assert m.components[1].purity == pytest.approx(0.5)
    assert (m.tp, m.fp, m.fn) == (1, 1, 2)
    assert m.tpr == pytest.approx(1 / 3) and m.prc == pytest.approx(1 / 2)


def test_bare_majority_counts_only_under_the_majority_rule():
    y, a = _labels({(0, 0): 26, (0, 1): 25})
    m = match_components(y, a, ["watson"], ["watson", "watson"], rule="majority")
    assert m.rule == "majority"
    assert m.components[0].status == "tp" and m.components[0].matched_type == 0
    m = match_components(y, a, ["watson"], ["watson", "watson"])
    assert m.rule == "purity" and m.components[0].status == "impure" and m.tp == 0
    assert m.components[0].majority_type == 0


def test_random_split_of_two_types_passes_only_the_majority_rule():
    # a random split: two components, each ~51 % of one type and ~49 % of the other
    y, a = _labels({(0, 0): 64, (0, 1): 61, (1, 0): 61, (1, 1): 64})
    kinds = ["girdle", "girdle"]
    old = match_components(y, a, kinds, kinds, rule="majority")
    assert (old.tpr, old.prc) == (1.0, 1.0)
    new = match_components(y, a, kinds, kinds)
    assert [c.status for c in new.components] == ["impure", "impure"]
    assert (new.tp, new.fp, new.fn, new.tpr, new.prc) == (0, 2, 2, 0.0, 0.0)
    # the partition carries (almost) no information about the types
    assert abs(new.ari) < 0.01 and new.ari == old.ari


def test_small_pure_fragment_is_not_the_true_positive():
    # a small pure fragment: type 0 has 125 test samples, a pure 10 in component 0 and 115 in
    # component 1, which is a bare majority of type 1 (125 vs 115)
    y, a = _labels({(0, 0): 10, (1, 0): 115, (1, 1): 125})
    kinds = ["girdle", "girdle"]
    old = match_components(y, a, kinds, kinds, rule="majority")
    assert old.type_to_component == {0: 0, 1: 1} and old.tpr == 1.0
    new = match_components(y, a, kinds, kinds)
    assert [c.status for c in new.components] == ["fragment", "impure"]
    assert new.components[0].purity == 1.0
    assert (new.tp, new.fn, new.tpr, new.prc) == (0, 2, 0.0, 0.0)


def test_purity_threshold_is_inclusive():
    kinds = ["watson"] * 2
    # exactly 80 % pure (40 of 50) is a candidate, 39 of 49 (79.6 %) is not
    y, a = _labels({(0, 0): 40, (0, 1): 10, (1, 1): 50})
    assert [c.status for c in match_components(y, a, kinds, kinds).components] == ["tp", "tp"]
    y, a = _labels({(0, 0): 39, (0, 1): 10, (1, 1): 50})
    m = match_components(y, a, kinds, kinds)
    assert [c.status for c in m.components] == ["impure", "tp"]
    assert m.components[0].purity == pytest.approx(39 / 49)


def test_coverage_threshold_is_inclusive():
    kinds = ["watson"] * 3
    # type 0 has 90 test samples; its only pure component holds exactly a third (30) ...
    y, a = _labels({(0, 0): 30, (1, 0): 60, (1, 1): 60, (2, 2): 40})
    m = match_components(y, a, kinds, kinds)
    assert [c.status for c in m.components] == ["tp", "impure", "tp"]
    assert m.type_to_component == {0: 0, 2: 2}
    # ... one sample fewer (29 of 89) is a fragment
    y, a = _labels({(0, 0): 29, (1, 0): 60, (1, 1): 60, (2, 2): 40})
    m = match_components(y, a, kinds, kinds)
    assert [c.status for c in m.components] == ["fragment", "impure", "tp"]
    assert (m.tp, m.fp, m.fn) == (1, 2, 2)


def test_largest_candidate_wins_and_others_are_splits():
    # two pure components of type 0 (60 and 40 of its 100): the larger is the TP, the other a
    # split although it too holds more than a third
    y, a = _labels({(0, 0): 40, (1, 0): 60, (2, 1): 50})
    m = match_components(y, a, ["girdle"] * 3, ["girdle", "girdle"])
    assert [c.status for c in m.components] == ["split", "tp", "tp"]
    assert m.prc == pytest.approx(2 / 3) and m.tpr == 1.0


def test_unknown_rule_is_refused():
    with pytest.raises(ValueError, match="rule"):
        match_components([0], [0], ["watson"], ["watson"], rule="strict")


@pytest.mark.parametrize("rule", ["purity", "majority"])
def test_split_grasp_largest_wins(rule):
    # type 0 split over components 0 (30) and 2 (70): the larger (2) is the TP, 0 a split
    y, a = _labels({(0, 0): 30, (1, 1): 100, (2, 0): 70})
    m = match_components(y, a, ["girdle"] * 3, ["girdle", "girdle"], rule=rule)
    assert [c.status for c in m.components] == ["split", "tp", "tp"]
    assert m.type_to_component == {0: 2, 1: 1}
    assert (m.tp, m.fp, m.fn) == (2, 1, 0)
    assert m.prc == pytest.approx(2 / 3)


@pytest.mark.parametrize("rule", ["purity", "majority"])
def test_wrong_kind_not_rescued_by_split(rule):
    # largest type-0 component has the wrong kind; the smaller correct-kind one stays a split
    y, a = _labels({(0, 0): 80, (1, 0): 20, (2, 1): 50})
    m = match_components(y, a, ["watson", "girdle", "girdle"], ["girdle", "girdle"], rule=rule)
    assert [c.status for c in m.components] == ["wrong_kind", "split", "tp"]
    assert (m.tp, m.fp, m.fn) == (1, 2, 1)
    assert m.tpr == 0.5 and m.prc == pytest.approx(1 / 3)


@pytest.mark.parametrize("rule", ["purity", "majority"])
def test_empty_component_is_false_positive(rule):
    y, a = _labels({(0, 0): 10, (1, 1): 10})
    m = match_components(y, a, ["watson"] * 3, ["watson"] * 2, rule=rule)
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


def test_majority_rule_demotes_a_mostly_failing_tp():
    y, a = _labels({(0, 0): 50, (1, 1): 50, (2, 1): 10})
    m = match_components(y, a, ["girdle"] * 3, ["girdle", "girdle"], rule="majority")
    assert m.tp == 2
    # component 0 succeeds 8/10, component 1 only 4/10 (mostly fails), 2 gets no samples
    labels = np.array([0] * 10 + [1] * 10)
    ok = np.array([1] * 8 + [0] * 2 + [1] * 4 + [0] * 6, dtype=bool)
    judge_physically(count_sampled_back(m, labels, ok))
    c0, c1, c2 = m.components
    assert (c0.trials, c0.successes, c0.physical_status) == (10, 8, "tp")
    assert (c1.trials, c1.successes, c1.physical_status) == (10, 4, "sim_fail")
    assert c2.trials == 0 and c2.physical_status == "split" and math.isnan(c2.success)
    assert m.physical_tp == 1 and m.physical_tpr == 0.5 and m.physical_prc == pytest.approx(1 / 3)
    # exactly half is not "mostly fail"
    m2 = match_components(y, a, ["girdle"] * 3, ["girdle", "girdle"], rule="majority")
    judge_physically(count_sampled_back(m2, [1, 1], [True, False]))
    assert m2.components[1].physical_status == "tp"


def _outcomes(per_component):
    """(labels, success) arrays from [(successes, n), ...] per component."""
    labels, ok = [], []
    for j, (k, n) in enumerate(per_component):
        labels += [j] * n
        ok += [True] * k + [False] * (n - k)
    return np.array(labels), np.array(ok)


def test_purity_rule_demotes_a_tp_clearly_below_its_ceiling():
    y, a = _labels({(0, 0): 50, (1, 1): 50, (2, 2): 50})
    kinds = ["watson"] * 3
    m = match_components(y, a, kinds, kinds)
    # ceilings 0.9, 0.9, 0.5: bars 0.72, 0.72, 0.40
    # component 0: 60/100, Wilson upper 0.69 < 0.72 -> demoted;
    # component 1: 66/100 (point estimate below the bar, upper 0.75 above it) -> kept;
    # component 2: 32/100 is far below 0.8 x 0.9 but its own type's ceiling is 0.5 -> kept
    labels, ok = _outcomes([(60, 100), (66, 100), (32, 100)])
    assert wilson_interval(60, 100)[1] < 0.72 < wilson_interval(66, 100)[1]
    assert wilson_interval(32, 100)[1] > 0.40
    judge_physically(count_sampled_back(m, labels, ok), type_ceiling=[0.9, 0.9, 0.5])
    assert [c.physical_status for c in m.components] == ["sim_fail", "tp", "tp"]
    assert m.physical_tp == 2 and m.physical_tpr == pytest.approx(2 / 3)
    # the ceilings follow the matched type, not the component index
    y, a = _labels({(0, 2): 50, (1, 1): 50, (2, 0): 50})
    m = match_components(y, a, kinds, kinds)
    judge_physically(count_sampled_back(m, labels, ok), type_ceiling=[0.5, 0.9, 0.9])
    assert [c.physical_status for c in m.components] == ["sim_fail", "tp", "tp"]


def test_purity_rule_needs_the_ceiling_and_checks_it():
    y, a = _labels({(0, 0): 50, (1, 1): 50})
    kinds = ["watson"] * 2
    labels, ok = _outcomes([(0, 40), (40, 40)])
    m = judge_physically(count_sampled_back(match_components(y, a, kinds, kinds), labels, ok))
    assert m.physical_tpr is None and m.physical_tp is None
    assert [c.physical_status for c in m.components] == ["", ""]
    assert m.components[0].trials == 40
    # a type without a ceiling value cannot be judged; the other can
    judge_physically(m, [None, 0.9])
    assert [c.physical_status for c in m.components] == ["tp", "tp"]
    judge_physically(m, [0.9, 0.9])
    assert [c.physical_status for c in m.components] == ["sim_fail", "tp"]
    with pytest.raises(ValueError, match="type_ceiling"):
        judge_physically(m, [0.9])
    with pytest.raises(ValueError, match="type_ceiling"):
        judge_physically(m, [0.9, 1.5])


def test_counting_sampled_back_outcomes_judges_nothing():
    y, a = _labels({(0, 0): 50, (1, 1): 50})
    m = match_components(y, a, ["watson"] * 2, ["watson"] * 2, rule="majority")
    assert count_sampled_back(m, [0, 0, 1], [True, False, False]) is m
    assert [(c.trials, c.successes) for c in m.components] == [(2, 1), (1, 0)]
    assert [c.physical_status for c in m.components] == ["", ""] and m.physical_tp is None
    with pytest.raises(ValueError, match="sample_success"):
        count_sampled_back(m, [0, 1], [True])
    with pytest.raises(ValueError, match="sample_labels"):
        count_sampled_back(m, [2], [True])


def test_match_round_trips_through_its_dict():
    y, a = _labels({(0, 0): 50, (1, 1): 30, (2, 1): 20, (3, 0): 0})
    m = match_components(y, a, ["girdle"] * 4, ["girdle", "girdle"])
    judge_physically(count_sampled_back(m, *_outcomes([(9, 10), (2, 10), (5, 5), (0, 0)])), type_ceiling=[0.9, 0.9])
    back = MatchResult.from_dict(m.to_dict())
    assert back.to_dict() == m.to_dict()
    assert back.type_to_component == {0: 0, 1: 1} and math.isnan(back.components[3].purity)
    # dictionaries written before the rule was recorded came from the majority rule
    old = m.to_dict()
    del old["rule"], old["ari"]
    back = MatchResult.from_dict(old)
    assert back.rule == "majority" and math.isnan(back.ari)
    # and before the counts were named trials/successes, they were sim_n/sim_successes
    old = m.to_dict()
    for c in old["components"]:
        c["sim_n"], c["sim_successes"] = c.pop("trials"), c.pop("successes")
    assert MatchResult.from_dict(old).to_dict() == m.to_dict()


def test_ari_agrees_with_sklearn():
    rng = np.random.default_rng(3)
    for n, k, m in [(250, 2, 2), (250, 6, 10), (37, 3, 1), (500, 2, 5), (12, 12, 12)]:
        y = rng.integers(0, k, n)
        a = np.where(rng.random(n) < 0.7, y, rng.integers(0, m, n))  # partly informative
        assert adjusted_rand_index(y, a) == pytest.approx(adjusted_rand_score(y, a), abs=1e-12)
        r = rng.integers(0, m, n)
        assert adjusted_rand_index(y, r) == pytest.approx(adjusted_rand_score(y, r), abs=1e-12)
    # renaming clusters changes nothing; degenerate partitions follow sklearn's convention
    y = np.array([0, 0, 1, 1, 2, 2])
    assert adjusted_rand_index(y, [5, 5, 3, 3, 9, 9]) == 1.0
    for a, b in [([0] * 6, [0] * 6), (range(6), range(6)), ([0] * 6, range(6)), ([1], [0]), ([], [])]:
        assert adjusted_rand_index(a, b) == pytest.approx(adjusted_rand_score(list(a), list(b)))
    assert adjusted_rand_index([0, 0, 1, 1], [0, 1, 0, 1]) == pytest.approx(-0.5)
    with pytest.raises(ValueError, match="labels_pred"):
        adjusted_rand_index([0, 1], [0])


def test_match_ari_is_the_ari_of_its_labels():
    # match_components reads the ARI off its own contingency table, whose empty components and
    # unseen types are rows and columns of zeros
    rng = np.random.default_rng(5)
    for n in (0, 1, 60):
        y = rng.integers(0, 3, n)  # type 3 never occurs
        a = rng.integers(1, 5, n)  # component 0 stays empty
        match = match_components(y, a, ["watson"] * 6, ["girdle"] * 4)
        assert match.ari == adjusted_rand_index(y, a)


def test_match_reports_the_ari_of_its_assignment():
    y, a = _labels({(0, 0): 30, (1, 1): 100, (2, 0): 70})
    m = match_components(y, a, ["girdle"] * 3, ["girdle", "girdle"])
    assert m.ari == pytest.approx(adjusted_rand_score(y, a))
