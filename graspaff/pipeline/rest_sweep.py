"""Sweep of the rest criterion that ends a decided push, on the verdict-agreement mix
(``scripts/rest_sweep.py`` is its command line; docs/sim.md, "Ending a push that is decided").

The reference grasp protocol runs once per object on the kept mix of
:mod:`graspaff.pipeline.verdict_agreement`, recording the object's pose at every push step
(:func:`load_or_record` keeps per push the steps' increments and the motion from placement in
``steps-OBJECT.npz``; a rerun reuses them). Every candidate rest criterion is then applied to
those records by :func:`sim.rest.rest_stops`, the function the grasp test itself uses
(:func:`judge`), and judged against the reference run to its end (:func:`sweep`): verdict
agreement, the success fraction's change per object, and the push steps left. Contacts are not
recorded: a push ended early is assumed to keep the contacts of its end (the confirming run,
``scripts/verdict_agreement.py --candidate``, counts them). :func:`edge_postures` picks, for each
weakening of :data:`WEAKENINGS`, the first posture whose verdict the default protocol's criterion
gets right and the weakened one gets wrong (``tests/sim/fixtures/rest_edges.json``).
"""

from __future__ import annotations

import dataclasses
import io
import itertools
from pathlib import Path

import numpy as np

from graspaff.files import atomic_write_bytes
from sim.grading import GRADED, beyond_limits, worst_motion
from sim.grasp_protocol import DEFAULT_PROTOCOL, PUSH_PHASES, REFERENCE_PROTOCOL, GraspProtocol, PhaseSteps
from sim.grasp_test import evaluate_postures
from sim.kinematics import motion_from
from sim.rest import rest_stops, step_increments
from sim.scene import load_scene

CHUNK = 100  # postures per recorded run: bounds the memory of the every-step records
WEAKENINGS = {
    "rest_time": {"rest_time": 0.5},
    "rest_margin": {"rest_margin": 1.0 / DEFAULT_PROTOCOL.rest_margin},
    "rest_turn_rate": {"rest_turn_rate": 2.0},
    "rest_speed and rest_turn_rate": {"rest_speed": 2.0, "rest_turn_rate": 2.0},
}
"""Factors on the default protocol's rest criterion. On the mix of the test before issue 20 each
let some verdict flip (the pair at 1.5 times); on the test of issue 20, whose followed grip holds
a resting grasp still, only the pair doubled does (docs/sim.md, "Ending a push that is decided"),
and the other levers are pinned by the rest criterion's own tests (tests/sim/test_rest.py)."""


def record_step(obj: str) -> float:
    """The time step (s) of the records of ``obj``: the reference protocol's on its scene, one
    sample per step."""
    return REFERENCE_PROTOCOL.step_on(load_scene(obj).model.opt.timestep, obj)


def _records(obj: str, mix: dict[str, np.ndarray], n_threads: int | None) -> dict[str, np.ndarray]:
    """Per posture the reference's reason and settle motion, and per push and step the
    increments (``moved``, ``turned``) and the motion from placement (``displacement``,
    ``rotation``); NaN for a push that did not run."""
    scene = load_scene(obj)
    dt = record_step(obj)
    recording = dataclasses.replace(REFERENCE_PROTOCOL, record_rate=1.0 / dt)
    steps = PhaseSteps.of(recording, dt)
    n = mix["obj_p_hand"].shape[0]
    arrays = {k: np.full((n, len(PUSH_PHASES), steps.push), np.nan) for k in ("moved", "turned", "displacement",
                                                                             "rotation")}  # fmt: skip
    reason, settle = np.empty(n, dtype="<U16"), np.full((n, 2), np.nan)
    for first in range(0, n, CHUNK):
        rows = slice(first, min(first + CHUNK, n))
        res = evaluate_postures(obj, mix["obj_p_hand"][rows], mix["obj_q_hand"][rows], synergy=list(mix["synergy"][rows]),
                                grasp_protocol=recording, record=True, n_threads=n_threads)  # fmt: skip
        reason[rows] = res.reason
        settle[rows] = np.stack([res.settle_displacement, res.settle_rotation], axis=1)
        for i, record in zip(range(rows.start, rows.stop), res.records):
            pose = np.concatenate([record.hand_p_obj, record.hand_q_obj], axis=1)
            at_settle = np.flatnonzero(record.phase == "settle")
            if res.reason[i - first] not in GRADED or at_settle.size == 0:
                continue
            for d, phase in enumerate(PUSH_PHASES):
                push = pose[record.phase == phase]
                (moved,), (turned,) = step_increments(scene, pose[at_settle[-1]][None], push[None])
                arrays["moved"][i, d], arrays["turned"][i, d] = moved, turned
                arrays["displacement"][i, d], arrays["rotation"][i, d] = motion_from(scene, pose[0], push)
    return {"reason": reason, "settle": settle, **arrays}


def load_or_record(out: Path, obj: str, mix: dict[str, np.ndarray], n_threads: int | None) -> dict[str, np.ndarray]:
    """The records of :func:`_records` kept in ``out/steps-OBJECT.npz``, made there when missing."""
    path = out / f"steps-{obj}.npz"
    if path.exists():
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    arrays = _records(obj, mix, n_threads)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())
    return arrays


