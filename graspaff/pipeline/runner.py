"""The runner of the paper's protocol end to end (SPEC §4), plus sampled-back grasp success in physics.

Per object and run: a draw without replacement of train / validation A / validation B / test
(1000/250/250/250), model selection for each offset algorithm (``graspaff.algorithms``) on that
same draw, the chosen model saved as JSON, TPR / PRC / test CLL by the matching rule of
:mod:`graspaff.metrics`, then postures sampled from the model and run through the physical grasp
test with the generic "auto" closing strategy. Per object, once: the teacher's own success
(ceiling; closed with "auto", and with the teacher's own synergy beside it) and the random
posture baseline (floor).

The configuration is :mod:`~graspaff.pipeline.config`, the folder layout
:mod:`~graspaff.pipeline.layout`, the seeds :mod:`~graspaff.pipeline.seeds`, the work itself
:mod:`~graspaff.pipeline.tasks`. Everything found in the folder is checked against this
configuration, code and libraries before any work starts, so a resume only ever adds to what
the same settings made.
"""

from __future__ import annotations

import os
from pathlib import Path

from graspaff.exceptions import InputError
from graspaff.pipeline import cache
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.executors import check_executor_spec, check_workers, make_executor
from graspaff.pipeline.layout import (
    baseline_path,
    demonstrations_path,
    InvocationLog,
    model_relpath,
    read_invocations,
)
from graspaff.pipeline.progress import Progress
from graspaff.pipeline.registry import load_demonstrations
from graspaff.pipeline.seeds import stage_seed
from graspaff.pipeline.tasks import demonstrations_task, dispatch
from graspaff.results import (
    ResultsStore,
    atomic_write_json,
    check_output_dir,
    check_versions,
    code_version,
    library_versions,
    read_json,
    to_jsonable,
)


def _check_config_file(out: Path, config: ExperimentConfig, version: str, versions: dict) -> None:
    """Resume only what this configuration, code and these libraries made.

    Raises
    ------
    InputError
        When ``out`` holds results but no ``config.json``, or ``config.json`` is malformed or
        records another configuration, code version or library versions (naming both).
    """
    cfg_path = out / "config.json"
    if not cfg_path.exists():
        made = [n for n in ("results.jsonl", "demonstrations", "baselines", "models") if (out / n).exists()]
        if made:
            raise InputError(f"{out} holds {', '.join(made)} but no config.json, so nothing in it can be "
                             "checked against this configuration; use another --out folder", field="out")
        return
    saved = read_json(cfg_path)
    if not isinstance(saved, dict) or not isinstance(saved.get("fingerprint"), dict):
        raise InputError("must be a dictionary with a 'fingerprint' dictionary", path=cfg_path, field="fingerprint")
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


def _check_record_provenance(rec: dict, expected: dict, where: str | Path, field: str = "record") -> None:
    """A reused record or cached artefact must match what this run would make (``expected``)."""
    for key, want in expected.items():
        got = rec.get(key)
        if key == "versions":
            check_versions(got, where, field=f"{field}: versions")
        elif isinstance(got, dict) and isinstance(want, dict) and got != want:
            diff = sorted(k for k in set(got) | set(want) if got.get(k) != want.get(k))
            raise InputError(f"{key} differ in {diff}: {[got.get(k) for k in diff]} here, this run has "
                             f"{[want.get(k) for k in diff]}", path=where, field=field)
        elif got != want:
            raise InputError(f"{key} is {got!r}, this run has {want!r}", path=where, field=field)


