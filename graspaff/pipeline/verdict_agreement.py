"""Verdict agreement of a grasp protocol with the reference: do two grasp tests judge alike?

A cheaper grasp protocol (one that stops failed trials early, say) may replace the reference
only if it gives the same verdicts on the postures the experiment meets. For every object,
``n`` postures are mixed from six sources, in the shares of :data:`SHARES`
(:func:`posture_mix`):

``teacher``
    noise-free teacher postures (``demonstrate(noise=False)``), closed with their type's
    synergy, as the calibration and the own-synergy ceiling close them;
``teacher_noisy``
    tracked teacher postures (tracker noise on), ``auto``;
``learned``, ``fixed``
    postures sampled back from a learned-offset and a fixed-offset mixture fitted to the
    object's default demonstrations (the true number of Watson and girdle components,
    :data:`FIT_ATTEMPTS` attempts of 20 steps), ``auto``;
``perturbed``
    noise-free teacher postures moved by 5–40 mm along a random direction (half of them) or
    turned by 5–30° about a random axis of the hand frame (the other half), ``auto``;
``random``
    the random floor's postures (``sim.floor.sample_postures``), ``auto``.

Both grasp protocols test the same postures; :func:`agreement` gives the agreement of the
verdicts (success or not) overall, per object and per source, each protocol's success fraction
per object and source, and the confusion of the failure reasons per object, and checks
:data:`CRITERIA`: ≥ 99.5 % agreement overall, ≥ 99 % per object, every object's success fraction
within 0.5 percentage points (a cheaper test may not be biased) and every source's within 2.

Every stage of :func:`measure` is one file in its output folder, written atomically: the
posture mix per object (``mix-OBJECT.npz``), each grasp protocol's results per object
(``results-OBJECT-KEY.json``, an entry of :func:`results_cache` holding the
``sim.results.GraspResults`` and the CPU and wall time of the run) and the summary
(``agreement.json``, ``agreement.md``). With ``record=True`` both runs keep every trial's motion and
the summary says where the two tests part (:func:`phase_divergence`: how far apart the object is
at the end of each phase). A rerun reuses every results file whose inputs
(postures, grasp protocol, simulator code and library versions) are unchanged, so an
interrupted run resumes where it stopped. The mix is drawn once per ``n`` and ``seed`` and then
kept as the harness's input: delete ``mix-OBJECT.npz`` to draw it again from a changed teacher.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import json
import os
import sys
import time
import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from graspaff.files import atomic_write_bytes, atomic_write_json, atomic_write_text
from graspaff.pipeline.cache import ContentCache, arrays_hash, code_hash
from graspaff.provenance import library_versions

if TYPE_CHECKING:
    from graspaff.demonstrations import Demonstrations
    from sim.grasp_protocol import GraspProtocol
    from sim.results import GraspResults

SOURCES = ("teacher", "teacher_noisy", "learned", "fixed", "perturbed", "random")
SHARES = {"teacher": 0.2, "teacher_noisy": 0.15, "learned": 0.2, "fixed": 0.2, "perturbed": 0.2, "random": 0.05}
CRITERIA = {"overall": 0.995, "per_object": 0.99, "object_success_gap": 0.005, "success_gap": 0.02}
"""A cheaper test replaces the reference: it must give the same verdicts."""
CONVERGENCE_CRITERIA = {"overall": 0.97, "per_object": 0.97, "object_success_gap": 0.02}
"""A test at a finer time step (or with a changed contact model) judges the same physics: the
step the figures use is converged when every object's success fraction is within 2 points of
the finer step's and its verdicts agree on >= 97 % (docs/sim.md, "A verdict converged in the
time step"). Grasps at a limit's edge flip either way under any change, so agreement cannot be
asked to be total; the success fraction must not be biased."""
CRITERIA_SETS = {"equivalence": CRITERIA, "convergence": CONVERGENCE_CRITERIA}
FIT_ATTEMPTS = 10
SHIFT_RANGE = (0.005, 0.040)  # m
TURN_RANGE = (5.0, 30.0)  # degrees
RESULTS_FORMAT = "graspaff-verdict-agreement-results/1"
APART = 1.0  # mm and degrees: two runs this far apart at a phase's end have parted (phase_divergence)


def _counts(n: int) -> dict[str, int]:
    counts = {s: int(np.floor(SHARES[s] * n)) for s in SOURCES}
    counts["teacher"] += n - sum(counts.values())
    return counts


def _teacher_picks(demo: Demonstrations, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` rows of ``demo``, as evenly spread over its grasp types as ``n`` allows."""
    types = len(demo.grasp_names)
    per = [n // types + (k < n % types) for k in range(types)]
    return np.concatenate([rng.choice(np.flatnonzero(demo.labels == k), per[k], replace=False) for k in range(types)])


def _perturbed(obj_p_hand: np.ndarray, obj_q_hand: np.ndarray,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Half shifted by 5–40 mm, half turned by 5–30° about a hand-frame axis; also the size of
    each perturbation (m or degrees)."""
    from scipy.spatial.transform import Rotation

    n = obj_p_hand.shape[0]
    shift = np.arange(n) < (n + 1) // 2
    size = np.where(shift, rng.uniform(*SHIFT_RANGE, n), rng.uniform(*TURN_RANGE, n))
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    obj_p_hand = obj_p_hand + np.where(shift[:, None], axis * size[:, None], 0.0)
    # the turn is about an axis of the hand frame, so it multiplies on the right
    hand_R_turned = Rotation.from_rotvec(np.where(shift[:, None], 0.0, axis * np.deg2rad(size)[:, None]))
    obj_q_hand = (Rotation.from_quat(obj_q_hand, scalar_first=True) * hand_R_turned).as_quat(scalar_first=True)
    return obj_p_hand, obj_q_hand, size


def _fitted_sample(demo: Demonstrations, offset: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    from graspaff.mixture import AffordanceMixture

    model = AffordanceMixture(
        n_watson=demo.kinds.count("watson"), n_girdle=demo.kinds.count("girdle"), offset=offset,
        fixed_offset=demo.fixed_offset, n_init=FIT_ATTEMPTS, max_iter=20, random_state=seed,
    ).fit(demo.obj_p_hand, demo.obj_q_hand)
    obj_p_hand, obj_q_hand, _ = model.sample(n, random_state=seed + 1)
    return obj_p_hand, obj_q_hand


def posture_mix(object_name: str, n: int, seed: int) -> dict[str, np.ndarray]:
    """The ``n`` postures of one object: ``obj_p_hand``, ``obj_q_hand``, ``synergy``,
    ``source`` (a name of :data:`SOURCES`) and ``perturbation`` (m or degrees; 0 unperturbed)."""
    from sim.floor import sample_postures
    from sim.teacher import demonstrate

    counts = _counts(n)
    rng = np.random.default_rng(seed)
    clean = demonstrate(object_name, 200, noise=False, seed=seed)
    noisy = demonstrate(object_name, None, noise=True, seed=seed + 1)
    parts = {}
    pick = _teacher_picks(clean, counts["teacher"], rng)
    parts["teacher"] = (clean.obj_p_hand_true[pick], clean.obj_q_hand_true[pick],
                        np.array([clean.synergies[k] for k in clean.labels[pick]]), np.zeros(pick.size))
    pick = _teacher_picks(noisy, counts["teacher_noisy"], rng)
    parts["teacher_noisy"] = (noisy.obj_p_hand[pick], noisy.obj_q_hand[pick], None, np.zeros(pick.size))
    for source in ("learned", "fixed"):
        p, q = _fitted_sample(noisy, source, counts[source], seed + 2 + (source == "fixed"))
        parts[source] = (p, q, None, np.zeros(counts[source]))
    pick = _teacher_picks(clean, counts["perturbed"], rng)
    p, q, size = _perturbed(clean.obj_p_hand_true[pick], clean.obj_q_hand_true[pick], rng)
    parts["perturbed"] = (p, q, None, size)
    p, q = sample_postures(object_name, max(counts["random"], 1), rng)
    parts["random"] = (p[: counts["random"]], q[: counts["random"]], None, np.zeros(counts["random"]))
    out = {key: [] for key in ("obj_p_hand", "obj_q_hand", "synergy", "source", "perturbation")}
    for source in SOURCES:
        p, q, synergy, size = parts[source]
        out["obj_p_hand"].append(p)
        out["obj_q_hand"].append(q)
        out["synergy"].append(np.full(p.shape[0], "auto") if synergy is None else synergy)
        out["source"].append(np.full(p.shape[0], source))
        out["perturbation"].append(size)
    mix = {key: np.concatenate(v) for key, v in out.items()}
    mix["obj_q_hand"] /= np.linalg.norm(mix["obj_q_hand"], axis=1, keepdims=True)
    mix["synergy"] = mix["synergy"].astype(str)
    mix["source"] = mix["source"].astype(str)
    return mix


def load_or_make_mix(out: str | os.PathLike, object_name: str, n: int, seed: int) -> dict[str, np.ndarray]:
    """The posture mix kept in ``out/mix-OBJECT.npz`` if it was drawn with this ``n`` and
    ``seed``, else a new one (:func:`posture_mix`), kept there."""
    path = Path(out) / f"mix-{object_name}.npz"
    if path.exists():
        with np.load(path, allow_pickle=False) as z:
            mix = {k: z[k] for k in z.files if k != "meta"}
            meta = json.loads(str(z["meta"]))
        if meta == {"n": n, "seed": seed}:
            return mix
    mix = posture_mix(object_name, n, seed)
    buf = io.BytesIO()
    np.savez(buf, meta=json.dumps({"n": n, "seed": seed}), **mix)
    atomic_write_bytes(path, buf.getvalue())
    return mix


def results_cache(out: str | os.PathLike) -> ContentCache:
    """The grasp-test results kept in ``out``: ``results-OBJECT-KEY.json``."""
    return ContentCache(Path(out), RESULTS_FORMAT)


def grasp_test_results(out: str | os.PathLike, object_name: str, mix: Mapping[str, np.ndarray],
                       grasp_protocol: GraspProtocol, n_threads: int | None = None,
                       record: bool = False) -> tuple[GraspResults, float, float]:
    """The grasp protocol's results on the mix, with the CPU and wall seconds they took; with
    ``record`` every trial's motion too (``sim.results.TrialRecord``).

    Taken from ``out`` (:func:`results_cache`) when they were computed from the same postures,
    grasp protocol, code and library versions; else computed and kept there.
    """
    from sim.grasp_test import evaluate_postures
    from sim.results import GraspResults

    cache = results_cache(out)
    name = f"results-{object_name}"
    inputs = {"postures": arrays_hash(mix), "grasp_protocol": dataclasses.asdict(grasp_protocol),
              "code": code_hash(), "versions": library_versions()}
    if record:  # only then, so that the results kept without records stay found
        inputs["record"] = True
    stored = cache.get(name, inputs)
    if stored is not None:
        return GraspResults.from_dict(stored["results"]), stored["cpu_s"], stored["wall_s"]
    wall, cpu = time.perf_counter(), time.process_time()
    res = evaluate_postures(object_name, mix["obj_p_hand"], mix["obj_q_hand"], synergy=list(mix["synergy"]),
                            grasp_protocol=grasp_protocol, n_threads=n_threads, record=record)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    cache.put(name, inputs, {"cpu_s": cpu, "wall_s": wall, "results": json.loads(res.to_json())})
    return res, cpu, wall


def agreement(sources: Mapping[str, np.ndarray], reference: Mapping[str, GraspResults],
              candidate: Mapping[str, GraspResults],
              criteria: Mapping[str, float] = CRITERIA) -> dict[str, Any]:
    """Agreement of two grasp protocols' verdicts and the criteria.

    Parameters
    ----------
    sources : dict object -> (N,) str
        The source of each posture.
    reference, candidate : dict object -> sim.results.GraspResults
        Each grasp protocol's results on the same postures.
    criteria : dict
        Bounds (a fraction each) on ``overall`` and ``per_object`` agreement and on the
        ``object_success_gap`` and per-source ``success_gap``; a bound left out is not checked
        (:data:`CRITERIA`, :data:`CONVERGENCE_CRITERIA`).

    Raises
    ------
    ValueError
        For a bound of another name (``criteria``).
    """
    unknown = set(criteria) - set(CRITERIA)
    if unknown:
        raise ValueError(f"criteria: unknown bounds {sorted(unknown)} (known: {sorted(CRITERIA)})")
    per_object, agree_all, n_all = {}, 0, 0
    failures = []
    for name, src in sources.items():
        ref, cand = reference[name], candidate[name]
        same = ref.success == cand.success
        agree_all += int(same.sum())
        n_all += same.size
        rows = {}
        for s in SOURCES:
            m = src == s
            if not m.any():
                continue
            gap = float(cand.success[m].mean() - ref.success[m].mean())
            rows[s] = {"n": int(m.sum()), "agreement": float(same[m].mean()),
                       "reference_success": float(ref.success[m].mean()),
                       "candidate_success": float(cand.success[m].mean()), "success_gap": gap}
            if "success_gap" in criteria and abs(gap) > criteria["success_gap"] + 1e-12:
                failures.append(f"{name}/{s}: success differs by {100 * gap:+.1f} points")
        gap = float(cand.success.mean() - ref.success.mean())
        if "object_success_gap" in criteria and abs(gap) > criteria["object_success_gap"] + 1e-12:
            failures.append(f"{name}: success differs by {100 * gap:+.1f} points")
        confusion = Counter(zip(ref.reason.tolist(), cand.reason.tolist()))
        per_object[name] = {
            "n": int(same.size), "agreement": float(same.mean()), "sources": rows,
            "reference_success": float(ref.success.mean()), "candidate_success": float(cand.success.mean()),
            "success_gap": gap,
            "reasons": {f"{a} -> {b}": c for (a, b), c in sorted(confusion.items())},
        }
        if same.mean() < criteria.get("per_object", 0.0):
            failures.append(f"{name}: agreement {100 * same.mean():.2f} % < {100 * criteria['per_object']:g} %")
    overall = agree_all / max(n_all, 1)
    if overall < criteria.get("overall", 0.0):
        failures.append(f"overall agreement {100 * overall:.2f} % < {100 * criteria['overall']:g} %")
    return {"n": n_all, "agreement": overall, "objects": per_object, "criteria": criteria,
            "failures": failures, "passed": not failures}


def phase_divergence(reference: GraspResults, candidate: GraspResults) -> dict[str, Any]:
    """Where two tests of the same postures part: per phase, how far apart the object is in the
    two runs' records.

    For each trial, the distance (mm) between the object's origins in the hand frame and the
    angle (degrees) between its orientations, at the last recorded sample of the close, grip,
    release and settle, and the largest over the six pushes (their samples paired in order, as
    far as both ran). A trial a phase did not reach in both runs has NaN there.

    Returns
    -------
    dict
        ``phases`` (names), ``mm`` and ``deg`` (per phase: ``median``, ``p90``, ``over``, the
        trials more than :data:`APART` mm or degrees apart, and ``flipped``, the median over the
        trials whose verdict differs, NaN when none does), ``n`` and ``n_flipped``.

    Raises
    ------
    ValueError
        When either results lack their records (run with ``record=True``) or their sizes differ.
    """
    from sim.grasp_protocol import PHASES, PUSH_PHASES

    if reference.records is None or candidate.records is None:
        raise ValueError("phase_divergence needs the trials' records: run both tests with record=True")
    if len(reference.records) != len(candidate.records):
        raise ValueError(f"phase_divergence: {len(reference.records)} reference trials against "
                         f"{len(candidate.records)} candidate trials")
    names = [*PHASES[: len(PHASES) - len(PUSH_PHASES)], "pushes"]
    apart = np.full((2, len(reference.records), len(names)), np.nan)
    for i, (a, b) in enumerate(zip(reference.records, candidate.records)):
        for j, phase in enumerate(PHASES):
            ia, ib = np.flatnonzero(a.phase == phase), np.flatnonzero(b.phase == phase)
            if phase in PUSH_PHASES:
                ia, ib = ia[: min(ia.size, ib.size)], ib[: min(ia.size, ib.size)]
            else:
                ia, ib = ia[-1:], ib[-1:]
            if not ia.size:
                continue
            mm = 1000.0 * np.linalg.norm(a.hand_p_obj[ia] - b.hand_p_obj[ib], axis=1).max()
            dots = np.abs(np.sum(a.hand_q_obj[ia] * b.hand_q_obj[ib], axis=1))
            deg = np.degrees(2.0 * np.arccos(np.clip(dots, 0.0, 1.0))).max()
            k = len(names) - 1 if phase in PUSH_PHASES else j
            apart[:, i, k] = np.fmax(apart[:, i, k], (mm, deg))
    flipped = reference.success != candidate.success

    def spread(x: np.ndarray) -> dict[str, list[float]]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a phase no trial reached: NaN
            return {"median": np.nanmedian(x, axis=0).tolist(), "p90": np.nanpercentile(x, 90, axis=0).tolist(),
                    "over": (x > APART).sum(axis=0).tolist(),
                    "flipped": (np.nanmedian(x[flipped], axis=0) if flipped.any()
                                else np.full(len(names), np.nan)).tolist()}

    return {"phases": names, "mm": spread(apart[0]), "deg": spread(apart[1]), "n": int(flipped.size),
            "n_flipped": int(flipped.sum())}


def _mm_deg(mm: float | None, deg: float | None, digits: int) -> str:
    """``"1.23 mm, 0.45°"``; ``"–"`` where nothing was measured (NaN, or None as JSON keeps it)."""
    if mm is None or deg is None or not (np.isfinite(mm) and np.isfinite(deg)):
        return "–"
    return f"{mm:.{digits}f} mm, {deg:.{min(digits, 2)}f}°"


def _divergence_lines(divergence: Mapping[str, dict[str, Any]]) -> list[str]:
    lines = ["Where the two tests part (`phase_divergence`): how far apart the object is at the end of each "
             f"phase, mm and degrees, median and 90th percentile over the trials, the trials more than {APART:g} mm "
             f"or {APART:g}° apart, and the median over the trials whose verdict differs:", "",
             f"| object | phase | median | 90th percentile | over {APART:g} mm / {APART:g}° | median, verdict differs |",
             "| --- | --- | --- | --- | --- | --- |"]
    for name, d in divergence.items():
        mm, deg = d["mm"], d["deg"]
        for j, phase in enumerate(d["phases"]):
            flipped = _mm_deg(mm["flipped"][j], deg["flipped"][j], 2)
            flipped += f" ({d['n_flipped']})" if flipped != "–" else ""
            lines.append(f"| {name} | {phase} | {_mm_deg(mm['median'][j], deg['median'][j], 3)} "
                         f"| {_mm_deg(mm['p90'][j], deg['p90'][j], 2)} | {mm['over'][j]}, {deg['over'][j]} | {flipped} |")
    return [*lines, ""]


def markdown(summary: dict[str, Any]) -> str:
    """The agreement tables of a :func:`measure` summary: per object and source, then the
    confusion of the failure reasons per object, then the criteria."""
    lines = [f"Candidate `{summary['candidate']}` against `{summary['reference']}`: "
             f"{summary['n']} postures, agreement {100 * summary['agreement']:.2f} %; "
             f"CPU {summary['cpu_s']['candidate']:.0f} s against {summary['cpu_s']['reference']:.0f} s "
             f"({summary['cpu_s']['reference'] / max(summary['cpu_s']['candidate'], 1e-9):.2f} x).", "",
             "| object | source | n | agreement | reference success | candidate success |",
             "| --- | --- | --- | --- | --- | --- |"]
    for name, o in summary["objects"].items():
        for s, r in o["sources"].items():
            lines.append(f"| {name} | {s} | {r['n']} | {100 * r['agreement']:.1f} % | {r['reference_success']:.3f} "
                         f"| {r['candidate_success']:.3f} |")
        lines.append(f"| {name} | **all** | {o['n']} | **{100 * o['agreement']:.2f} %** "
                     f"| **{o['reference_success']:.3f}** | **{o['candidate_success']:.3f}** |")
    lines += ["", "Verdicts and failure reasons, reference (rows) against candidate (columns):", ""]
    for name, o in summary["objects"].items():
        pairs = {tuple(k.split(" -> ")): c for k, c in o["reasons"].items()}
        names = sorted({r for pair in pairs for r in pair}, key=lambda r: (r != "ok", r))
        lines += [f"| {name} | " + " | ".join(names) + " |", "| --- |" + " --- |" * len(names)]
        lines += [f"| {a} | " + " | ".join(str(pairs.get((a, b), 0)) for b in names) + " |" for a in names]
        lines.append("")
    if "divergence" in summary:
        lines += _divergence_lines(summary["divergence"])
    lines += ["Criteria: " + ("all met." if summary["passed"] else "NOT met: " + "; ".join(summary["failures"]))]
    return "\n".join(lines) + "\n"


def add_mix_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags that choose a mix and where its runs go: ``--objects``, ``--n``, ``--seed``,
    ``--threads``, ``--out`` (``scripts/verdict_agreement.py`` and the scripts built on it)."""
    from graspaff.pipeline.arguments import object_list
    from sim.objects import OBJECTS

    parser.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...",
                        help="objects, comma separated (default: all)")
    parser.add_argument("--n", type=_postures_per_object, default=800, help="postures per object (default 800)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--out", type=Path, required=True)


def _postures_per_object(text: str) -> int:
    n = int(text)
    if n < len(SOURCES):
        raise argparse.ArgumentTypeError(f"at least {len(SOURCES)} postures per object, got {n}")
    return n


def measure(out: str | os.PathLike, objects: Sequence[str], n: int, seed: int,
            reference: tuple[str, GraspProtocol], candidate: tuple[str, GraspProtocol],
            n_threads: int | None = None, criteria: Mapping[str, float] = CRITERIA,
            record: bool = False) -> dict[str, Any]:
    """Run both grasp protocols on every object's mix and write the summary into ``out``.

    Parameters
    ----------
    out : path-like
        The folder of every stage's file (created).
    objects : sequence of str
        Names of ``sim.objects.OBJECTS``.
    n, seed : int
        Postures per object (at least ``len(SOURCES)``) and the mix's seed.
    reference, candidate : (label, sim.grasp_protocol.GraspProtocol)
        The two grasp protocols and the names the summary gives them
        (``sim.grasp_protocol.parse_protocol``).
    n_threads : int, optional
        Grasp-test threads (default: all CPUs).
    criteria : dict
        The bounds :func:`agreement` checks (default :data:`CRITERIA`).
    record : bool
        Keep every trial's motion and add ``divergence``, per object :func:`phase_divergence`
        (about 65 kB of results per trial).

    Returns
    -------
    dict
        :func:`agreement` with ``candidate``, ``reference`` (the labels), ``cpu_s`` (per role),
        ``protocols`` (each role's fields), ``versions`` and with ``record`` ``divergence``; also in ``out/agreement.json``, and
        :func:`markdown` of it in ``out/agreement.md``. Every object's line goes to stderr.
    """
    if n < len(SOURCES):
        raise ValueError(f"n: at least {len(SOURCES)} postures per object, got {n}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    protocols = {"reference": reference, "candidate": candidate}
    sources, results = {}, {"reference": {}, "candidate": {}}
    cpu = {"reference": 0.0, "candidate": 0.0}
    for name in objects:
        mix = load_or_make_mix(out, name, n, seed)
        sources[name] = mix["source"]
        for role, (label, grasp_protocol) in protocols.items():
            res, cpu_s, wall_s = grasp_test_results(out, name, mix, grasp_protocol, n_threads, record)
            results[role][name] = res
            cpu[role] += cpu_s
            print(f"{name}: {label}: {int(res.success.sum())}/{res.success.size} ok, {cpu_s:.0f} s CPU, "
                  f"{wall_s:.0f} s wall", file=sys.stderr, flush=True)
    summary = agreement(sources, results["reference"], results["candidate"], criteria)
    summary.update(candidate=candidate[0], reference=reference[0], cpu_s=cpu,
                   protocols={role: dataclasses.asdict(p) for role, (_, p) in protocols.items()},
                   versions=library_versions())
    if record:
        summary["divergence"] = {name: phase_divergence(results["reference"][name], results["candidate"][name])
                                 for name in objects}
    atomic_write_json(out / "agreement.json", summary)
    atomic_write_text(out / "agreement.md", markdown(summary))
    return summary
