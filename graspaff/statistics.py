"""Statistics of the grasp test and the experiments: binomial intervals, summaries, t-tests.

Pure numpy/scipy; ``None`` and non-finite values (a measure a run could not compute) are left
out of every summary and test.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable

import numpy as np
from scipy import special, stats


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (``(nan, nan)`` when ``n == 0``)."""
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"successes, n: need 0 <= successes <= n, got {successes}, {n}")
    if n == 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def wilson_bounds(successes: np.ndarray, n: np.ndarray, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of ``successes / n`` elementwise: (lower, upper), nan where n == 0.

    :func:`wilson_interval` on arrays: the operations of :func:`scipy.stats.binomtest`'s
    ``proportion_ci(method="wilson")`` (which :func:`wilson_interval` calls) in the same order, so
    the values are :func:`wilson_interval`'s to the last bit and a judgement made with them is the
    library's (for studies that judge many counts at once: :mod:`graspaff.pipeline.samples_back`).
    """
    z = float(special.ndtri(0.5 + 0.5 * confidence))  # as binomtest computes it
    k = np.asarray(successes, dtype=float)
    n = np.asarray(n, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        denom = 2 * (n + z**2)
        center = (2 * n * p + z**2) / denom
        delta = z / denom * np.sqrt(4 * n * p * (1 - p) + z**2)
        lo = np.where(k == 0, 0.0, center - delta)
        hi = np.where(k == n, 1.0, center + delta)
    empty = n <= 0
    return np.where(empty, np.nan, lo), np.where(empty, np.nan, hi)


def summarize(values: Iterable[float | None]) -> dict[str, float]:
    """Mean, sample standard deviation (ddof=1; nan for fewer than two values) and count.

    ``None`` and non-finite values are left out.
    """
    arr = np.asarray([np.nan if v is None else v for v in values], dtype=float)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return {"mean": math.nan, "std": math.nan, "n": 0}
    std = float(np.std(arr, ddof=1)) if arr.size > 1 else math.nan
    return {"mean": float(np.mean(arr)), "std": std, "n": int(arr.size)}


def compare_algorithms(a: Iterable[float | None], b: Iterable[float | None]) -> dict[str, float]:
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
