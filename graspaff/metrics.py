"""Evaluation measures of the experiments (SPEC §4): cluster recovery, physical judgement, statistics.

Pure numpy/scipy. The matching rule, stated once here because every reported TPR and PRC
depends on it:

* The test samples are hard-assigned to the model's components (``model.predict``).
* For a component, its *majority type* is the ground-truth grasp type holding **more than half**
  of the test samples assigned to it ("most of its samples"); a component without such a type is
  ``impure``, a component with no assigned test sample is ``empty``.
* Among the components whose majority type is ``k``, the *largest* one is the one holding the
  most samples of type ``k`` (ties: more assigned samples, then the lower index). The others are
  ``split`` (an extra split of a grasp).
* The largest majority-``k`` component is the true positive for ``k`` when its orientation family
  is the one expected for ``k``; otherwise it is ``wrong_family`` and ``k`` has no true positive
  (the next-largest is not promoted: it is still a split of the same grasp).
* Every component that is not a true positive is a false positive; every grasp type without a
  true positive is a false negative. ``TPR = TP / (TP + FN) = TP / K`` and
  ``PRC = TP / (TP + FP) = TP / M`` over the model's M components (empty ones included).

The physical judgement (SPEC §4, second paragraph) then turns a true positive into a false
positive when its sampled-back postures *mostly fail*: fewer than half of them succeed in the
grasp test. A component that received no sampled-back posture cannot be judged and keeps its
matching status (``sim_n == 0`` in its details).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from typing import Sequence

import numpy as np
from scipy import stats

FAMILIES = ("watson", "girdle")

#: Component statuses produced by :func:`match_components`.
STATUSES = ("tp", "impure", "split", "wrong_family", "empty")


@dataclass
class ComponentMatch:
    """Matching details of one model component on the test set.

    Attributes
    ----------
    component : int
        Index of the component in the model.
    kind : str
        Its orientation family, ``"watson"`` or ``"girdle"``.
    n_assigned : int
        Test samples hard-assigned to it.
    type_counts : list of int
        Of those, how many are of each ground-truth grasp type.
    majority_type : int or None
        Grasp type holding more than half of its samples, ``None`` when there is none.
    purity : float
        Largest fraction of one type among its samples (``nan`` when empty).
    status : str
        One of :data:`STATUSES`.
    matched_type : int or None
        The grasp type it is the true positive for (only when ``status == "tp"``).
    sim_n, sim_successes : int
        Sampled-back postures drawn from this component and how many succeeded
        (filled in by :func:`physical_judgement`; 0 before).
    physical_status : str
        ``status`` after the physical judgement: ``"sim_fail"`` replaces ``"tp"`` when its
        postures mostly fail.
    """

    component: int
    kind: str
    n_assigned: int
    type_counts: list[int]
    majority_type: int | None
    purity: float
    status: str
    matched_type: int | None
    sim_n: int = 0
    sim_successes: int = 0
    physical_status: str = ""

    @property
    def sim_success(self) -> float:
        """Success fraction of its sampled-back postures (``nan`` when none)."""
        return self.sim_successes / self.sim_n if self.sim_n else math.nan


@dataclass
class MatchResult:
    """TP/FP/FN counts, TPR, PRC and per-component details of one model on one test set."""

    n_types: int
    n_components: int
    tp: int
    fp: int
    fn: int
    tpr: float
    prc: float
    components: list[ComponentMatch]
    type_to_component: dict[int, int] = field(default_factory=dict)
    physical_tp: int | None = None
    physical_tpr: float | None = None
    physical_prc: float | None = None

    def to_dict(self) -> dict:
        """JSON-ready dictionary (``nan`` purities become ``None``)."""
        d = asdict(self)
        d["type_to_component"] = {str(k): v for k, v in self.type_to_component.items()}
        for c in d["components"]:
            if isinstance(c["purity"], float) and math.isnan(c["purity"]):
                c["purity"] = None
        return d


def _as_labels(name: str, values, n: int | None = None) -> np.ndarray:
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array of integer labels, got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.equal(np.mod(arr, 1), 0)):
            raise ValueError(f"{name}: labels must be integers")
        arr = arr.astype(np.int64)
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name}: expected {n} labels, got {arr.shape[0]}")
    if arr.size and arr.min() < 0:
        raise ValueError(f"{name}: labels must be >= 0, got {arr.min()}")
    return arr.astype(np.int64)


def _check_families(name: str, families: Sequence[str]) -> list[str]:
    out = [str(f) for f in families]
    bad = [f for f in out if f not in FAMILIES]
    if bad:
        raise ValueError(f"{name}: unknown orientation families {bad}; expected one of {FAMILIES}")
    return out


def match_components(
    true_labels,
    assigned,
    kinds: Sequence[str],
    expected_families: Sequence[str],
) -> MatchResult:
    """Apply the SPEC §4 matching rule (see the module docstring).

    Parameters
    ----------
    true_labels : array_like of int, shape (N,)
        Ground-truth grasp type of every test sample, in ``0 .. K-1``.
    assigned : array_like of int, shape (N,)
        Component each test sample is hard-assigned to, in ``0 .. M-1``.
    kinds : sequence of str, length M
        Orientation family of every model component.
    expected_families : sequence of str, length K
        Orientation family expected for every grasp type.

    Returns
    -------
    MatchResult
    """
    kinds = _check_families("kinds", kinds)
    expected = _check_families("expected_families", expected_families)
    n_comp, n_types = len(kinds), len(expected)
    if n_comp < 1:
        raise ValueError("kinds: the model must have at least one component")
    if n_types < 1:
        raise ValueError("expected_families: there must be at least one grasp type")
    y = _as_labels("true_labels", true_labels)
    a = _as_labels("assigned", assigned, n=y.shape[0])
    if y.size and y.max() >= n_types:
        raise ValueError(f"true_labels: label {y.max()} out of range for {n_types} grasp types")
    if a.size and a.max() >= n_comp:
        raise ValueError(f"assigned: component {a.max()} out of range for {n_comp} components")

    counts = np.zeros((n_comp, n_types), dtype=np.int64)
    np.add.at(counts, (a, y), 1)
    sizes = counts.sum(axis=1)

    majority: list[int | None] = []
    for j in range(n_comp):
        top = int(np.argmax(counts[j])) if sizes[j] else -1
        majority.append(top if sizes[j] and 2 * counts[j, top] > sizes[j] else None)

    largest: dict[int, int] = {}
    for k in range(n_types):
        cands = [j for j in range(n_comp) if majority[j] == k]
        if cands:
            largest[k] = min(cands, key=lambda j: (-counts[j, k], -sizes[j], j))

    comps: list[ComponentMatch] = []
    type_to_component: dict[int, int] = {}
    for j in range(n_comp):
        k = majority[j]
        matched = None
        if sizes[j] == 0:
            status = "empty"
        elif k is None:
            status = "impure"
        elif largest[k] != j:
            status = "split"
        elif kinds[j] != expected[k]:
            status = "wrong_family"
        else:
            status, matched = "tp", k
            type_to_component[k] = j
        purity = float(counts[j].max() / sizes[j]) if sizes[j] else math.nan
        comps.append(
            ComponentMatch(
                component=j,
                kind=kinds[j],
                n_assigned=int(sizes[j]),
                type_counts=[int(c) for c in counts[j]],
                majority_type=k,
                purity=purity,
                status=status,
                matched_type=matched,
                physical_status=status,
            )
        )
    tp = len(type_to_component)
    return MatchResult(
        n_types=n_types,
        n_components=n_comp,
        tp=tp,
        fp=n_comp - tp,
        fn=n_types - tp,
        tpr=tp / n_types,
        prc=tp / n_comp,
        components=comps,
        type_to_component=type_to_component,
    )


def physical_judgement(match: MatchResult, sample_labels, sample_success) -> MatchResult:
    """Add the physical false-positive judgement to ``match`` (in place, also returned).

    Parameters
    ----------
    match : MatchResult
        Result of :func:`match_components` for the same model.
    sample_labels : array_like of int, shape (S,)
        Component each sampled-back posture was drawn from.
    sample_success : array_like of bool, shape (S,)
        Grasp-test outcome of every sampled-back posture.

    Returns
    -------
    MatchResult
        ``match`` with ``sim_n``, ``sim_successes`` and ``physical_status`` of every component and
        ``physical_tp``, ``physical_tpr``, ``physical_prc`` set. A true positive whose postures
        succeed less than half of the time becomes ``"sim_fail"`` (a false positive) and its grasp
        type a false negative.
    """
    lab = _as_labels("sample_labels", sample_labels)
    ok = np.asarray(sample_success)
    if ok.shape != lab.shape:
        raise ValueError(
            f"sample_success: expected shape {lab.shape} like sample_labels, got {ok.shape}"
        )
    ok = ok.astype(bool)
    if lab.size and lab.max() >= match.n_components:
        raise ValueError(
            f"sample_labels: component {lab.max()} out of range for {match.n_components} components"
        )
    n = np.bincount(lab, minlength=match.n_components)
    s = np.bincount(lab, weights=ok, minlength=match.n_components).astype(np.int64)
    phys_tp = 0
    for c in match.components:
        c.sim_n, c.sim_successes = int(n[c.component]), int(s[c.component])
        failing = c.sim_n > 0 and 2 * c.sim_successes < c.sim_n
        c.physical_status = "sim_fail" if (c.status == "tp" and failing) else c.status
        phys_tp += c.physical_status == "tp"
    match.physical_tp = phys_tp
    match.physical_tpr = phys_tp / match.n_types
    match.physical_prc = phys_tp / match.n_components
    return match


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (``(nan, nan)`` when ``n == 0``)."""
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"successes, n: need 0 <= successes <= n, got {successes}, {n}")
    if n == 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def summarize(values) -> dict[str, float]:
    """Mean, sample standard deviation (ddof=1; nan for fewer than two values) and count.

    ``None`` and non-finite values are left out.
    """
    arr = np.asarray([np.nan if v is None else v for v in values], dtype=float)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return {"mean": math.nan, "std": math.nan, "n": 0}
    std = float(np.std(arr, ddof=1)) if arr.size > 1 else math.nan
    return {"mean": float(np.mean(arr)), "std": std, "n": int(arr.size)}


