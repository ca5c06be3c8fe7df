"""The paper's protocol end to end (SPEC §4), plus sampled-back grasp success in physics.

Per object and run: a draw without replacement of train / validation A / validation B / test
(1000/250/250/250), model selection for both algorithms ("learned" and "fixed" offset) on that
same draw, the chosen model saved as JSON, TPR / PRC / test CLL by the matching rule of
:mod:`graspaff.metrics`, then postures sampled from the model and run through the physical grasp
test with the generic "auto" closing strategy. Per object, once: the teacher's own success
(ceiling; closed with "auto", and with the teacher's own synergy beside it) and the random
posture baseline (floor).

Layout of the output folder ``DIR``::

    config.json                    the configuration (everything that changes numbers)
    results.jsonl                  one line per finished (object, run, algorithm)
    invocations.jsonl              wall time of every invocation (for the report)
    demonstrations/<object>.npz    the teacher's demonstrations (cached)
    baselines/<object>.json        ceiling and floor of the object (cached)
    models/<object>/run<NNN>_<algorithm>.json   the chosen model

Seeds: every random choice gets its own seed from ``numpy.random.SeedSequence`` over
``(seed, crc32(object), stage, run)``; the stage names what the seed is for (the draw, the
selection of each algorithm, the samples back, ...). Tasks carry their seeds and simulate with
one thread, so the numbers are identical whatever executor, worker count or finishing order.

This module is front-end code: it imports ``sim`` (and so MuJoCo) lazily, inside the functions
that need it; the model code in ``graspaff`` never does.
"""

from __future__ import annotations

import dataclasses
import os
import time
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from graspaff.demonstrations import Demonstrations
from graspaff.exceptions import InputError
from graspaff.pipeline.executors import check_executor_spec, check_workers, make_executor
from graspaff.metrics import MATCHING_RULES, match_components, physical_judgement
from graspaff.pipeline.progress import Progress
from graspaff.results import (
    ResultsStore,
    atomic_write_json,
    atomic_write_text,
    check_output_dir,
    check_versions,
    code_version,
    library_versions,
    read_json,
    read_jsonl,
    to_jsonable,
)

ALGORITHMS = ("learned", "fixed")
DEFAULT_DRAW = (1000, 250, 250, 250)
DRAW_NAMES = ("train", "val_a", "val_b", "test")

#: Seed streams; appending new ones never changes existing numbers.
_STAGES = {
    "demonstrations": 0,
    "draw": 1,
    "select_learned": 2,
    "select_fixed": 3,
    "sample_learned": 4,
    "sample_fixed": 5,
    "sim_learned": 6,
    "sim_fixed": 7,
    "ceiling": 8,
    "floor": 9,
}


def stage_seed(seed: int, object_name: str, stage: str, run: int = 0) -> int:
    """The 32-bit seed of one random choice, from ``(seed, object, stage, run)``."""
    ss = np.random.SeedSequence([int(seed), zlib.crc32(object_name.encode()), _STAGES[stage], int(run)])
    return int(ss.generate_state(1)[0])


