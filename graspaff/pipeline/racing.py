"""How often does racing change the selected model?

Racing (``select_model(race=(steps, keep))``, the experiment's ``race`` setting) lets only the
``keep`` best attempts by training log-likelihood go on after ``steps`` EM steps.
:func:`race_record` selects one run's model of the experiment (its draw, seeds and parameters:
:func:`graspaff.pipeline.seeds.run_draw`) with and without racing, timing both, and compares
the two; :func:`replay_record` tells from one exact selection what every schedule of a list
would have chosen; :func:`summary_table` and :func:`replay_table` tabulate many such records
(docs/mixture.md, "Racing").
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from graspaff.mixture import AffordanceMixture, effective_race, race_survivors
from graspaff.pipeline.seeds import run_draw
from graspaff.selection import combination_seed, combinations, select_model

if TYPE_CHECKING:
    from graspaff.demonstrations import Demonstrations
    from graspaff.pipeline.config import ExperimentConfig

#: Two selections keep the same optimum when the chosen models' ICLs on validation set B agree
#: to this, relative: the same model, perhaps with its components in another order (attempts
#: at one optimum agree to ~1e-14; see docs/mixture.md, "Attempt ties").
SAME_OPTIMUM_RTOL = 1e-9


def _agreement(exact: tuple[list[int], float, np.ndarray], other: tuple[list[int], float, np.ndarray]
               ) -> dict[str, Any]:
    """Whether two selections, each ``(choice, ICL on validation set B, means)``, chose the same
    combination and the same optimum, and how far apart the chosen models' means lie.

    ``mean_shift_m`` (m; ``None`` for another combination) is the largest distance between
    the means of matched components, each component matched to one of its kind in the other
    model so that the distances add up to the least (``linear_sum_assignment``): it measures
    another optimum of the same combination (ICL_B beyond :data:`SAME_OPTIMUM_RTOL`) in the
    model's own units.
    """
    (choice_a, icl_a, means_a), (choice_b, icl_b, means_b) = exact, other
    same_choice = choice_a == choice_b
    shift = None
    if same_choice:
        shift, start = 0.0, 0
        for n in choice_a:  # the Watson components, then the girdles: matched within their kind
            if n:
                d = np.linalg.norm(means_a[start:start + n, None] - means_b[None, start:start + n], axis=-1)
                rows, cols = linear_sum_assignment(d)
                shift = max(shift, float(d[rows, cols].max()))
            start += n
    return {"same_choice": same_choice,
            "same_optimum": bool(same_choice and abs(icl_a - icl_b) <= SAME_OPTIMUM_RTOL * abs(icl_a)),
            "mean_shift_m": shift}


def race_record(demos: Demonstrations, object_name: str, run: int, algorithm: str, race: tuple[int, int],
                config: ExperimentConfig) -> dict[str, Any]:
    """One (run, algorithm) of the experiment selected exactly and raced.

    Parameters
    ----------
    demos : graspaff.demonstrations.Demonstrations
        The object's demonstrations as the experiment makes them.
    object_name, run, algorithm
        Which of the experiment's runs.
    race : (int, int)
        ``(steps, keep)`` of the raced selection.
    config : graspaff.pipeline.config.ExperimentConfig
        The experiment (master seed, draw sizes, attempts, steps, ICL penalty, bound).

    Returns
    -------
    dict
        Both selected combinations (``exact_choice``, ``raced_choice``), their best ICL on
        validation set B, whether the kept model is the same optimum (ICL equal to
        :data:`SAME_OPTIMUM_RTOL` relative: the same model, perhaps with its components in
        another order) and the very same parameters, the largest shift of a matched
        component's mean (``mean_shift_m``, :func:`_agreement`), and the CPU time of each
        selection.
    """
    draw = run_draw(demos, object_name, run, algorithm, config.seed, config.draw)
    sets = draw.sets(demos)
    train_val = [sets[k] for k in ("train", "val_a", "val_b")]
    params = draw.select_params(config.attempts, config.steps, config.zeta)
    record: dict[str, Any] = {"object": object_name, "run": run, "algorithm": algorithm, "race": list(race)}
    models, chosen = {}, {}
    for label, r in (("exact", None), ("raced", race)):
        t0 = time.process_time()
        models[label], table = select_model(*train_val, config.components_bound(object_name), race=r, **params)
        record[f"{label}_cpu_s"] = time.process_time() - t0
        record[f"{label}_choice"] = [models[label].n_watson, models[label].n_girdle]
        record[f"{label}_icl_val_b"] = min(row.icl_val_b for row in table)
        chosen[label] = (record[f"{label}_choice"], record[f"{label}_icl_val_b"], models[label].means_)
    a, b = models["exact"], models["raced"]
    record.update(_agreement(chosen["exact"], chosen["raced"]))
    record["same_parameters"] = bool(record["same_choice"] and np.allclose(a.means_, b.means_, rtol=1e-6, atol=1e-9))
    return record


def _largest_mm(records: Iterable[dict[str, Any]]) -> str:
    """The largest ``mean_shift_m`` of ``records`` in mm (``—`` where none has one: records of
    another combination, or written before it was recorded)."""
    shifts = [r["mean_shift_m"] for r in records if r.get("mean_shift_m") is not None]
    return f"{1e3 * max(shifts):.4f}" if shifts else "—"


def summary_table(records: Iterable[dict[str, Any]]) -> list[str]:
    """Agreement and CPU time per object, algorithm and race setting (a Markdown table); where a
    race setting has several, its rows pooled over all of them last (object ``all``)."""
    groups, by_race = defaultdict(list), defaultdict(list)
    for r in records:
        groups[(r["object"], r["algorithm"], tuple(r["race"]))].append(r)
        by_race[tuple(r["race"])].append(r)
    for race, rs in by_race.items():
        if sum(key[2] == race for key in list(groups)) > 1:
            groups[("all", "all", race)] = rs
    lines = ["| object | algorithm | race (steps, keep) | runs | same combination | same optimum | "
             "same parameters | largest mean shift (mm) | exact CPU s | raced CPU s | speed-up |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for (obj, alg, race), rs in sorted(groups.items(), key=lambda kv: (kv[0][0] == "all", kv[0])):
        ex, ra = np.mean([r["exact_cpu_s"] for r in rs]), np.mean([r["raced_cpu_s"] for r in rs])
        n = len(rs)
        lines.append(f"| {obj} | {alg} | {race} | {n} | {sum(r['same_choice'] for r in rs)}/{n} | "
                     f"{sum(r['same_optimum'] for r in rs)}/{n} | {sum(r['same_parameters'] for r in rs)}/{n} | "
                     f"{_largest_mm(rs)} | {ex:.1f} | {ra:.1f} | {ex / ra:.2f} |")
    return lines


class _Traced(AffordanceMixture):
    """An :class:`AffordanceMixture` that keeps the results of every attempt of its last fit
    (``trace_``), so that one exact fit tells what any race schedule would have kept."""

    def _fit_attempts(self, *args, **kwargs):
        self.trace_ = super()._fit_attempts(*args, **kwargs)
        return self.trace_


def _kept(log_likelihood: np.ndarray, steps: int, keep: int) -> np.ndarray:
    """The attempts (seed order) a race ``(steps, keep)`` lets go on, from the exact fit's
    per-attempt log-likelihood histories: those of :meth:`AffordanceMixture.fit`, all of them
    where the race never starts (``keep`` no smaller than the attempts, or ``steps`` no smaller
    than the EM steps)."""
    n, t = log_likelihood.shape
    if effective_race((steps, keep), n, t) is None:
        return np.arange(n)
    return race_survivors(log_likelihood[:, steps - 1], keep)


def replay_record(demos: Demonstrations, object_name: str, run: int, algorithm: str,
                  schedules: Iterable[tuple[int, int]], config: ExperimentConfig) -> dict[str, Any]:
    """One (run, algorithm) of the experiment selected exactly, and what each race schedule
    would have selected, replayed from the exact selection's attempts.

    An attempt's EM does not depend on the others advanced beside it (tested in
    ``tests/graspaff/test_mixture.py``), so a raced fit keeps the exact fit's attempts that
    lead after ``steps`` steps and ends where they end. Replaying every schedule from one
    exact selection costs one selection instead of one per schedule; the CPU time of a
    schedule is measured by :func:`race_record`. The replay breaks ties as the fit and the
    selection do (the first attempt, the first combination).

    Parameters
    ----------
    demos, object_name, run, algorithm, config
        As for :func:`race_record`.
    schedules : iterable of (int, int)
        The ``(steps, keep)`` to replay.

    Returns
    -------
    dict
        ``exact_choice`` and ``exact_icl_val_b``, and under ``schedules`` one entry per
        schedule: ``race``, ``choice``, ``icl_val_b``, ``same_choice``, ``same_optimum`` and
        ``mean_shift_m`` (as :func:`race_record` judges them) and ``em_fraction`` (EM steps
        run over the exact selection's).
    """
    draw = run_draw(demos, object_name, run, algorithm, config.seed, config.draw)
    sets = draw.sets(demos)
    train, val_a, val_b = (sets[k] for k in ("train", "val_a", "val_b"))
    params = draw.select_params(config.attempts, config.steps, config.zeta)
    root = np.random.SeedSequence(params.pop("random_state"))
    schedules = [(int(s), int(k)) for s, k in schedules]
    exact = (config.steps, config.attempts)  # a schedule that never starts: the exact selection
    best: dict[tuple[int, int], tuple[list[int], float, np.ndarray]] = {}
    for nw, ng in combinations(config.components_bound(object_name)):
        model = _Traced(n_watson=nw, n_girdle=ng, random_state=combination_seed(root, nw, ng), **params)
        model.fit(*train, validation=val_a)
        res = model.trace_
        scored: dict[int, tuple[float, np.ndarray]] = {}  # ICL_B and means of each attempt a schedule keeps
        for s in [exact, *schedules]:
            kept = _kept(res.log_likelihood_history, *s)
            k = int(kept[np.argmin(res.val_icl[kept])])
            if k not in scored:
                model._set_fitted(res, k)
                scored[k] = (float(model.icl(*val_b)), model.means_.copy())
            # strictly lower: select_model's argmin keeps the first combination of a tie
            if s not in best or scored[k][0] < best[s][1]:
                best[s] = ([nw, ng], *scored[k])
    record: dict[str, Any] = {"object": object_name, "run": run, "algorithm": algorithm,
                              "exact_choice": best[exact][0], "exact_icl_val_b": best[exact][1], "schedules": []}
    n, t = config.attempts, config.steps
    for s in schedules:
        steps, keep = min(s[0], t), min(s[1], n)
        record["schedules"].append({"race": list(s), "choice": best[s][0], "icl_val_b": best[s][1],
                                    **_agreement(best[exact], best[s]),
                                    "em_fraction": (steps * n + (t - steps) * keep) / (t * n)})
    return record


def replay_table(records: Iterable[dict[str, Any]]) -> list[str]:
    """Agreement of each replayed schedule over many :func:`replay_record` records, pooled over
    objects and algorithms, with its worst object and algorithm (a Markdown table).

    *Largest ICL_B change*: of the selections that kept the combination, the largest relative
    change of the chosen model's ICL on validation set B (beyond :data:`SAME_OPTIMUM_RTOL`:
    another optimum); *largest mean shift*: the same selections' largest shift of a matched
    component's mean.
    """
    pooled: dict[tuple[int, int], list[tuple[dict[str, Any], dict[str, Any]]]] = defaultdict(list)
    for r in records:
        for s in r["schedules"]:
            pooled[tuple(s["race"])].append((r, s))
    lines = ["| race (steps, keep) | EM work | selections | same combination | same optimum | "
             "largest ICL_B change | largest mean shift (mm) | worst object, algorithm (same optimum) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for race, pairs in sorted(pooled.items()):
        n = len(pairs)
        groups: dict[tuple[str, str], list[bool]] = defaultdict(list)
        for r, s in pairs:
            groups[(r["object"], r["algorithm"])].append(s["same_optimum"])
        (obj, alg), same = min(groups.items(), key=lambda kv: (np.mean(kv[1]), kv[0]))
        kept = [(r, s) for r, s in pairs if s["same_choice"]]
        change = max((abs(s["icl_val_b"] - r["exact_icl_val_b"]) / abs(r["exact_icl_val_b"]) for r, s in kept),
                     default=0.0)
        same_choice, same_optimum = (sum(s[key] for _, s in pairs) for key in ("same_choice", "same_optimum"))
        lines.append(f"| {race} | {pairs[0][1]['em_fraction']:.0%} | {n} | {same_choice}/{n} | {same_optimum}/{n} | "
                     f"{change:.1e} | {_largest_mm([s for _, s in kept])} | {obj} {alg} {sum(same)}/{len(same)} |")
    return lines
