"""The runner of the experiment end to end (docs/spec.md §4), plus sampled-back grasp success in physics.

Per object and run: a draw without replacement of train / validation A / validation B / test
(1000/250/250/250), model selection for each offset algorithm (``graspaff.algorithms``) on that
same draw, the chosen model saved as JSON, TPR / PRC / test CLL by the matching rule of
:mod:`graspaff.matching`, then postures sampled from the model and run through the physical grasp
test with the generic "auto" closing strategy, and their physical judgement. Per object, once,
its bounds: the teacher's own success (ceiling; closed with "auto", and with the teacher's own
synergy beside it) and the success of random postures (floor).

Order of the work: the demonstrations, then the bounds still missing, then the runs. A run
task is handed its object's per-type ceilings, so that the physical judgement is made once,
by the run task, and every results line carries it (``physical_tpr``, ``physical_prc``). The
runs of objects whose bounds are already there (in the folder or the bounds cache) share the
pool with the bounds still to compute; the others start once those are done. What this
costs: workers left idle while the last bounds tasks finish, at most the length of one bounds
task (3 × ``samples_back`` postures; 3–7 min at 500) on each idle worker, once per experiment
and only for objects whose bounds are not cached.

The configuration is :mod:`~graspaff.pipeline.config`, the folder layout and its readers
:mod:`~graspaff.pipeline.layout`, the records :mod:`~graspaff.pipeline.records`, the seeds
:mod:`~graspaff.pipeline.seeds`, the work itself :mod:`~graspaff.pipeline.tasks`. Everything
found in the folder is checked against this configuration, code and libraries before any work
starts, so a resume only ever adds to what the same settings made.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from graspaff.exceptions import InputError
from graspaff.files import atomic_write_json, check_output_dir, to_jsonable
from graspaff.pipeline import cache
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.executors import check_executor_spec, check_workers, make_executor
from graspaff.pipeline.layout import (
    OLD_BOUNDS_FOLDER,
    InvocationLog,
    bounds_path,
    check_bounds,
    demonstrations_path,
    judged_ceilings,
    model_relpath,
    read_bounds_file,
    read_config,
    read_invocations,
)
from graspaff.pipeline.progress import Progress
from graspaff.pipeline.records import ResultsRecord, ResultsStore
from graspaff.pipeline.registry import load_demonstrations
from graspaff.pipeline.seeds import stage_seed
from graspaff.pipeline.tasks import demonstrations_task, dispatch
from graspaff.provenance import check_versions, code_version, library_versions


def _check_config_file(out: Path, config: ExperimentConfig, version: str, versions: dict) -> None:
    """Resume only what this configuration, code and these libraries made.

    Raises
    ------
    InputError
        When ``out`` holds results but no ``config.json``, or ``config.json`` is malformed or
        records another configuration, code version or library versions (naming both).
    """
    saved = read_config(out)
    cfg_path = out / "config.json"
    if saved is None:
        made = [n for n in ("results.jsonl", "demonstrations", "bounds", OLD_BOUNDS_FOLDER, "models")
                if (out / n).exists()]
        if made:
            raise InputError(f"{out} holds {', '.join(made)} but no config.json, so nothing in it can be "
                             "checked against this configuration; use another --out folder", field="out")
        return
    old, new = saved["fingerprint"], config.fingerprint()
    if old != new:
        diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        raise InputError(
            f"{out} holds results of a different configuration (differs in {diff}); "
            "use another --out folder or the same settings to resume", field="out"
        )
    if saved.get("code_version") != version:
        raise InputError(f"made by code version {saved.get('code_version')!r}, this is {version!r}; "
                         "use another --out folder", path=cfg_path, field="code_version")
    check_versions(saved.get("versions"), cfg_path)


def _check_provenance(got: Mapping[str, Any], expected: dict, where: str | Path, field: str = "record") -> None:
    """A reused record or cached artefact must match what this run would make (``expected``)."""
    for key, want in expected.items():
        have = got.get(key)
        if key == "versions":
            check_versions(have, where, field=f"{field}: versions")
        elif isinstance(have, dict) and isinstance(want, dict) and have != want:
            diff = sorted(k for k in set(have) | set(want) if have.get(k) != want.get(k))
            raise InputError(f"{key} differ in {diff}: {[have.get(k) for k in diff]} here, this run has "
                             f"{[want.get(k) for k in diff]}", path=where, field=field)
        elif have != want:
            raise InputError(f"{key} is {have!r}, this run has {want!r}", path=where, field=field)


def _check_records(out: Path, store: ResultsStore, config: ExperimentConfig, version: str, versions: dict) -> None:
    """Every stored record must come from this configuration; its model file must be valid."""
    from graspaff.mixture import AffordanceMixture

    fp = config.fingerprint()
    for i, rec in enumerate(store.records()):
        o = rec.object
        where = f"{store.path} record {i + 1} ({o}, run {rec.run}, {rec.algorithm})"
        params = to_jsonable({**fp, "max_components": config.components_bound(o),
                              "n_demonstrations": config.dataset_size(o)})
        expected = {"seed": int(config.seed), "params": params, "code_version": version, "versions": versions}
        _check_provenance({k: getattr(rec, k) for k in expected}, expected, where)
        if rec.model_path != model_relpath(o, rec.run, rec.algorithm):
            raise InputError(f"model_path {rec.model_path!r} is not this record's model", path=where, field="record")
        AffordanceMixture.load(out / rec.model_path, object_name=o)


def _check_cached_demonstrations(path: Path, object_name: str, config: ExperimentConfig, version: str,
                                 versions: dict) -> None:
    """Cached demonstrations must be this object's, from this seed, size, code and libraries."""
    demos = load_demonstrations(path)
    if demos.object_name != object_name:
        raise InputError(f"holds demonstrations of {demos.object_name!r}, not {object_name!r}",
                         path=path, field="object_name")
    if len(demos) != config.dataset_size(object_name):
        raise InputError(f"holds {len(demos)} demonstrations, this run makes {config.dataset_size(object_name)}",
                         path=path, field="obj_p_hand")
    _check_provenance(demos.params, {
        "seed": stage_seed(config.seed, object_name, "demonstrations"), "code_version": version,
        "versions": versions, "noise": True}, path, field="params")