@dataclass(frozen=True)
class ExperimentConfig:
    """Sizes and seeds of an experiment (defaults: SPEC §3–4).

    Attributes
    ----------
    objects : tuple of str
        Objects to run (names from ``sim.objects.OBJECTS``).
    runs : int
        Independent draws per object.
    attempts, steps : int
        EM attempts per combination and EM steps per attempt.
    samples_back : int
        Postures sampled from every chosen model (and from the teacher and the random baseline)
        for the physical grasp test; 0 skips physics.
    max_components : int or None
        Largest ``n_watson + n_girdle``; ``None``: the object's own bound B (5 hammer, 10 others).
    seed : int
        Master seed.
    zeta : float
        ICL penalty factor.
    draw : tuple of 4 int
        Sizes of train, validation A, validation B, test.
    n_per_type : int or None
        Demonstrations per grasp type; ``None``: the SPEC §5 counts.
    matching : str
        Matching rule of TPR and PRC (:data:`graspaff.metrics.MATCHING_RULES`): ``"purity"``
        (SPEC §4) or the literal ``"majority"`` rule.
    """

    objects: tuple[str, ...] = ("hammer", "spray_bottle", "plate", "spoon")
    runs: int = 30
    attempts: int = 60
    steps: int = 20
    samples_back: int = 500
    max_components: int | None = None
    seed: int = 0
    zeta: float = 4.0
    draw: tuple[int, int, int, int] = DEFAULT_DRAW
    n_per_type: int | None = None
    matching: str = MATCHING_RULES[0]

    def validate(self) -> None:
        """Check every value; bad ones raise ``InputError`` naming the argument (no work done)."""
        from sim.objects import get_object

        if not self.objects:
            raise InputError("objects: give at least one object")
        if len(set(self.objects)) != len(self.objects):
            raise InputError(f"objects: duplicate names in {list(self.objects)}")
        for name in self.objects:
            get_object(name)
        for field in ("runs", "attempts", "steps"):
            v = getattr(self, field)
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise InputError(f"{field}: must be an integer >= 1, got {v!r}")
        if not isinstance(self.samples_back, (int, np.integer)) or self.samples_back < 0:
            raise InputError(f"samples_back: must be an integer >= 0, got {self.samples_back!r}")
        if self.max_components is not None and self.max_components < 1:
            raise InputError(f"max_components: must be >= 1, got {self.max_components!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InputError(f"seed: must be an integer >= 0, got {self.seed!r}")
        if not np.isfinite(self.zeta) or self.zeta < 0:
            raise InputError(f"zeta: must be finite and >= 0, got {self.zeta!r}")
        if len(self.draw) != 4 or any(int(d) < 1 for d in self.draw):
            raise InputError(f"draw: need 4 sizes >= 1 (train, val_a, val_b, test), got {self.draw!r}")
        if self.n_per_type is not None and self.n_per_type < 1:
            raise InputError(f"n_per_type: must be >= 1, got {self.n_per_type!r}")
        if self.matching not in MATCHING_RULES:
            raise InputError(f"matching: unknown rule {self.matching!r}; expected one of {MATCHING_RULES}")
        for name in self.objects:
            if int(self.draw[0]) < self.components_bound(name):
                raise InputError(f"draw: a training draw of {self.draw[0]} cannot fit the {self.components_bound(name)} "
                                 f"components of {name!r} (max_components)")
            n = self.dataset_size(name)
            if n < sum(self.draw):
                raise InputError(
                    f"draw: object {name!r} has {n} demonstrations, too few for a draw of "
                    f"{sum(self.draw)} without replacement ({'/'.join(map(str, self.draw))})"
                )

    def dataset_size(self, object_name: str) -> int:
        """Number of demonstrations the teacher produces for ``object_name``."""
        from sim.objects import get_object

        spec = get_object(object_name)
        if self.n_per_type is not None:
            return self.n_per_type * len(spec.grasp_types)
        return sum(g.n_samples for g in spec.grasp_types)

    def components_bound(self, object_name: str) -> int:
        """B for ``object_name``: ``max_components`` or the object's own bound."""
        from sim.objects import get_object

        return self.max_components if self.max_components is not None else get_object(object_name).max_components

    def fingerprint(self) -> dict[str, Any]:
        """Everything that changes a task's numbers (objects and runs only add tasks)."""
        d = to_jsonable(dataclasses.asdict(self))
        del d["objects"], d["runs"]
        return d


# --------------------------------------------------------------------------- data and seeds


def draw_indices(n_total: int, sizes: Sequence[int], seed: int) -> dict[str, np.ndarray]:
    """Disjoint index sets ``train, val_a, val_b, test`` drawn without replacement.

    Raises
    ------
    ValueError
        When the sizes add up to more than ``n_total``.
    """
    sizes = [int(s) for s in sizes]
    if sum(sizes) > n_total:
        raise ValueError(f"draw: {sum(sizes)} samples requested from a data set of {n_total}")
    perm = np.random.default_rng(seed).permutation(n_total)[: sum(sizes)]
    cuts = np.cumsum(sizes)[:-1]
    return dict(zip(DRAW_NAMES, np.split(perm, cuts)))


def demonstrations_path(out_dir: Path, object_name: str) -> Path:
    return Path(out_dir) / "demonstrations" / f"{object_name}.npz"


def baseline_path(out_dir: Path, object_name: str) -> Path:
    return Path(out_dir) / "baselines" / f"{object_name}.json"


def model_relpath(object_name: str, run: int, algorithm: str) -> str:
    return f"models/{object_name}/run{run:03d}_{algorithm}.json"


def load_demonstrations(path: str | os.PathLike) -> Demonstrations:
    """Load a demonstrations NPZ of an object the testbed knows.

    Raises
    ------
    InputError
        For a bad file (:meth:`graspaff.demonstrations.Demonstrations.load`) or an object name
        that is not in the testbed's registry (naming the file).
    """
    from sim.objects import get_object

    demos = Demonstrations.load(path)
    try:
        get_object(demos.object_name)
    except InputError as exc:
        raise InputError(exc.reason, path=path, field=exc.field) from None
    return demos


def _fields(s: dict[str, Any]) -> dict[str, Any]:
    """The results-file form of a ``GraspResults.summary()``."""
    n = s["n"]
    return {"n": n, "successes": s["n_success"], "success": s["success_fraction"] if n else None,
            "ci": (s["wilson_low"], s["wilson_high"])}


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


# --------------------------------------------------------------------------- tasks (in workers)


def _demonstrations_task(task: dict) -> str:
    from sim.teacher import demonstrate

    demos = demonstrate(task["object"], task["n_per_type"], seed=task["seed"])
    return str(demos.save(task["path"]))


def _evaluate(object_name: str, p: np.ndarray, q: np.ndarray, synergy, seed: int, n_threads: int = 1):
    from sim.grasp_test import evaluate_postures

    return evaluate_postures(object_name, p, q, synergy=synergy, seed=seed, n_threads=n_threads)


#: Postures simulated per call of the grasp test in :func:`sample_back`: bounds the memory of
#: a long evaluation (the grasp test holds a full physics state per posture it is given) and
#: spaces its progress lines about a minute apart on two cores (~0.25 s per posture).
SIM_CHUNK = 256


def sample_back(model, object_name: str, n: int, sample_seed: int, sim_seed: int, *,
                synergy: str = "auto", n_threads: int | None = 1, chunk: int = SIM_CHUNK,
                progress: bool = False) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """Sample ``n`` postures from ``model`` and run the physical grasp test on them.

    The postures are drawn at once (7 doubles each) and simulated ``chunk`` at a time; the
    outcome of a posture does not depend on which others share its call, so the numbers are
    those of one call with all of them. With ``progress`` every chunk reports a line on stderr.

    Returns
    -------
    summary : dict
        ``n``, ``successes``, ``success``, Wilson ``ci``, failure ``reasons`` and ``per_group``
        (per component: ``n``, ``successes``, ``success``, ``ci``).
    labels : ndarray of int
        Component each posture was drawn from.
    success : ndarray of bool
        Outcome of each posture.
    """
    from sim.results import GraspResults

    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InputError(f"must be an integer >= 1, got {chunk!r}", field="chunk")
    p, q, labels = model.sample(int(n), random_state=sample_seed)
    labels = np.asarray(labels, dtype=np.int64)
    starts = range(0, int(n), int(chunk))
    bar = Progress(len(starts), f"{object_name} grasp test", enabled=progress)
    parts = []
    for start in starts:
        stop = min(start + int(chunk), int(n))
        parts.append(_evaluate(object_name, p[start:stop], q[start:stop], synergy, sim_seed, n_threads))
        bar.advance(f"postures {stop}/{n}")
    res = GraspResults.concatenate(parts)
    return _sim_summary(res, labels, len(model.kinds_)), labels, np.asarray(res.success, dtype=bool)


def _baseline_task(task: dict) -> dict:
    """Ceiling (teacher postures, "auto" and own synergy) and floor (random postures) of one object."""
    name, n, seed = task["object"], task["samples"], task["seed"]
    t0 = time.perf_counter()
    demos = load_demonstrations(task["demos"])
    idx = np.random.default_rng(stage_seed(seed, name, "ceiling")).choice(
        demos.labels.shape[0], size=min(n, demos.labels.shape[0]), replace=False
    )
    p, q, lab = demos.obj_p_hand[idx], demos.obj_q_hand[idx], demos.labels[idx]
    k = len(demos.grasp_names)
    sim_seed = stage_seed(seed, name, "ceiling", 1)
    auto = _sim_summary(_evaluate(name, p, q, "auto", sim_seed), lab, k)
    own_synergies = np.asarray(demos.synergies)[lab]
    own = _sim_summary(_evaluate(name, p, q, own_synergies, sim_seed), lab, k)
    from sim.baseline import sample_postures

    fp, fq = sample_postures(name, n, np.random.default_rng(stage_seed(seed, name, "floor")))
    floor = _sim_summary(_evaluate(name, fp, fq, "auto", stage_seed(seed, name, "floor", 1)))
    out = {
        "object": name,
        "samples": n,
        "seed": seed,
        "grasp_names": list(demos.grasp_names),
        "ceiling_auto": auto,
        "ceiling_own": own,
        "floor": floor,
        "seconds": time.perf_counter() - t0,
        "code_version": task["code_version"],
        "versions": library_versions(),
    }
    atomic_write_json(task["path"], out)
    return out


def _run_task(task: dict) -> dict:
    """One (object, run, algorithm): select, save, score, sample back, simulate."""
    from graspaff.selection import select_model

    name, run, alg, seed = task["object"], task["run"], task["algorithm"], task["seed"]
    cfg = task["config"]
    t0 = time.perf_counter()
    demos = load_demonstrations(task["demos"])
    idx = draw_indices(demos.labels.shape[0], cfg["draw"], stage_seed(seed, name, "draw", run))
    sets = {k: (demos.obj_p_hand[v], demos.obj_q_hand[v]) for k, v in idx.items()}
    # The hand-measured offset is the fixed variant's offset and the learned variant's start.
    params: dict[str, Any] = {"n_init": cfg["attempts"], "max_iter": cfg["steps"], "zeta": cfg["zeta"],
                              "offset": alg, "fixed_offset": np.asarray(demos.fixed_offset, dtype=float)}
    select_seed = stage_seed(seed, name, f"select_{alg}", run)
    model, table = select_model(
        sets["train"], sets["val_a"], sets["val_b"], task["max_components"],
        random_state=select_seed, **params,
    )
    t_select = time.perf_counter() - t0
    out_dir = Path(task["out_dir"])
    rel = model_relpath(name, run, alg)
    (out_dir / rel).parent.mkdir(parents=True, exist_ok=True)
    model.save(out_dir / rel, object_name=name)

    p_test, q_test = sets["test"]
    y_test = demos.labels[idx["test"]]
    kinds = [str(k) for k in model.kinds_]
    match = match_components(y_test, model.predict(p_test, q_test), kinds, demos.families,
                             rule=cfg["matching"])
    test_cll = float(model.cll(p_test, q_test))

    record: dict[str, Any] = {
        "object": name,
        "run": run,
        "algorithm": alg,
        "seed": seed,
        "stage_seeds": {"draw": stage_seed(seed, name, "draw", run), "select": select_seed},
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
    }
    t1 = time.perf_counter()
    if cfg["samples_back"] > 0:
        sample_seed = stage_seed(seed, name, f"sample_{alg}", run)
        sim_seed = stage_seed(seed, name, f"sim_{alg}", run)
        summary, slab, success = sample_back(model, name, cfg["samples_back"], sample_seed, sim_seed)
        # The "purity" rule judges against the object's ceiling, which is computed in parallel
        # with the runs: this record keeps the per-component counts, the report judges.
        physical_judgement(match, slab, success)
        record["stage_seeds"].update(sample=sample_seed, sim=sim_seed)
        record.update(
            sim_success=summary["success"],
            sim_success_ci=summary["ci"],
            sim_n=summary["n"],
            sim_reasons=summary["reasons"],
            sim_per_component=summary["per_group"],
            physical_tpr=match.physical_tpr,
            physical_prc=match.physical_prc,
        )
    else:
        record.update(sim_success=None, sim_success_ci=None, sim_n=0, sim_reasons={},
                      sim_per_component=[], physical_tpr=None, physical_prc=None)
    record["match"] = match.to_dict()
    t_end = time.perf_counter()
    record["timing"] = {"select_s": t_select, "score_s": t1 - t0 - t_select, "sim_s": t_end - t1,
                        "total_s": t_end - t0}
    return to_jsonable(record)


# --------------------------------------------------------------------------- the runner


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
                                 "code_version": version, "versions": versions}, path, field="baseline")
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


