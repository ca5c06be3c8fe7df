"""Power analysis behind ``graspaff experiment --samples-back`` (docs/experiments.md).

How many postures sampled back does the experiment need? Three tables answer it
(:func:`power_tables`; ``scripts/power_samples_back.py`` prints them):

1. **Physical judgement of one component** (:func:`graspaff.matching.judge_physically`, "purity"
   rule): a true positive is ``sim_fail`` when the upper end of the Wilson 95 % interval of its
   sampled-back success is below ``0.8 × ceiling`` of its type. For a component that really
   succeeds with probability ``p`` and receives ``n`` postures, the chance it is judged failing
   is the binomial mass of the counts whose Wilson upper end is below the bar (exact, no normal
   approximation: :func:`judged_failing_probability`). The table gives the smallest ``n`` with
   power >= 0.8 against components at ``p = f × ceiling`` over a grid of ceilings, and the
   ``samples_back`` that gives each grasp type that many postures at its own ceiling measured by
   the study (a true positive draws about its type's share of the samples back).
2. **Learned vs fixed over 30 runs** (per-run sampled-back success): its variance per run is
   the between-run variance ``sigma_b^2`` plus the binomial ``p (1 - p) / S`` of ``S`` postures.
   The table gives the smallest difference either t-test (the report's two-sample
   ``ttest_ind``, and a paired test on the shared draws with no correlation credited) detects
   with power 0.8 at alpha 0.05, for p = 0.5 (the largest binomial variance).
3. **What a study measured**: per object and algorithm, the between-run spread ``sigma_b`` of
   the per-run sampled-back success (:func:`between_run_sd`, the spread left after the binomial
   part), the smallest difference the t-test detects at that spread for ``S`` = 200, 250 and
   500, and the learned offset's measured lead over each comparison.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence

import numpy as np
from scipy import optimize, stats

from graspaff.exceptions import InputError
from graspaff.matching import CEILING_FRACTION
from graspaff.pipeline.layout import read_bounds, read_results, type_ceilings
from graspaff.pipeline.records import ResultsRecord
from graspaff.statistics import wilson_interval
from sim.objects import get_object

POWER = 0.8
ALPHA = 0.05
#: Table 1's true success of a failing component, as a fraction of its type's ceiling.
FRACTIONS = (0.4, 0.5, 0.6, 0.7)
#: Table 1's grid of ceilings.
CEILINGS = (1.0, 0.9, 0.8, 0.7, 0.55)
#: Table 1's postures per component for the false alarms, and table 1's samples back for the power.
ALARM_N, SAMPLES_BACK = 80, 500
#: Table 2's between-run spreads and samples back.
SPREADS = (0.0, 0.02, 0.05, 0.10)
DIFFERENCE_SIZES = (50, 100, 200, 300, 500, 1000)
#: Table 3's samples back.
MEASURED_SIZES = (200, 250, 500)
#: Largest postures per component the tables search.
N_MAX = 1000


def type_shares(name: str) -> dict[str, float]:
    """Each grasp type's share of the object's demonstrations (docs/spec.md §5 counts, ``sim.objects``)."""
    counts = {g.name: g.n_samples for g in get_object(name).grasp_types}
    total = sum(counts.values())
    return {t: n / total for t, n in counts.items()}


def study_type_ceilings(bounds: dict[str, dict], study: str | os.PathLike) -> dict[str, dict[str, float]]:
    """Per object, each grasp type's ``auto`` ceiling from the study's bounds (the report's reading).

    Parameters
    ----------
    bounds : dict
        :func:`graspaff.pipeline.layout.read_bounds` of ``study``.
    study : path-like
        The experiment's folder (named in the error).

    Raises
    ------
    InputError
        When the folder holds no bounds split by grasp type (naming ``--study``).
    """
    out = {o: dict(zip(b["grasp_names"], type_ceilings(b))) for o, b in bounds.items()
           if type_ceilings(b) is not None}
    if not out:
        raise InputError("has no bounds/*.json split by grasp type: pass the folder of a finished experiment",
                         field="--study", path=study)
    return out


def between_run_sd(successes: np.ndarray, n: int) -> float:
    """Between-run standard deviation of per-run success fractions of ``n`` postures each.

    A run's fraction varies by the between-run variance plus its binomial variance
    ``p (1 - p) / n``; ``p̂ (1 - p̂) / (n - 1)`` estimates the latter without bias, so the
    method-of-moments estimate is the sample variance less its mean, floored at zero.

    Raises
    ------
    ValueError
        For fewer than 2 runs, an array that is not 1-D, or fewer than 2 postures per run.
    """
    p = np.asarray(successes, dtype=float)
    if p.ndim != 1 or p.size < 2:
        raise ValueError(f"successes: need a 1-D array of at least 2 runs, got shape {p.shape}")
    if n < 2:
        raise ValueError(f"n: need at least 2 postures per run, got {n}")
    binomial = float(np.mean(p * (1.0 - p))) / (n - 1)
    return float(np.sqrt(max(float(np.var(p, ddof=1)) - binomial, 0.0)))


@functools.lru_cache(maxsize=None)
def failing_counts(ceiling: float, n_max: int = N_MAX) -> tuple[int, ...]:
    """For every ``n`` in 0 .. n_max, the largest count of ``n`` whose Wilson upper end is below
    CEILING_FRACTION × ceiling (-1: none).

    The Wilson upper end grows with the count and falls with ``n`` at a fixed count, so the
    failing counts are 0 .. this one, and a count failing at ``n`` fails at ``n + 1``: one walk
    up ``n`` with the library's own :func:`~graspaff.statistics.wilson_interval` (about two of
    its calls per ``n``; it costs ~2 ms each).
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


