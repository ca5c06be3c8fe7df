"""Power analysis behind ``graspaff experiment --samples-back`` (issue 12 §3; docs/experiments.md).

Two questions, each printed as a table:

1. **Physical judgement of one component** (``graspaff.metrics.judge_physically``, "purity"
   rule): a true positive is ``sim_fail`` when the upper end of the Wilson 95 % interval of its
   sampled-back success is below ``0.8 × ceiling`` of its type. For a component that really
   succeeds with probability ``p`` and receives ``n`` postures, the chance it is judged failing
   is the binomial mass of the counts whose Wilson upper end is below the bar (exact, no normal
   approximation). The table gives the smallest ``n`` with power >= 0.8 against components at
   ``p = f × ceiling`` for ceilings the objects measure, and the ``samples_back`` that gives
   the *smallest* type of each object that many postures at the object's measured ceiling (a
   true positive draws about its type's share of the samples back).
2. **Learned vs fixed over 30 runs** (per-run sampled-back success): its variance per run is
   the between-run variance ``sigma_b^2`` plus the binomial ``p (1 - p) / S`` of ``S`` postures.
   The table gives the smallest difference either t-test (the report's two-sample
   ``ttest_ind``, and a paired test on the shared draws with no correlation credited) detects
   with power 0.8 at alpha 0.05, for p = 0.5 (the largest binomial variance).

Run: ``python scripts/power_samples_back.py`` (under a minute on one core, no simulator).
"""

from __future__ import annotations

import argparse
import functools

import numpy as np
from scipy import optimize, stats

from graspaff.metrics import CEILING_FRACTION, wilson_interval
from sim.objects import get_object

POWER = 0.8
ALPHA = 0.05
#: The object's "auto" ceiling measured by the one-run-per-object study of docs/experiments.md.
OBJECT_CEILING = {"hammer": 0.964, "spray_bottle": 0.806, "plate": 0.454, "spoon": 0.544}


def smallest_share(name: str) -> float:
    """Smallest grasp-type share of the object's demonstrations (SPEC §5 counts, ``sim.objects``)."""
    counts = [g.n_samples for g in get_object(name).grasp_types]
    return min(counts) / sum(counts)


@functools.lru_cache(maxsize=None)
def largest_failing_count(n: int, ceiling: float) -> int:
    """Largest count of ``n`` whose Wilson upper end is below CEILING_FRACTION × ceiling (-1: none).

    The Wilson upper end grows with the count, so the failing counts are 0 .. this one: a
    bisection with the library's own :func:`~graspaff.metrics.wilson_interval`.
    """
    bar = CEILING_FRACTION * ceiling
    lo, hi = -1, n  # invariant: count lo fails (or lo == -1), count hi + 1 does not (or hi == n)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if wilson_interval(mid, n)[1] < bar:
            lo = mid
        else:
            hi = mid - 1
    return lo


def judged_failing_probability(n: int, p: float, ceiling: float) -> float:
    """P(Wilson upper end of X/n < CEILING_FRACTION × ceiling) for X ~ Binomial(n, p)."""
    x_max = largest_failing_count(n, ceiling)
    return float(stats.binom.cdf(x_max, n, p)) if x_max >= 0 else 0.0


def smallest_n(p: float, ceiling: float, power: float = POWER, n_max: int = 1000) -> int | None:
    """Smallest postures per component with ``judged_failing_probability >= power`` (None: more than n_max).

    The power is not monotone in ``n`` (the binomial lattice), so this is the smallest ``n``
    from which on every larger ``n`` up to ``n_max`` also reaches it.
    """
    ok = np.array([judged_failing_probability(n, p, ceiling) >= power for n in range(1, n_max + 1)])
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return int(bad[-1] + 2) if bad.size else 1


def detectable_difference(sigma: float, n_runs: int, paired: bool) -> float:
    """Smallest mean difference a two-sided t-test detects with POWER at ALPHA (per-run SD ``sigma``)."""
    df = n_runs - 1 if paired else 2 * n_runs - 2
    se = sigma * np.sqrt(2.0 / n_runs)  # paired with no correlation credited: the same standard error
    t_crit = stats.t.ppf(1 - ALPHA / 2, df)

    def power_gap(delta: float) -> float:
        nc = delta / se
        return stats.nct.sf(t_crit, df, nc) + stats.nct.cdf(-t_crit, df, nc) - POWER

    return float(optimize.brentq(power_gap, 1e-9, 8 * se))  # power at 8 standard errors is 1 - 1e-9


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30, help="runs per object and algorithm")
    args = ap.parse_args(argv)
    if args.runs < 2:
        ap.error(f"--runs: need at least 2 runs for a t-test, got {args.runs}")

    ceilings = (1.0, 0.96, 0.8, 0.54, 0.45)
    fractions = (0.4, 0.5, 0.6, 0.7)
    print(f"1. Postures per component for power {POWER} to judge a component at p = f x ceiling failing")
    print("   (Wilson 95 % upper end < 0.8 x ceiling); last columns: false alarms at p = ceiling and p = 0.8 x ceiling, n = 80")
    print("   ceiling | " + " | ".join(f"f={f:.1f}" for f in fractions) + " | P(fail | p=c) | P(fail | p=0.8c)")
    needed = {}
    for c in ceilings:
        row = [smallest_n(f * c, c) for f in fractions]
        needed[c] = dict(zip(fractions, row))
        alarm = judged_failing_probability(80, c, c)
        edge = judged_failing_probability(80, CEILING_FRACTION * c, c)
        print(f"   {c:7.2f} | " + " | ".join(f"{'>1000' if n is None else n:>5}" for n in row)
              + f" | {alarm:13.2e} | {edge:.3f}")
    print()
    print("   samples_back that gives an object's smallest type that many postures (n / share), at the")
    print("   object's measured ceiling:")
    print("   object        share ceiling | " + " | ".join(f"f={f:.1f}" for f in fractions)
          + " | power at 500 for f=0.5 / 0.6")
    for o, c in OBJECT_CEILING.items():
        share = smallest_share(o)
        row = [smallest_n(f * c, c) for f in fractions]
        n500 = int(500 * share)
        print(f"   {o:13s} {share:5.3f} {c:7.3f} | "
              + " | ".join(f"{'-' if n is None else int(np.ceil(n / share)):>5}" for n in row)
              + f" | {judged_failing_probability(n500, 0.5 * c, c):.3f} / {judged_failing_probability(n500, 0.6 * c, c):.3f}")
    print()
    print(f"2. Smallest learned - fixed difference in per-run success detected with power {POWER} "
          f"(alpha {ALPHA}, {args.runs} runs, p = 0.5)")
    sizes = (50, 100, 200, 300, 500, 1000)
    print("   sigma_b | test     | " + " | ".join(f"S={s:>4}" for s in sizes))
    for sigma_b in (0.0, 0.02, 0.05, 0.10):
        for paired in (False, True):
            row = [detectable_difference(np.sqrt(sigma_b**2 + 0.25 / s), args.runs, paired) for s in sizes]
            print(f"   {sigma_b:7.2f} | {'paired' if paired else 'ttest_ind':8s} | "
                  + " | ".join(f"{d:6.3f}" for d in row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