def _check_records(out: Path, store: ResultsStore, config: ExperimentConfig, version: str, versions: dict) -> None:
    """Every stored record must come from this configuration; its model file must be valid."""
    from graspaff.mixture import AffordanceMixture

    fp = config.fingerprint()
    for i, rec in enumerate(store.records()):
        o = rec["object"]
        where = f"{store.path} record {i + 1} ({o}, run {rec['run']}, {rec['algorithm']})"
        params = to_jsonable({**fp, "max_components": config.components_bound(o),
                              "n_demonstrations": config.dataset_size(o)})
        _check_record_provenance(rec, {"seed": int(config.seed), "params": params, "code_version": version,
                                       "versions": versions}, where)
        if rec["model_path"] != model_relpath(o, rec["run"], rec["algorithm"]):
            raise InputError(f"model_path {rec['model_path']!r} is not this record's model", path=where, field="record")
        AffordanceMixture.load(out / rec["model_path"], object_name=o)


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
    _check_record_provenance(demos.params, {
        "seed": stage_seed(config.seed, object_name, "demonstrations"), "code_version": version,
        "versions": versions, "noise": True}, path, field="params")


def _check_cached_baseline(path: Path, object_name: str, config: ExperimentConfig, version: str,
                           versions: dict) -> None:
    """A cached baseline must be this object's, from this seed, size, code and libraries."""
    b = read_json(path)
    if not isinstance(b, dict):
        raise InputError(f"must be a dictionary, got {type(b).__name__}", path=path)
    _check_record_provenance(b, {"object": object_name, "samples": config.samples_back, "seed": int(config.seed),
                                 "grasp_protocol": config.grasp_protocol, "code_version": version,
                                 "versions": versions}, path, field="baseline")
    _check_baseline_summaries(b, path, object_name, config)


def _check_baseline_summaries(b: dict, path: Path, object_name: str, config: ExperimentConfig) -> None:
    """Ceiling and floor of a baseline must be summaries of this run's numbers of postures."""
    n_ceiling = min(config.samples_back, config.dataset_size(object_name))
    for part, n in (("ceiling_auto", n_ceiling), ("ceiling_own", n_ceiling), ("floor", config.samples_back)):
        s = b.get(part)
        if not isinstance(s, dict) or s.get("n") != n:
            raise InputError(f"must be the summary of {n} postures", path=path, field=part)
        success = s.get("success")
        if not isinstance(s.get("reasons"), dict) or not (
            isinstance(success, (int, float)) and 0 <= success <= 1 and isinstance(s.get("ci"), list)
        ):
            raise InputError("must hold 'success' in [0, 1], 'ci' and 'reasons'", path=path, field=part)


