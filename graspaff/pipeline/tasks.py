"""The tasks of an experiment, run in the executor's workers: demonstrations, bounds, runs.

Each task is a dictionary that carries its seeds (and says which task it is: ``"task"`` is
``"run"`` or ``"bounds"``); each returns what the runner stores. A run task gets its object's
per-type ceilings from the runner, which computes the object's bounds first, so the run task
makes the physical judgement itself and builds its results record complete
(:class:`~graspaff.pipeline.records.ResultsRecord`).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from graspaff.algorithms import offset_errors, type_offsets
from graspaff.exceptions import InputError
from graspaff.files import atomic_write_json, to_jsonable
from graspaff.matching import count_sampled_back, judge_physically, judgement_bars, match_components
from graspaff.pipeline.defaults import SEQUENTIAL_CONFIDENCE
from graspaff.pipeline.layout import model_relpath
from graspaff.pipeline.progress import Progress
from graspaff.pipeline.records import ResultsRecord
from graspaff.pipeline.registry import load_demonstrations
from graspaff.pipeline.samples_back import sequential_decision
from graspaff.pipeline.seeds import run_draw, stage_seed
from graspaff.provenance import library_versions


def _fields(s: dict[str, Any]) -> dict[str, Any]:
    """The results-file form of a ``GraspResults.summary()``."""
    n = s["trials"]
    return {"trials": n, "successes": s["successes"], "success": s["success"] if n else None,
            "ci": (s["wilson_low"], s["wilson_high"]), "contact_classes": s["contact_classes"]}


def _sim_summary(res, labels: np.ndarray | None = None, n_groups: int = 0) -> dict[str, Any]:
    """Success, Wilson interval, failure reasons (and per group) of a ``sim.GraspResults``."""
    s = res.summary()
    out: dict[str, Any] = {
        **_fields(s),
        "reasons": {r: c for r, c in s["reasons"].items() if r != "ok" and c},
    }
    if labels is not None:
        out["per_group"] = [
            {"component": j, **_fields(res.summary(mask=labels == j))} for j in range(n_groups)
        ]
    return out


def demonstrations_task(task: dict) -> str:
    """The teacher's demonstrations of one object, saved where the task says; returns the path."""
    from sim.teacher import demonstrate

    demos = demonstrate(task["object"], task["n_per_type"], seed=task["seed"])
    return str(demos.save(task["path"]))


def _evaluate(object_name: str, p: np.ndarray, q: np.ndarray, synergy, seed: int, n_threads: int = 1,
              grasp_protocol: str = "default", hand: str = "human"):
    from sim.grasp_test import evaluate_postures

    return evaluate_postures(object_name, p, q, synergy=synergy, seed=seed, n_threads=n_threads,
                             grasp_protocol=grasp_protocol, hand=hand)


#: Postures simulated per call of the grasp test in :func:`sample_back`: bounds the memory of
#: a long evaluation (the grasp test holds a full physics state per posture it is given) and
#: spaces its progress lines about a minute apart on two cores (~0.25 s per posture).
SIM_CHUNK = 256