def judgement_table(ceilings: dict[str, dict[str, float]], study: str | os.PathLike) -> list[str]:
    """Table 1: postures per component to judge a failing one, on a grid and at the study's ceilings.

    ``ceilings`` are :func:`study_type_ceilings` of ``study`` (named in the table).
    """
    lines = [
        f"1. Postures per component for power {POWER} to judge a component at p = f x ceiling failing",
        "   (Wilson 95 % upper end < 0.8 x ceiling); last columns: false alarms at p = ceiling and p = 0.8 x "
        f"ceiling, n = {ALARM_N}",
        "   ceiling | " + " | ".join(f"f={f:.1f}" for f in FRACTIONS) + " | P(fail | p=c) | P(fail | p=0.8c)",
    ]
    for c in CEILINGS:
        row = [smallest_n(f * c, c) for f in FRACTIONS]
        alarm = judged_failing_probability(ALARM_N, c, c)
        edge = judged_failing_probability(ALARM_N, CEILING_FRACTION * c, c)
        lines.append(f"   {c:7.2f} | " + " | ".join(f"{f'>{N_MAX}' if n is None else n:>5}" for n in row)
                     + f" | {alarm:13.2e} | {edge:.3f}")
    lines += [
        "",
        "   samples_back that gives each type that many postures (n / share) at its own measured",
        f"   ceiling ({study}); an object needs its largest row:",
        "   object        type             share ceiling | " + " | ".join(f"f={f:.1f}" for f in FRACTIONS)
        + f" | power at {SAMPLES_BACK} for f=0.5 / 0.6",
    ]
    for o, per_type in ceilings.items():
        shares = type_shares(o)
        for t, c in per_type.items():
            share = shares[t]
            row = [smallest_n(f * c, c) for f in FRACTIONS]
            n_type = int(SAMPLES_BACK * share)
            lines.append(f"   {o:13s} {t:16s} {share:5.3f} {c:7.3f} | "
                         + " | ".join(f"{'-' if n is None else int(np.ceil(n / share)):>5}" for n in row)
                         + f" | {judged_failing_probability(n_type, 0.5 * c, c):.3f} / "
                         f"{judged_failing_probability(n_type, 0.6 * c, c):.3f}")
    return lines


def difference_table(runs: int) -> list[str]:
    """Table 2: the smallest learned - fixed difference in per-run success the t-tests detect."""
    lines = [
        f"2. Smallest learned - fixed difference in per-run success detected with power {POWER} "
        f"(alpha {ALPHA}, {runs} runs, p = 0.5)",
        "   sigma_b | test     | " + " | ".join(f"S={s:>4}" for s in DIFFERENCE_SIZES),
    ]
    for sigma_b in SPREADS:
        for paired in (False, True):
            row = [detectable_difference(np.sqrt(sigma_b**2 + 0.25 / s), runs, paired) for s in DIFFERENCE_SIZES]
            lines.append(f"   {sigma_b:7.2f} | {'paired' if paired else 'ttest_ind':8s} | "
                         + " | ".join(f"{d:6.3f}" for d in row))
    return lines


def measured_spread_table(records: Sequence[ResultsRecord], study: str | os.PathLike) -> list[str]:
    """Table 3: the between-run spread a study measured, and what the t-test resolves at it.

    ``records`` are the study's (:func:`graspaff.pipeline.layout.read_results`); those without
    postures sampled back are left out. ``study`` names the folder in the table.
    """
    cells: dict[tuple[str, str], list[ResultsRecord]] = {}
    for r in records:
        if r.success is not None:
            cells.setdefault((r.object, r.algorithm), []).append(r)
    lines = [
        f"3. Measured in {study}: per-run sampled-back success, its between-run spread sigma_b, the",
        f"   smallest difference ttest_ind detects (power {POWER}, alpha {ALPHA}) at that spread and S postures,",
        "   and the learned offset's lead over each comparison",
        "   object        algorithm  runs   mean     sd  sigma_b | " + " | ".join(f"S={s:>4}" for s in MEASURED_SIZES)
        + " | learned lead",
    ]
    for (o, a), rs in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1] != "learned", kv[0][1])):
        p = np.array([r.success for r in rs])
        n = int(rs[0].trials)
        sigma_b = between_run_sd(p, n)
        mean = float(p.mean())
        row = [detectable_difference(np.sqrt(sigma_b**2 + mean * (1 - mean) / s), len(p), paired=False)
               for s in MEASURED_SIZES]
        learned = cells.get((o, "learned"))
        lead = "" if a == "learned" or learned is None else \
            f"{np.mean([r.success for r in learned]) - mean:+.3f}"
        lines.append(f"   {o:13s} {a:10s} {len(p):4d} {mean:6.3f} {p.std(ddof=1):6.3f} {sigma_b:8.3f} | "
                     + " | ".join(f"{d:6.3f}" for d in row) + f" | {lead}")
    return lines


def power_tables(study: str | os.PathLike, runs: int = 30) -> str:
    """The three tables of a finished experiment's folder ``study``, for ``runs`` runs per cell.

    Raises
    ------
    InputError
        When ``study`` holds no bounds split by grasp type, or a malformed file.
    """
    bounds = read_bounds(study)
    ceilings = study_type_ceilings(bounds, study)
    return "\n".join([*judgement_table(ceilings, study), "", *difference_table(runs), "",
                      *measured_spread_table(read_results(study, bounds), study)]) + "\n"