def run_experiment(
    config: ExperimentConfig,
    out_dir: str | os.PathLike,
    *,
    executor: str = "local",
    workers: int | None = None,
    progress: bool = True,
    stop_after: int | None = None,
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

    Raises
    ------
    InputError
        For bad arguments, an unusable output folder, or anything in it that this
        configuration, code version or these library versions did not make (every stored
        record, model file, cached demonstrations and baseline is checked) — all before any
        work starts.
    """
    config.validate()
    executor = check_executor_spec(executor)
    check_workers(workers)
    if stop_after is not None and (isinstance(stop_after, bool) or not isinstance(stop_after, int) or stop_after < 0):
        raise InputError(f"must be an integer >= 0, got {stop_after!r}", field="stop_after")
    out = check_output_dir(out_dir, "out")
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
    base_tasks = []
    if config.samples_back > 0:
        for o in config.objects:
            bp = baseline_path(out, o)
            if bp.exists():
                _check_cached_baseline(bp, o, config, version, versions)
                continue
            base_tasks.append({"kind": "baseline", "object": o, "samples": config.samples_back, "seed": seed,
                               "demos": str(demonstrations_path(out, o)), "path": str(bp),
                               "code_version": version})
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "config.json", {"fingerprint": config.fingerprint(), "code_version": version,
                                            "versions": versions})
    finished = store.finished()
    run_tasks = [
        {"kind": "run", "object": o, "run": r, "algorithm": a, "seed": seed, "config": config.fingerprint(),
         "max_components": config.components_bound(o), "demos": str(demonstrations_path(out, o)),
         "out_dir": str(out), "code_version": version}
        for r in range(config.runs)
        for o in config.objects
        for a in ALGORITHMS
        if (o, r, a) not in finished
    ]
    t_start = time.time()
    n_done = 0
    total = len(demo_tasks) + len(base_tasks) + len(run_tasks)
    bar = Progress(total, "experiment", enabled=progress)
    try:
        with make_executor(executor, workers) as ex:
            for task, _ in ex.imap_unordered(_demonstrations_task, demo_tasks):
                n_done += 1
                bar.advance(f"{task['object']} demonstrations")
                if stop_after is not None and n_done >= stop_after:
                    break
            if stop_after is None or n_done < stop_after:
                for task, res in ex.imap_unordered(_dispatch, base_tasks + run_tasks):
                    if task["kind"] == "run":
                        store.append(res)
                    n_done += 1
                    bar.advance(_describe(task, res))
                    if stop_after is not None and n_done >= stop_after:
                        break
    finally:
        _log_invocation(out, t_start, n_done, executor, workers, version)
    keys = {(o, r, a) for o in config.objects for r in range(config.runs) for a in ALGORITHMS}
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


def _dispatch(task: dict):
    return _run_task(task) if task["kind"] == "run" else _baseline_task(task)


def _log_invocation(out: Path, t_start: float, n_done: int, executor: str, workers, version: str) -> None:
    import json

    path = out / "invocations.jsonl"
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    line = json.dumps(to_jsonable({
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t_start)),
        "wall_s": time.time() - t_start, "tasks": n_done, "executor": executor, "workers": workers,
        "code_version": version,
    }))
    atomic_write_text(path, old + line + "\n")


def _check_invocation(rec: dict) -> None:
    if not isinstance(rec.get("wall_s"), (int, float)) or isinstance(rec.get("wall_s"), bool):
        raise InputError(f"must be seconds, got {rec.get('wall_s')!r}", field="wall_s")


def read_invocations(out_dir: str | os.PathLike) -> list[dict]:
    """Wall times of the invocations that produced ``out_dir`` (each line validated)."""
    return read_jsonl(Path(out_dir) / "invocations.jsonl", check=_check_invocation)


def summary_table(records: list[dict]) -> str:
    """Plain-text table: mean TPR, PRC, test CLL and sampled-back success per object and algorithm."""
    from graspaff.metrics import summarize

    lines = [f"{'object':14s}{'algorithm':10s}{'runs':>5s}{'TPR':>8s}{'PRC':>8s}{'test CLL':>11s}{'sim':>8s}"]
    for obj, alg in sorted({(r["object"], r["algorithm"]) for r in records}):
        rs = [r for r in records if r["object"] == obj and r["algorithm"] == alg]
        m = {f: summarize([r.get(f) for r in rs])["mean"] for f in ("tpr", "prc", "test_cll", "sim_success")}
        lines.append(f"{obj:14s}{alg:10s}{len(rs):5d}{m['tpr']:8.3f}{m['prc']:8.3f}{m['test_cll']:11.1f}"
                     f"{m['sim_success']:8.3f}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- the demo

#: The reduced protocol of ``graspaff demo`` (hammer only; sized to finish in < 5 min on 2 cores).
DEMO_CONFIG = ExperimentConfig(objects=("hammer",), runs=3, attempts=10, steps=20, samples_back=100)


def run_demo(out_dir: str | os.PathLike, *, workers: int | None = None, progress: bool = True) -> Path:
    """Hammer demonstrations, a reduced protocol, physics sampled back, and the report.

    The protocol of :data:`DEMO_CONFIG` (3 runs, 10 EM attempts, 100 postures sampled back per
    model). With ``progress`` it reports every finished task on stderr and prints the summary
    table and the report's path on stdout. Resumable like every experiment.

    Returns the path of the Markdown report (``out_dir/report/report.md``).
    """
    from graspaff.pipeline.report import write_report

    out = Path(out_dir)
    records = run_experiment(DEMO_CONFIG, out, workers=workers, progress=progress)
    report = write_report(out, out / "report")
    if progress:
        print(summary_table(records))
        print(f"report: {report}")
    return report