def _baseline_tasks(out: Path, config: ExperimentConfig, version: str, cache_dir: Path | None) -> list[dict]:
    """The baselines still to compute; those the cache holds are copied into ``out`` instead.

    Runs after the demonstrations exist (an entry's key hashes them). A baseline copied from
    the cache records the entry it came from in its ``source``; one computed records the entry
    it will be stored as (``None`` without a cache).
    """
    from sim.grasp_test import get_protocol

    tasks = []
    for o in config.objects:
        bp = baseline_path(out, o)
        if bp.exists():
            continue
        task = {"kind": "baseline", "object": o, "samples": config.samples_back, "seed": int(config.seed),
                "grasp_protocol": config.grasp_protocol,
                "demos": str(demonstrations_path(out, o)), "path": str(bp), "code_version": version,
                "source": {"origin": "computed", "cache_entry": None}}
        if cache_dir is not None:
            inputs = cache.baseline_inputs(o, config.samples_back, config.seed,
                                           load_demonstrations(demonstrations_path(out, o)),
                                           protocol=get_protocol(config.grasp_protocol))
            entry = cache.entry_path(cache_dir, o, cache.cache_key(inputs))
            if entry.exists():
                b = cache.load(entry, inputs)
                _check_baseline_summaries(b, entry, o, config)
                atomic_write_json(bp, {**b, "code_version": version,
                                       "source": {"origin": "cache", "cache_entry": str(entry)}})
                continue
            task.update(source={"origin": "computed", "cache_entry": str(entry)}, cache_inputs=inputs)
        tasks.append(task)
    return tasks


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
) -> list[dict]:
    """Run (or resume) the protocol; return all result records of the configured objects and runs.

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
        Folder of the baseline cache (:mod:`~graspaff.pipeline.cache`; default
        :func:`~graspaff.pipeline.cache.default_cache_dir`). A baseline found there is copied
        into ``out_dir`` instead of simulated; one computed is stored there.
    use_cache : bool
        ``False``: neither read nor write the cache (every baseline is simulated).

    Raises
    ------
    InputError
        For bad arguments, an unusable output folder, or anything in it that this
        configuration, code version or these library versions did not make (every stored
        record, model file, cached demonstrations and baseline is checked) — all before any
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
    seed = int(config.seed)
    if config.samples_back > 0:
        for o in config.objects:
            bp = baseline_path(out, o)
            if bp.exists():
                _check_cached_baseline(bp, o, config, version, versions)
    out.mkdir(parents=True, exist_ok=True)
    fingerprint = config.fingerprint()
    atomic_write_json(out / "config.json", {"fingerprint": fingerprint, "code_version": version,
                                            "versions": versions})
    finished = store.finished()
    run_tasks = [
        {"kind": "run", "object": o, "run": r, "algorithm": a, "seed": seed, "config": fingerprint,
         "max_components": config.components_bound(o), "demos": str(demonstrations_path(out, o)),
         "out_dir": str(out), "code_version": version}
        for r in range(config.runs)
        for o in config.objects
        for a in config.algorithms
        if (o, r, a) not in finished
    ]
    n_done = 0
    n_base = sum(config.samples_back > 0 and not baseline_path(out, o).exists() for o in config.objects)
    total = len(demo_tasks) + n_base + len(run_tasks)
    bar = Progress(total, "experiment", enabled=progress)
    log = InvocationLog(out, executor, workers, version)

    def advance(description: str) -> None:
        nonlocal n_done
        n_done += 1
        log.update(n_done)
        bar.advance(description)

    try:
        with make_executor(executor, workers) as ex:
            for task, _ in ex.imap_unordered(demonstrations_task, demo_tasks):
                advance(f"{task['object']} demonstrations")
                if stop_after is not None and n_done >= stop_after:
                    break
            if stop_after is None or n_done < stop_after:
                base_tasks = _baseline_tasks(out, config, version, cache_dir) if config.samples_back > 0 else []
                for _ in range(n_base - len(base_tasks)):
                    advance("baseline from the cache")
                for task, res in ex.imap_unordered(dispatch, base_tasks + run_tasks):
                    if task["kind"] == "run":
                        store.append(res)
                    elif task.get("cache_inputs") is not None:
                        # stored by the driver, so workers of a cluster need no access to the cache
                        cache.store(task["source"]["cache_entry"], task["cache_inputs"],
                                    {k: v for k, v in res.items() if k not in ("source", "code_version")})
                    advance(_describe(task, res))
                    if stop_after is not None and n_done >= stop_after:
                        break
    finally:
        log.end(n_done, finished=n_done == total)
    keys = {(o, r, a) for o in config.objects for r in range(config.runs) for a in config.algorithms}
    return [rec for rec in ResultsStore(out / "results.jsonl").records()
            if (rec["object"], rec["run"], rec["algorithm"]) in keys]


def _describe(task: dict, res: dict) -> str:
    """One progress line's description of a finished task."""
    def f(v, spec=".2f"):
        return "—" if v is None else format(v, spec)

    if task["kind"] == "run":
        text = (f"{task['object']} run {task['run']} {task['algorithm']}: TPR {f(res['tpr'])} "
                f"PRC {f(res['prc'])} CLL {f(res['test_cll'], '.1f')}")
        return text + (f" sim {f(res['sim_success'])}" if res["sim_n"] else "")
    return (f"{task['object']} ceiling {f(res['ceiling_auto']['success'])} (own synergy "
            f"{f(res['ceiling_own']['success'])}), floor {f(res['floor']['success'])}")