def compare_algorithms(a, b) -> dict[str, float]:
    """Two-sample Student t-test (``scipy.stats.ttest_ind``, equal variances) of ``a`` vs ``b``.

    Returns ``{"statistic", "pvalue", "n_a", "n_b"}``. The p-value is ``nan`` when a group has
    fewer than two values or both groups are constant and equal (no evidence either way); two
    constant, different groups give p = 0.
    """
    xa = np.asarray([np.nan if v is None else v for v in a], dtype=float)
    xb = np.asarray([np.nan if v is None else v for v in b], dtype=float)
    xa, xb = xa[np.isfinite(xa)], xb[np.isfinite(xb)]
    out = {"statistic": math.nan, "pvalue": math.nan, "n_a": int(xa.size), "n_b": int(xb.size)}
    if xa.size < 2 or xb.size < 2:
        return out
    if np.ptp(xa) == 0 and np.ptp(xb) == 0:
        if xa[0] != xb[0]:
            out.update(statistic=math.copysign(math.inf, xa[0] - xb[0]), pvalue=0.0)
        return out
    with warnings.catch_warnings():
        # one constant group makes scipy warn about "catastrophic cancellation" although its
        # zero variance is exact and the pooled-variance test is well defined
        warnings.filterwarnings("ignore", message="Precision loss occurred", category=RuntimeWarning)
        res = stats.ttest_ind(xa, xb)
    out.update(statistic=float(res.statistic), pvalue=float(res.pvalue))
    return out