def sample_back(model, object_name: str, n: int, sample_seed: int, sim_seed: int, *,
                synergy: str = "auto", n_threads: int | None = 1, chunk: int = SIM_CHUNK,
                progress: bool = False, grasp_protocol: str = "default",
                hand: str = "human", sequential: tuple[int, int] | None = None,
                bars: np.ndarray | None = None) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """Sample ``n`` postures from ``model`` and run the physical grasp test on them, or on as many
    as the judgement needs.

    The postures are drawn at once (7 doubles each) and simulated ``chunk`` at a time; the
    outcome of a posture does not depend on which others share its call, so the numbers are
    those of one call with all of them. With ``progress`` every chunk reports a line on stderr.
    ``grasp_protocol`` names the grasp test's protocol (``sim.grasp_protocol.PROTOCOLS``);
    ``hand`` the hand that grasps (a built-in hand's name or a hand folder / ``hand.json`` path,
    ``sim.hand_contract.get_hand``; docs/hands.md), default the human-like hand.

    With ``sequential = (first, batch)`` only the first ``first`` of the ``n`` postures are
    simulated at once; their fraction is the model's success (a simple random sample of its
    postures, unbiased). Then every component whose ``bars`` entry is a number (a judged true
    positive: :func:`graspaff.matching.judgement_bars`) and whose judgement
    (:func:`graspaff.pipeline.samples_back.sequential_decision` at
    :data:`~graspaff.pipeline.defaults.SEQUENTIAL_CONFIDENCE`) is still open gets its next
    ``batch`` postures of the ``n``, until it is decided or has all of its own: there the
    judgement is that of all ``n`` (docs/experiments.md, "The sequential judgement").

    Returns
    -------
    summary : dict
        ``trials``, ``successes``, ``success``, Wilson ``ci``, ``contact_classes`` (how the
        successes closed: pinch / wrap / other), failure ``reasons`` (of the postures of the
        success) and ``per_group`` (per component, over every posture simulated: ``trials``,
        ``successes``, ``success``, ``ci``, ``contact_classes``); with ``sequential`` also
        ``simulated``, the postures run.
    labels : ndarray of int
        Component of each simulated posture.
    success : ndarray of bool
        Outcome of each simulated posture.
    """
    from sim.results import GraspResults

    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InputError(f"must be an integer >= 1, got {chunk!r}", field="chunk")
    p, q, labels = model.sample(int(n), random_state=sample_seed)
    labels = np.asarray(labels, dtype=np.int64)
    n_groups = len(model.kinds_)

    def simulate(rows: np.ndarray, what: str):
        starts = range(0, rows.size, int(chunk))
        bar = Progress(len(starts), f"{object_name} grasp test{what}", enabled=progress)
        parts = []
        for start in starts:
            part = rows[start : start + int(chunk)]
            parts.append(_evaluate(object_name, p[part], q[part], synergy, sim_seed, n_threads, grasp_protocol, hand))
            bar.advance(f"postures {start + part.size}/{rows.size}")
        return GraspResults.concatenate(parts)

    if sequential is None:
        res = simulate(np.arange(int(n)), "")
        return _sim_summary(res, labels, n_groups), labels, np.asarray(res.success, dtype=bool)
    first, batch = (int(v) for v in sequential)
    bars = np.full(n_groups, np.nan) if bars is None else np.asarray(bars, dtype=float)
    if bars.shape != (n_groups,):
        raise InputError(f"need one bar per component ({n_groups}), got shape {bars.shape}", field="bars")
    ran = np.arange(min(first, int(n)))
    results = [simulate(ran, "")]
    cap = np.bincount(labels, minlength=n_groups)
    while True:
        ok = np.concatenate([r.success for r in results]).astype(bool)
        k = np.bincount(labels[ran], weights=ok, minlength=n_groups).astype(np.int64)
        open_ = ~np.isnan(bars) & (sequential_decision(k, np.bincount(labels[ran], minlength=n_groups), bars, cap,
                                                       SEQUENTIAL_CONFIDENCE) == 0)  # fmt: skip
        if not open_.any():
            break
        left = np.setdiff1d(np.arange(int(n)), ran)
        more = np.sort(np.concatenate([left[labels[left] == j][:batch] for j in np.flatnonzero(open_)]))
        results.append(simulate(more, f" (sequential, {int(open_.sum())} components open)"))
        ran = np.concatenate([ran, more])
    every = GraspResults.concatenate(results)
    summary = {**_sim_summary(results[0]), "per_group": _sim_summary(every, labels[ran], n_groups)["per_group"],
               "simulated": int(ran.size)}
    return summary, labels[ran], np.asarray(every.success, dtype=bool)


def bounds_task(task: dict) -> dict:
    """Ceiling (teacher postures, "auto" and own synergy) and floor (random postures) of one object,
    with the grasp types the test cannot judge (``not_judgeable``: type -> why,
    ``sim.objects.GraspType.not_judgeable``), so that the judgement and the report read it from
    the file."""
    from sim.grasp_test import as_auto
    from sim.objects import get_object

    name, n, seed, grasp_protocol = task["object"], task["samples"], task["seed"], task["grasp_protocol"]
    t0 = time.perf_counter()
    demos = load_demonstrations(task["demos"])
    idx = np.random.default_rng(stage_seed(seed, name, "ceiling")).choice(
        demos.labels.shape[0], size=min(n, demos.labels.shape[0]), replace=False
    )
    p, q, lab = demos.obj_p_hand[idx], demos.obj_q_hand[idx], demos.labels[idx]
    k = len(demos.grasp_names)
    sim_seed = stage_seed(seed, name, "ceiling", 1)
    own_synergies = np.asarray(demos.synergies)[lab]
    own_res = _evaluate(name, p, q, own_synergies, sim_seed, grasp_protocol=grasp_protocol)
    # only the postures "auto" closes with another synergy are simulated again
    auto = _sim_summary(as_auto(own_res, p, q, n_threads=1), lab, k)
    own = _sim_summary(own_res, lab, k)
    from sim.floor import sample_postures

    fp, fq = sample_postures(name, n, np.random.default_rng(stage_seed(seed, name, "floor")))
    floor = _sim_summary(_evaluate(name, fp, fq, "auto", stage_seed(seed, name, "floor", 1),
                                   grasp_protocol=grasp_protocol))
    out = {
        "object": name,
        "samples": n,
        "seed": seed,
        "grasp_protocol": grasp_protocol,
        "grasp_names": list(demos.grasp_names),
        "not_judgeable": get_object(name).not_judgeable,
        "ceiling_auto": auto,
        "ceiling_own": own,
        "floor": floor,
        "seconds": time.perf_counter() - t0,
        "code_version": task["code_version"],
        "versions": library_versions(),
        "source": task["source"],
    }
    atomic_write_json(task["path"], out)
    return out