def judge(arrays: dict[str, np.ndarray], grasp_protocol: GraspProtocol, dt: float) -> dict[str, np.ndarray]:
    """Verdicts and push steps of the records ``arrays`` (:func:`load_or_record`) with their
    pushes ended by ``grasp_protocol``'s rest criterion, judged on its limits."""
    steps = PhaseSteps.of(grasp_protocol, dt)
    n, n6, t = arrays["moved"].shape
    flat = {k: arrays[k].reshape(n * n6, t) for k in ("moved", "turned", "displacement", "rotation")}
    kept, _, _ = rest_stops(flat["moved"], flat["turned"], flat["displacement"], flat["rotation"],
                            np.zeros(n * n6, dtype=np.int64), 0, steps, grasp_protocol, dt)  # fmt: skip
    kept = kept.reshape(n, n6)
    upto = np.arange(t)[None, None, :] < kept[:, :, None]
    push_motion = np.stack([np.where(upto, arrays[k], -np.inf).max(axis=2) for k in ("displacement", "rotation")],
                           axis=-1)  # fmt: skip
    worst = worst_motion(arrays["settle"], push_motion, grasp_protocol)
    judged = np.isin(arrays["reason"], GRADED)
    reason = arrays["reason"].copy()
    for i in np.flatnonzero(judged):
        if beyond_limits(worst[i], grasp_protocol):
            reason[i] = "slip"
        elif reason[i] == "slip":
            reason[i] = "ok"
    return {"reason": reason, "kept": np.where(judged[:, None], kept, 0)}


def criterion(rest_speed: float, rest_turn_rate: float, rest_time: float, rest_margin: float) -> GraspProtocol:
    """The reference protocol with its pushes ended by this rest criterion."""
    return dataclasses.replace(REFERENCE_PROTOCOL, stop_at_rest=True, rest_speed=rest_speed,
                               rest_turn_rate=rest_turn_rate, rest_time=rest_time, rest_margin=rest_margin)


def edge_postures(data: dict[str, dict[str, np.ndarray]], mixes: dict[str, dict[str, np.ndarray]],
                  dt: float) -> list[dict]:
    """Per weakening of :data:`WEAKENINGS` the first posture (objects in order) the default's
    criterion judges as the reference does and the weakened one does not."""
    right = {obj: judge(arrays, DEFAULT_PROTOCOL, dt)["reason"] == arrays["reason"] for obj, arrays in data.items()}
    edges = []
    for lever, factors in WEAKENINGS.items():
        weakened = {field: getattr(DEFAULT_PROTOCOL, field) * f for field, f in factors.items()}
        for obj, arrays in data.items():
            wrong = judge(arrays, dataclasses.replace(DEFAULT_PROTOCOL, **weakened), dt)["reason"]
            flips = np.flatnonzero(right[obj] & (wrong != arrays["reason"]))
            if flips.size:
                i = int(flips[0])
                edges.append({"lever": lever, "object": obj, "index": i, "weakened": weakened,
                              "obj_p_hand": mixes[obj]["obj_p_hand"][i].tolist(),
                              "obj_q_hand": mixes[obj]["obj_q_hand"][i].tolist(),
                              "synergy": str(mixes[obj]["synergy"][i]), "reason": str(arrays["reason"][i]),
                              "weakened_reason": str(wrong[i])})
                break
    return edges


def sweep(data: dict[str, dict[str, np.ndarray]], rates: list[tuple[float, float]], rest_times: list[float],
          margins: list[float], dt: float) -> tuple[list[dict], list[str]]:
    """Every criterion of the grid (rest speed and turn rate pairs x rest times x margins)
    against the records ``data`` (object -> :func:`load_or_record`): one row per criterion and the
    lines of its table."""
    lines = ["| rest speed (mm/s) | turn rate (rad/s) | rest (s) | margin | agreement | worst object | largest "
             "success change (points) | push steps run |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    rows = []
    for (speed, turn), rest_time, margin in itertools.product(rates, rest_times, margins):
        same = n = steps_left = steps_all = 0
        per_object = {}
        for obj, arrays in data.items():
            verdict = judge(arrays, criterion(speed, turn, rest_time, margin), dt)
            ref_ok, cand_ok = arrays["reason"] == "ok", verdict["reason"] == "ok"
            run = np.isin(arrays["reason"], GRADED)
            per_object[obj] = {"agreement": float((ref_ok == cand_ok).mean()),
                               "success_change": float(cand_ok.mean() - ref_ok.mean()),
                               "flips": int((ref_ok != cand_ok).sum())}
            same += int((ref_ok == cand_ok).sum())
            n += ref_ok.size
            steps_left += int(verdict["kept"].sum())
            steps_all += int(run.sum()) * arrays["moved"].shape[1] * arrays["moved"].shape[2]
        worst = min(per_object, key=lambda o: per_object[o]["agreement"])
        change = max((per_object[o]["success_change"] for o in per_object), key=abs)
        rows.append({"rest_speed": speed, "rest_turn_rate": turn, "rest_time": rest_time, "rest_margin": margin,
                     "agreement": same / n, "push_steps_left": steps_left / steps_all, "objects": per_object})
        lines.append(f"| {1000 * speed:g} | {turn:g} | {rest_time:g} | {margin:g} | {100 * same / n:.2f} % | {worst} "
                     f"{100 * per_object[worst]['agreement']:.2f} % | {100 * change:+.2f} | "
                     f"{100 * steps_left / steps_all:.1f} % |")
    return rows, lines
