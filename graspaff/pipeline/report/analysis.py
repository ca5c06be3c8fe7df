"""The report's numbers: per object and algorithm, summaries over runs, t-tests, pooled success.

Every function takes the folder's results records (:class:`~graspaff.pipeline.records.ResultsRecord`,
judged) and returns numbers; :mod:`~graspaff.pipeline.report.sections` formats them.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from typing import Any, Iterable

import numpy as np

from graspaff.algorithms import ALGORITHMS, COMPARISONS
from graspaff.pipeline.records import ResultsRecord
from graspaff.statistics import compare_algorithms, summarize, wilson_interval

#: (record field, label, format) of the learning measures.
MEASURES = (
    ("tpr", "TPR", ".3f"),
    ("prc", "PRC", ".3f"),
    ("ari", "ARI", ".3f"),
    ("test_cll", "test CLL", ".1f"),
    ("physical_tpr", "TPR (physical)", ".3f"),
    ("physical_prc", "PRC (physical)", ".3f"),
    ("success", "sim success", ".3f"),
    ("n_components", "components", ".2f"),
)


def ordered_objects(records: Iterable[ResultsRecord]) -> list[str]:
    """Objects in first-seen order."""
    return list(dict.fromkeys(r.object for r in records))


def algorithms_in(records: Iterable[ResultsRecord]) -> list[str]:
    """The algorithms of ``records``, in :data:`graspaff.algorithms.ALGORITHMS` order."""
    present = {r.algorithm for r in records}
    return [a for a in ALGORITHMS if a in present]


def of(records: Iterable[ResultsRecord], obj: str, alg: str) -> list[ResultsRecord]:
    """The records of one object and algorithm, in the order given."""
    return [r for r in records if r.object == obj and r.algorithm == alg]


def comparisons_of(measure: dict) -> list[str]:
    """The algorithms ``learned`` was t-tested against in one :func:`aggregate` entry."""
    return list(measure["ttest"])


def aggregate(records: list[ResultsRecord]) -> dict[str, dict[str, Any]]:
    """Per object and measure: summary of every algorithm and the t-tests of ``learned``
    against each comparison algorithm present.

    Returns ``{object: {field: {algorithm: summary, ..., "ttest": {comparison: {...}}}}}``.
    """
    algs = algorithms_in(records)
    by = defaultdict(list)
    for r in records:
        by[(r.object, r.algorithm)].append(r)
    out: dict[str, dict[str, Any]] = {}
    for obj in ordered_objects(records):
        out[obj] = {}
        for field, _, _ in MEASURES:
            vals = {a: [getattr(r, field) for r in by[(obj, a)]] for a in algs}
            tests = {b: compare_algorithms(vals["learned"], vals[b])
                     for b in COMPARISONS if b in algs and "learned" in algs}
            out[obj][field] = {**{a: summarize(vals[a]) for a in algs}, "ttest": tests}
    return out


def representative(records: list[ResultsRecord], obj: str, alg: str) -> ResultsRecord | None:
    """The run of ``(obj, alg)`` whose test CLL is closest to the median (lowest run on ties)."""
    rs = [r for r in sorted(of(records, obj, alg), key=lambda r: r.run) if r.test_cll is not None]
    if not rs:
        return None
    med = float(np.median([r.test_cll for r in rs]))
    return min(rs, key=lambda r: (abs(r.test_cll - med), r.run))


def pooled_success(records: list[ResultsRecord]) -> dict[str, Any]:
    """Sampled-back success pooled over runs (their counts summed), with its Wilson interval."""
    n = sum(r.trials for r in records)
    k = sum(r.successes for r in records)
    return {"trials": n, "successes": k, "success": k / n if n else None, "ci": wilson_interval(k, n)}


def type_success(records: list[ResultsRecord], type_index: int) -> dict[str, int]:
    """The true positives of one grasp type in ``records``, their sampled-back postures pooled:
    ``runs`` (records with a true positive for the type), ``trials``, ``successes`` and
    ``failed`` (true positives the physical judgement failed)."""
    tps = [c for r in records for c in r.match.components if c.status == "tp" and c.matched_type == type_index]
    return {"runs": len(tps), "trials": sum(c.trials for c in tps), "successes": sum(c.successes for c in tps),
            "failed": sum(c.physical_status == "sim_fail" for c in tps)}


def offset_errors(records: list[ResultsRecord], obj: str, alg: str, type_index: int) -> tuple[list[float], int]:
    """One grasp type's offset error (m) in each run of ``(obj, alg)`` that has one, and the
    number of runs."""
    rs = [r for r in of(records, obj, alg) if r.offset_error is not None]
    return [r.offset_error[type_index] for r in rs if r.offset_error[type_index] is not None], len(rs)


def chosen_combinations(records: list[ResultsRecord], obj: str, alg: str) -> Counter:
    """How often each ``(n_watson, n_girdle)`` was selected for ``(obj, alg)``."""
    return Counter((r.n_watson, r.n_girdle) for r in of(records, obj, alg))


def failure_reasons(records: list[ResultsRecord], obj: str, alg: str) -> Counter:
    """Counts of the failed sampled-back postures' reasons of ``(obj, alg)``, summed over runs."""
    total: Counter = Counter()
    for r in of(records, obj, alg):
        total.update(r.failure_reasons)
    return total


def physics_bars(records: list[ResultsRecord], bounds: dict[str, dict], objs: list[str],
                 algs: list[str]) -> dict[str, dict[str, dict]]:
    """Per object, the bars of :func:`~graspaff.pipeline.report.figures.plot_physics`: each
    algorithm's pooled success, and the ceiling (auto) and floor where the object has bounds."""
    bars: dict[str, dict[str, dict]] = {}
    for o in objs:
        bars[o] = {f"{a} offset": pooled_success(of(records, o, a)) for a in algs}
        if o in bounds:
            bars[o]["ceiling (auto)"] = bounds[o]["ceiling_auto"]
            bars[o]["floor (random)"] = bounds[o]["floor"]
    return bars