def _check_bounds_counts(bounds: dict, path: Path, object_name: str, config: ExperimentConfig) -> None:
    """Ceiling and floor of an object's bounds must be summaries of this run's numbers of postures."""
    n_ceiling = min(config.samples_back, config.dataset_size(object_name))
    for part, n in (("ceiling_auto", n_ceiling), ("ceiling_own", n_ceiling), ("floor", config.samples_back)):
        if bounds[part].get("trials") != n:
            raise InputError(f"must be the summary of {n} postures", path=path, field=part)


def _check_folder_bounds(path: Path, object_name: str, config: ExperimentConfig, version: str,
                         versions: dict) -> None:
    """An object's bounds in the folder must be this object's, from this seed, size, code and libraries."""
    b = read_bounds_file(path)
    _check_provenance(b, {"object": object_name, "samples": config.samples_back, "seed": int(config.seed),
                          "grasp_protocol": config.grasp_protocol, "code_version": version,
                          "versions": versions}, path, field="bounds")
    _check_bounds_counts(b, path, object_name, config)


def _bounds_tasks(out: Path, config: ExperimentConfig, version: str, cache_dir: Path | None) -> list[dict]:
    """The bounds still to compute; those the cache holds are copied into ``out`` instead.

    Runs after the demonstrations exist (an entry's key hashes them). Bounds copied from the
    cache record the entry they came from in their ``source``; bounds computed record the entry
    they will be stored as (``None`` without a cache).
    """
    from sim.grasp_protocol import get_protocol

    tasks = []
    for o in config.objects:
        bp = bounds_path(out, o)
        if bp.exists():
            continue
        task = {"task": "bounds", "object": o, "samples": config.samples_back, "seed": int(config.seed),
                "grasp_protocol": config.grasp_protocol,
                "demos": str(demonstrations_path(out, o)), "path": str(bp), "code_version": version,
                "source": {"origin": "computed", "cache_entry": None}}
        if cache_dir is not None:
            inputs = cache.bounds_inputs(o, config.samples_back, config.seed,
                                         load_demonstrations(demonstrations_path(out, o)),
                                         grasp_protocol=get_protocol(config.grasp_protocol))
            entry = cache.bounds_cache(cache_dir).entry_path(o, inputs)
            b = cache.bounds_cache(cache_dir).get(o, inputs)
            if b is not None:
                b = check_bounds(b, entry)
                _check_bounds_counts(b, entry, o, config)
                atomic_write_json(bp, {**b, "code_version": version,
                                       "source": {"origin": "cache", "cache_entry": str(entry)}})
                continue
            task.update(source={"origin": "computed", "cache_entry": str(entry)}, cache_inputs=inputs)
        tasks.append(task)
    return tasks


