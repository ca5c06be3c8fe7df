"""Power analysis behind ``graspaff experiment --samples-back`` (issue 12 §3; docs/experiments.md).

Three tables:

1. **Physical judgement of one component** (``graspaff.metrics.judge_physically``, "purity"
   rule): a true positive is ``sim_fail`` when the upper end of the Wilson 95 % interval of its
   sampled-back success is below ``0.8 × ceiling`` of its type. For a component that really
   succeeds with probability ``p`` and receives ``n`` postures, the chance it is judged failing
   is the binomial mass of the counts whose Wilson upper end is below the bar (exact, no normal
   approximation). The table gives the smallest ``n`` with power >= 0.8 against components at
   ``p = f × ceiling`` over a grid of ceilings, and the ``samples_back`` that gives each grasp
   type that many postures at its own ceiling measured by the study (a true positive draws
   about its type's share of the samples back).
2. **Learned vs fixed over 30 runs** (per-run sampled-back success): its variance per run is
   the between-run variance ``sigma_b^2`` plus the binomial ``p (1 - p) / S`` of ``S`` postures.
   The table gives the smallest difference either t-test (the report's two-sample
   ``ttest_ind``, and a paired test on the shared draws with no correlation credited) detects
   with power 0.8 at alpha 0.05, for p = 0.5 (the largest binomial variance).
3. **What the full study measured** (``--study``, default the published
   ``docs/results/full-study``): per object and algorithm, the between-run spread
   ``sigma_b`` of the per-run sampled-back success (:func:`between_run_sd`, the spread left
   after the binomial part), the smallest difference the t-test detects at that spread for
   ``S`` = 200, 250 and 500, and the learned offset's measured lead over each baseline.

Run: ``python scripts/power_samples_back.py [--study DIR]`` (45 s on one core, no simulator).
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import numpy as np
from scipy import optimize, stats

from graspaff.exceptions import InputError
from graspaff.metrics import CEILING_FRACTION, wilson_interval
from graspaff.pipeline.report import read_baselines, type_ceilings
from graspaff.results import read_jsonl
from sim.objects import get_object

POWER = 0.8
ALPHA = 0.05
FRACTIONS = (0.4, 0.5, 0.6, 0.7)
DEFAULT_STUDY = Path(__file__).resolve().parents[1] / "docs" / "results" / "full-study"


def type_shares(name: str) -> dict[str, float]:
    """Each grasp type's share of the object's demonstrations (SPEC §5 counts, ``sim.objects``)."""
    counts = {g.name: g.n_samples for g in get_object(name).grasp_types}
    total = sum(counts.values())
    return {t: n / total for t, n in counts.items()}


def study_type_ceilings(study: Path) -> dict[str, dict[str, float]]:
    """Per object, each grasp type's ``auto`` ceiling from the study's baselines (the report's reading)."""
    out = {o: dict(zip(b["grasp_names"], type_ceilings(b))) for o, b in read_baselines(study).items()
           if type_ceilings(b) is not None}
    if not out:
        raise InputError("has no baselines/*.json split by grasp type: pass the folder of a finished experiment",
                         field="--study", path=study)
    return out


def between_run_sd(successes: np.ndarray, n: int) -> float:
    """Between-run standard deviation of per-run success fractions of ``n`` postures each.

    A run's fraction varies by the between-run variance plus its binomial variance
    ``p (1 - p) / n``; ``p̂ (1 - p̂) / (n - 1)`` estimates the latter without bias, so the
    method-of-moments estimate is the sample variance less its mean, floored at zero.
    """
    p = np.asarray(successes, dtype=float)
    if p.ndim != 1 or p.size < 2:
        raise ValueError(f"successes: need a 1-D array of at least 2 runs, got shape {p.shape}")
    if n < 2:
        raise ValueError(f"n: need at least 2 postures per run, got {n}")
    binomial = float(np.mean(p * (1.0 - p))) / (n - 1)
    return float(np.sqrt(max(float(np.var(p, ddof=1)) - binomial, 0.0)))


N_MAX = 1000


@functools.lru_cache(maxsize=None)
def failing_counts(ceiling: float, n_max: int = N_MAX) -> tuple[int, ...]:
    """For every ``n`` in 0 .. n_max, the largest count of ``n`` whose Wilson upper end is below
    CEILING_FRACTION × ceiling (-1: none).

    The Wilson upper end grows with the count and falls with ``n`` at a fixed count, so the
    failing counts are 0 .. this one, and a count failing at ``n`` fails at ``n + 1``: one walk
    up ``n`` with the library's own :func:`~graspaff.metrics.wilson_interval` (about two of its
    calls per ``n``; it costs ~2 ms each).
    """
    bar = CEILING_FRACTION * ceiling
    out, x = [-1], -1
    for n in range(1, n_max + 1):
        while x + 1 <= n and wilson_interval(x + 1, n)[1] < bar:
            x += 1
        out.append(x)
    return tuple(out)


def largest_failing_count(n: int, ceiling: float) -> int:
    """Largest count of ``n`` whose Wilson upper end is below CEILING_FRACTION × ceiling (-1: none)."""
    return failing_counts(ceiling, max(n, N_MAX))[n]


def judged_failing_probability(n: int, p: float, ceiling: float) -> float:
    """P(Wilson upper end of X/n < CEILING_FRACTION × ceiling) for X ~ Binomial(n, p)."""
    x_max = largest_failing_count(n, ceiling)
    return float(stats.binom.cdf(x_max, n, p)) if x_max >= 0 else 0.0


def smallest_n(p: float, ceiling: float, power: float = POWER, n_max: int = N_MAX) -> int | None:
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
    ap.add_argument("--study", type=Path, default=DEFAULT_STUDY,
                    help="results folder of a finished experiment (baselines/, results.jsonl)")
    args = ap.parse_args(argv)
    if args.runs < 2:
        ap.error(f"--runs: need at least 2 runs for a t-test, got {args.runs}")
    ceilings = study_type_ceilings(args.study)

    print(f"1. Postures per component for power {POWER} to judge a component at p = f x ceiling failing")
    print("   (Wilson 95 % upper end < 0.8 x ceiling); last columns: false alarms at p = ceiling and p = 0.8 x ceiling, n = 80")
    print("   ceiling | " + " | ".join(f"f={f:.1f}" for f in FRACTIONS) + " | P(fail | p=c) | P(fail | p=0.8c)")
    for c in (1.0, 0.9, 0.8, 0.7, 0.55):
        row = [smallest_n(f * c, c) for f in FRACTIONS]
        alarm = judged_failing_probability(80, c, c)
        edge = judged_failing_probability(80, CEILING_FRACTION * c, c)
        print(f"   {c:7.2f} | " + " | ".join(f"{f'>{N_MAX}' if n is None else n:>5}" for n in row)
              + f" | {alarm:13.2e} | {edge:.3f}")
    print()
    print("   samples_back that gives each type that many postures (n / share) at its own measured")
    print(f"   ceiling ({args.study}); an object needs its largest row:")
    print("   object        type             share ceiling | " + " | ".join(f"f={f:.1f}" for f in FRACTIONS)
          + " | power at 500 for f=0.5 / 0.6")
    for o, per_type in ceilings.items():
        shares = type_shares(o)
        for t, c in per_type.items():
            share = shares[t]
            row = [smallest_n(f * c, c) for f in FRACTIONS]
            n500 = int(500 * share)
            print(f"   {o:13s} {t:16s} {share:5.3f} {c:7.3f} | "
                  + " | ".join(f"{'-' if n is None else int(np.ceil(n / share)):>5}" for n in row)
                  + f" | {judged_failing_probability(n500, 0.5 * c, c):.3f} / "
                  f"{judged_failing_probability(n500, 0.6 * c, c):.3f}")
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
    print()
    print_measured_spread(args.study)
    return 0


def print_measured_spread(study: Path) -> None:
    """Table 3: the between-run spread the study measured, and what the t-test resolves at it."""
    records = [r for r in read_jsonl(study / "results.jsonl") if r.get("sim_success") is not None]
    cells: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        cells.setdefault((r["object"], r["algorithm"]), []).append(r)
    sizes = (200, 250, 500)
    print(f"3. Measured in {study}: per-run sampled-back success, its between-run spread sigma_b, the")
    print(f"   smallest difference ttest_ind detects (power {POWER}, alpha {ALPHA}) at that spread and S postures,")
    print("   and the learned offset's lead over the baseline")
    print("   object        algorithm  runs   mean     sd  sigma_b | " + " | ".join(f"S={s:>4}" for s in sizes)
          + " | learned lead")
    for (o, a), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1] != "learned", kv[0][1])):
        p = np.array([r["sim_success"] for r in rs])
        n = int(rs[0]["sim_n"])
        sigma_b = between_run_sd(p, n)
        mean = float(p.mean())
        row = [detectable_difference(np.sqrt(sigma_b**2 + mean * (1 - mean) / s), len(p), paired=False)
               for s in sizes]
        learned = cells.get((o, "learned"))
        lead = "" if a == "learned" or learned is None else \
            f"{np.mean([r['sim_success'] for r in learned]) - mean:+.3f}"
        print(f"   {o:13s} {a:10s} {len(p):4d} {mean:6.3f} {p.std(ddof=1):6.3f} {sigma_b:8.3f} | "
              + " | ".join(f"{d:6.3f}" for d in row) + f" | {lead}")


if __name__ == "__main__":
    raise SystemExit(main())
