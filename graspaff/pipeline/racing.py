"""How often does racing change the selected model?

Racing (``select_model(race=(steps, keep))``, the opt-in shortcut of
:meth:`graspaff.mixture.AffordanceMixture.fit`) lets only the ``keep`` best attempts by training
log-likelihood go on after ``steps`` EM steps. :func:`race_record` selects one run's model of
the experiment (its draw, seeds and parameters: :func:`graspaff.pipeline.seeds.run_draw`) with
and without racing and compares the two; :func:`summary_table` tabulates many such records
(docs/mixture.md).
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from graspaff.pipeline.seeds import run_draw
from graspaff.selection import select_model

if TYPE_CHECKING:
    from graspaff.demonstrations import Demonstrations
    from graspaff.pipeline.config import ExperimentConfig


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
        validation set B, whether the kept model is the same optimum (ICL equal to 1e-9
        relative: the same model, perhaps with its components in another order) and the very
        same parameters, and the CPU time of each selection.
    """
    draw = run_draw(demos, object_name, run, algorithm, config.seed, config.draw)
    sets = draw.sets(demos)
    train_val = [sets[k] for k in ("train", "val_a", "val_b")]
    params = draw.select_params(config.attempts, config.steps, config.zeta)
    record: dict[str, Any] = {"object": object_name, "run": run, "algorithm": algorithm, "race": list(race)}
    models = {}
    for label, r in (("exact", None), ("raced", race)):
        t0 = time.process_time()
        models[label], table = select_model(*train_val, config.components_bound(object_name), race=r, **params)
        record[f"{label}_cpu_s"] = time.process_time() - t0
        record[f"{label}_choice"] = [models[label].n_watson, models[label].n_girdle]
        record[f"{label}_icl_val_b"] = min(row.icl_val_b for row in table)
    a, b = models["exact"], models["raced"]
    record["same_choice"] = record["exact_choice"] == record["raced_choice"]
    record["same_optimum"] = bool(
        record["same_choice"]
        and abs(record["exact_icl_val_b"] - record["raced_icl_val_b"]) <= 1e-9 * abs(record["exact_icl_val_b"])
    )
    record["same_parameters"] = bool(record["same_choice"] and np.allclose(a.means_, b.means_, rtol=1e-6, atol=1e-9))
    return record


def summary_table(records: Iterable[dict[str, Any]]) -> list[str]:
    """Agreement and CPU time per object, algorithm and race setting (a Markdown table)."""
    groups = defaultdict(list)
    for r in records:
        groups[(r["object"], r["algorithm"], tuple(r["race"]))].append(r)
    lines = ["| object | algorithm | race (steps, keep) | runs | same combination | same optimum | "
             "same parameters | raced ICL_B - exact (mean, max) | exact CPU s | raced CPU s | speed-up |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for (obj, alg, race), rs in sorted(groups.items()):
        ex, ra = np.mean([r["exact_cpu_s"] for r in rs]), np.mean([r["raced_cpu_s"] for r in rs])
        worse = [r["raced_icl_val_b"] - r["exact_icl_val_b"] for r in rs]
        n = len(rs)
        lines.append(f"| {obj} | {alg} | {race} | {n} | {sum(r['same_choice'] for r in rs)}/{n} | "
                     f"{sum(r['same_optimum'] for r in rs)}/{n} | {sum(r['same_parameters'] for r in rs)}/{n} | "
                     f"{np.mean(worse):.2f}, {np.max(worse):.2f} | {ex:.1f} | {ra:.1f} | {ex / ra:.2f} |")
    return lines