def _run_tasks(out: Path, config: ExperimentConfig, version: str,
               keys: Iterable[tuple[str, int, str]]) -> list[dict]:
    """The run tasks of ``keys``, each with its object's per-type ceilings (read from the
    object's bounds in ``out``, which exist by then; ``None`` without sampled-back physics)."""
    keys = list(keys)
    ceilings = {o: judged_ceilings(read_bounds_file(bounds_path(out, o))) if config.samples_back > 0 else None
                for o in dict.fromkeys(o for o, _, _ in keys)}
    return [{"task": "run", "object": o, "run": r, "algorithm": a, "seed": int(config.seed),
             "config": config.fingerprint(), "max_components": config.components_bound(o),
             "demos": str(demonstrations_path(out, o)), "out_dir": str(out), "code_version": version,
             "type_ceilings": ceilings[o]}
            for o, r, a in keys]


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | os.PathLike,
    *,
    executor: str = "local",
    workers: int | None = None,
    progress: bool = True,
    stop_after: int | None = None,
    cache_dir: str | os.PathLike | None = None,
    use_cache: bool = True,
) -> list[ResultsRecord]:
    """Run (or resume) the experiment; return all result records of the configured objects and runs.

    Parameters
    ----------
    config : ExperimentConfig
    out_dir : path-like
        Results folder (see the module docstring); finished work in it is skipped.
    executor : str
        ``"local"``, ``"serial"``, ``"ray"`` or ``"ray://host:port"``.
    workers : int, optional
        Worker processes of the local executor (default: the cores available).
    progress : bool
        Report every finished task on stderr.
    stop_after : int, optional
        Stop after this many finished tasks, as if interrupted (tests of resume).
    cache_dir : path-like, optional
        Folder of the bounds cache (:mod:`~graspaff.pipeline.cache`; default
        :func:`~graspaff.pipeline.cache.default_cache_dir`). Bounds found there are copied
        into ``out_dir`` instead of simulated; bounds computed are stored there.
    use_cache : bool
        ``False``: neither read nor write the cache (all bounds are simulated).

    Raises
    ------
    InputError
        For bad arguments, an unusable output folder, or anything in it that this
        configuration, code version or these library versions did not make (every stored
        record, model file, cached demonstrations and bounds file is checked) — all before any
        work starts; or, once the demonstrations exist, for a cache entry that does not verify.
    """
    config.validate()
    executor = check_executor_spec(executor)
    check_workers(workers)
    if stop_after is not None and (isinstance(stop_after, bool) or not isinstance(stop_after, int) or stop_after < 0):
        raise InputError(f"must be an integer >= 0, got {stop_after!r}", field="stop_after")
    out = check_output_dir(out_dir, "out")
    if use_cache:
        cache_dir = check_output_dir(cache.default_cache_dir() if cache_dir is None else cache_dir, "cache_dir")
    else:
        cache_dir = None
    version = code_version()
    versions = library_versions()
    _check_config_file(out, config, version, versions)
    store = ResultsStore(out / "results.jsonl")
    _check_records(out, store, config, version, versions)
    read_invocations(out)  # appended to below: a corrupt log is refused now, not carried on
    demo_tasks = []
    for o in config.objects:
        path = demonstrations_path(out, o)
        if path.exists():
            _check_cached_demonstrations(path, o, config, version, versions)
        else:
            demo_tasks.append({"object": o, "n_per_type": config.n_per_type,
                               "seed": stage_seed(config.seed, o, "demonstrations"), "path": str(path)})
    if config.samples_back > 0:
        for o in config.objects:
            bp = bounds_path(out, o)
            if bp.exists():
                _check_folder_bounds(bp, o, config, version, versions)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "config.json", {"fingerprint": config.fingerprint(), "code_version": version,
                                            "versions": versions})
    finished = store.finished()
    run_keys = [(o, r, a) for r in range(config.runs) for o in config.objects for a in config.algorithms
                if (o, r, a) not in finished]
    n_done = 0
    n_bounds = sum(config.samples_back > 0 and not bounds_path(out, o).exists() for o in config.objects)
    total = len(demo_tasks) + n_bounds + len(run_keys)
    bar = Progress(total, "experiment", enabled=progress)
    log = InvocationLog(out, executor, workers, version)

    def advance(description: str) -> bool:
        """Count one finished task; whether to stop here (``stop_after``)."""
        nonlocal n_done
        n_done += 1
        log.update(n_done)
        bar.advance(description)
        return stop_after is not None and n_done >= stop_after

    try:
        with make_executor(executor, workers) as ex:
            stopped = False
            for task, _ in ex.imap_unordered(demonstrations_task, demo_tasks):
                if stopped := advance(f"{task['object']} demonstrations"):
                    break
            if not stopped:
                bounds_tasks = _bounds_tasks(out, config, version, cache_dir) if config.samples_back > 0 else []
                for _ in range(n_bounds - len(bounds_tasks)):
                    advance("bounds from the cache")
                computing = {t["object"] for t in bounds_tasks}
                # the runs of an object wait for its bounds: their judgement needs its ceilings
                phases = (lambda: bounds_tasks + _run_tasks(out, config, version,
                                                            (k for k in run_keys if k[0] not in computing)),
                          lambda: _run_tasks(out, config, version, (k for k in run_keys if k[0] in computing)))
                for phase in phases:
                    for task, res in ex.imap_unordered(dispatch, phase()):
                        if task["task"] == "run":
                            store.append(res)
                        elif task.get("cache_inputs") is not None:
                            # stored by the driver, so workers of a cluster need no access to the cache
                            cache.bounds_cache(cache_dir).put(task["object"], task["cache_inputs"],
                                                              {k: v for k, v in res.items()
                                                               if k not in ("source", "code_version")})
                        if stopped := advance(_describe(task, res)):
                            break
                    if stopped:
                        break
    finally:
        log.end(n_done, finished=n_done == total)
    keys = {(o, r, a) for o in config.objects for r in range(config.runs) for a in config.algorithms}
    return [rec for rec in store.records() if rec.key in keys]


def _describe(task: dict, res: ResultsRecord | dict) -> str:
    """One progress line's description of a finished task."""
    def f(v, spec=".2f"):
        return "—" if v is None else format(v, spec)

    if task["task"] == "run":
        text = (f"{task['object']} run {task['run']} {task['algorithm']}: TPR {f(res.tpr)} "
                f"PRC {f(res.prc)} CLL {f(res.test_cll, '.1f')}")
        return text + (f" sim {f(res.success)}" if res.trials else "")
    return (f"{task['object']} ceiling {f(res['ceiling_auto']['success'])} (own synergy "
            f"{f(res['ceiling_own']['success'])}), floor {f(res['floor']['success'])}")