def run_task(task: dict) -> ResultsRecord:
    """One (object, run, algorithm): select, save, score, sample back, simulate, judge.

    ``task["type_ceilings"]`` is the object's ceiling per grasp type (``None`` without
    sampled-back physics): the physical judgement of the sampled-back postures is made against
    it here, once, and the record carries it.
    """
    from graspaff.selection import select_model

    name, run, alg, seed = task["object"], task["run"], task["algorithm"], task["seed"]
    cfg = task["config"]
    t0 = time.perf_counter()
    demos = load_demonstrations(task["demos"])
    draw = run_draw(demos, name, run, alg, seed, cfg["draw"])
    idx, offset = draw.indices, draw.offset
    sets = draw.sets(demos)
    train_labels = demos.labels[idx["train"]]
    # the configuration's race is in its fingerprint only where there is one (an exact
    # selection's fingerprint is that of the folders made before racing)
    race = tuple(cfg["race"]) if cfg.get("race") is not None else None
    model, table = select_model(
        sets["train"], sets["val_a"], sets["val_b"], task["max_components"], race=race,
        **draw.select_params(cfg["attempts"], cfg["steps"], cfg["zeta"]),
    )
    t_select = time.perf_counter() - t0
    out_dir = Path(task["out_dir"])
    rel = model_relpath(name, run, alg)
    (out_dir / rel).parent.mkdir(parents=True, exist_ok=True)
    model.save(out_dir / rel, object_name=name)

    p_test, q_test = sets["test"]
    y_test = demos.labels[idx["test"]]
    kinds = [str(k) for k in model.kinds_]
    match = match_components(y_test, model.predict(p_test, q_test), kinds, demos.kinds,
                             rule=cfg["matching"])
    test_cll = float(model.cll(p_test, q_test))

    fields: dict[str, Any] = {
        "object": name,
        "run": run,
        "algorithm": alg,
        "seed": seed,
        "stage_seeds": {"draw": draw.seeds["draw"], "select": draw.seeds["select"]},
        "code_version": task["code_version"],
        "versions": library_versions(),
        "params": {**cfg, "max_components": task["max_components"], "n_demonstrations": int(demos.labels.shape[0])},
        "model_path": rel,
        "n_components": len(kinds),
        "n_watson": kinds.count("watson"),
        "n_girdle": kinds.count("girdle"),
        "kinds": kinds,
        "weights": np.asarray(model.weights_, dtype=float),
        "n_parameters": int(model.n_parameters()),
        "grasp_names": list(demos.grasp_names),
        "tpr": match.tpr,
        "prc": match.prc,
        "ari": match.ari,
        "test_cll": test_cll,
        "test_cll_per_sample": test_cll / len(y_test),
        "test_icl": float(model.icl(p_test, q_test)),
        "selection_table": [row.to_dict() for row in table],
        "fixed_offset": offset,
        "offsets": np.asarray(model.offsets_, dtype=float),
        "offset_error": offset_errors(alg, model.offsets_, match.type_to_component,
                                      type_offsets(demos.hand_s_true[idx["train"]], train_labels, len(demos.grasp_names)),
                                      sets["train"][1], train_labels),
    }
    t1 = time.perf_counter()
    if cfg["samples_back"] > 0:
        sample_seed, sim_seed = draw.seeds["sample"], draw.seeds["sim"]
        sequential, bars = cfg.get("sequential"), None
        if sequential is not None and match.rule == "purity" and task["type_ceilings"] is not None:
            bars = judgement_bars(match, task["type_ceilings"])
        elif sequential is not None:
            sequential = None  # the judgement has no bar to stop at: the fixed design
        summary, slab, success = sample_back(model, name, cfg["samples_back"], sample_seed, sim_seed,
                                             grasp_protocol=cfg["grasp_protocol"], sequential=sequential,
                                             bars=bars)
        judge_physically(count_sampled_back(match, slab, success), task["type_ceilings"])
        fields["stage_seeds"].update(sample=sample_seed, sim=sim_seed)
        fields.update(trials=summary["trials"], successes=summary["successes"], success=summary["success"],
                      success_ci=summary["ci"], failure_reasons=summary["reasons"],
                      per_component=summary["per_group"])
    else:
        fields.update(trials=0, successes=0, success=None, success_ci=None, failure_reasons={}, per_component=[])
    t_end = time.perf_counter()
    fields["timing"] = {"select_s": t_select, "score_s": t1 - t0 - t_select, "sim_s": t_end - t1,
                        "total_s": t_end - t0}
    return ResultsRecord(**to_jsonable(fields), physical_tpr=match.physical_tpr, physical_prc=match.physical_prc,
                         match=match)


def dispatch(task: dict) -> ResultsRecord | dict:
    """Run a ``"run"`` or ``"bounds"`` task (the runner sends both through one pool)."""
    return run_task(task) if task["task"] == "run" else bounds_task(task)
