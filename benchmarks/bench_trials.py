"""Benchmark of the batched grasp test on the hammer scene, per hand (not a test).

Measures, in one run and for each hand of ``--hands`` (default the human-like hand and the
Shadow hand), on that hand's hammer scene:

* trials per second of ``sim.evaluate_postures`` at 1 and 2 rollout threads;
* the harness overhead: its 1-thread wall time divided by the time of a bare Python loop of
  ``mujoco.mj_step`` that simulates the same trials (same model, same initial states, same
  controls, same total number of steps) on one ``MjData``. The bare loop replays
  ``FORMER_PROTOCOL`` (close + settle, then six 1 s pushes = 3500 steps of 2 ms), whose controls
  are fixed in advance, from the grasp test's own state and control builders (``sim.controls``);
* the default protocol's cost per simulated step relative to that bare loop, at 1 and 2
  threads (its grip uses one model per trial, its pushes start from targets read after the
  settle and end once decided, which a bare loop would have to rebuild, so it is compared per
  step it simulated).

Every ratio is against the bare loop of the same hand, measured in the same run. Then, for the
human-like hand at the default settings, what a user can compare on their own machine: trials
per second per core of holding and of failing postures, and the cost (postures, seconds) of one
model's physical judgement (``--judgement-samples``, the experiment's 500 samples back).

The postures are the hammer's known-good fixtures (half precision, half power), the same for
every hand (all hands share the project's hand frame). They are known-good for the human-like
hand, so there every trial passes (and the benchmark fails if one does not); under the former
protocol every one runs all its steps, under the default its pushes end once decided. Another
hand may reject some at placement (``penetration``: nothing simulated), drop or miss the object
(``no_contact``: close and settle only), or slip; the bare loop then replays exactly the steps
the grasp test simulated for each trial under the former protocol (read from an untimed run's
verdicts and checked against the steps that run simulated, counted at ``mujoco.rollout``), and
the default protocol's steps are counted in an untimed run of it. The verdicts are printed with
each hand's figures. Usage::

    .venv/bin/python benchmarks/bench_trials.py [--trials 48] [--repeats 2] [--hands human,shadow] [--out bench.json]

(``--trials 2 --repeats 1`` for a quick run.)
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import json
import os
import platform
import time
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from graspaff.files import atomic_write_json
from sim import evaluate_postures
from sim.controls import STATE_SPEC, closing_targets, hold_control, initial_states, push_control, release_control
from sim.grasp_protocol import DEFAULT_PROTOCOL, FORMER_PROTOCOL, PUSH_PHASES, GraspProtocol, PhaseSteps
from sim.hand_contract import get_hand
from sim.results import GraspResults
from sim.scene import load_scene

REPO = Path(__file__).resolve().parent.parent
FIXTURE = REPO / "tests" / "sim" / "fixtures" / "known_good" / "hammer.json"
JUDGED_MODEL = REPO / "docs" / "results" / "hands" / "models" / "hammer.json"
"""The full study's run-0 learned model of the hammer (regenerated, docs/results/hands/README.md)."""
KNOWN_GOOD_HAND = "human"
"""The hand the fixtures are known-good for: every one of its trials must pass."""


def _postures(n: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
    data = json.loads(FIXTURE.read_text())["postures"]
    idx = np.arange(n) % len(data)
    p = np.array([data[i]["obj_p_hand"] for i in idx], dtype=float)
    q = np.array([data[i]["obj_q_hand"] for i in idx], dtype=float)
    return p, q / np.linalg.norm(q, axis=1, keepdims=True), [data[i]["synergy"] for i in idx]


@contextlib.contextmanager
def _counting_steps() -> Iterator[list[int]]:
    """Count the steps ``mujoco.rollout`` simulates inside the block (trajectories x nstep of
    every call): ``[total]``, filled in as it runs. For untimed runs only."""
    count = [0]
    original = rollout.Rollout.rollout

    def counted(self, model, data, initial_state, *args, **kwargs):
        nstep = kwargs.get("nstep")
        if nstep is None:
            raise RuntimeError("the step count assumes every rollout is given nstep")
        count[0] += np.atleast_2d(initial_state).shape[0] * int(nstep)
        return original(self, model, data, initial_state, *args, **kwargs)

    rollout.Rollout.rollout = counted
    try:
        yield count
    finally:
        rollout.Rollout.rollout = original


def _run(hand: str, p: np.ndarray, q: np.ndarray, synergy: list[str], n_threads: int,
         grasp_protocol: GraspProtocol) -> tuple[float, GraspResults]:  # fmt: skip
    t0 = time.perf_counter()
    res = evaluate_postures("hammer", p, q, synergy=synergy, n_threads=n_threads, grasp_protocol=grasp_protocol,
                            hand=hand)  # fmt: skip
    return time.perf_counter() - t0, res


def counted_run(hand: str, p: np.ndarray, q: np.ndarray, synergy: list[str],
                grasp_protocol: GraspProtocol) -> tuple[GraspResults, int]:  # fmt: skip
    """Untimed run of the grasp test: its results and the number of steps it simulated."""
    with _counting_steps() as count:
        _, res = _run(hand, p, q, synergy, 2, grasp_protocol)
    return res, count[0]


def former_plan(res: GraspResults) -> tuple[np.ndarray, np.ndarray]:
    """Per trial of a ``FORMER_PROTOCOL`` run, whether it simulated the close + settle and
    whether it simulated the six pushes (that protocol stops no trial within a phase: the close
    and settle are one rollout and each push is one).

    A trial rejected at placement simulates nothing; one that went unstable in the close +
    settle (no contacts read) or touched too little after it simulates no push."""
    reason = np.asarray(res.reason)
    closes = reason != "penetration"
    unstable_early = (reason == "unstable") & np.array([len(c) == 0 for c in res.contact_set])
    pushes = closes & (reason != "no_contact") & ~unstable_early
    return closes, pushes


def bare_loop(hand: str, p: np.ndarray, q: np.ndarray, synergy: list[str],
              closes: np.ndarray, pushes: np.ndarray) -> tuple[float, int]:  # fmt: skip
    """Seconds spent in ``mj_step`` for the same trials on ``hand``'s scene, and the number of
    steps: the close + settle of the trials ``closes``, the pushes of the trials ``pushes``."""
    scene = load_scene("hammer", hand)
    model = scene.model
    data = mujoco.MjData(model)
    init = initial_states(scene, p, q, data)
    after = np.empty(mujoco.mj_stateSize(model, STATE_SPEC))
    grasp_protocol = FORMER_PROTOCOL
    n = PhaseSteps.of(grasp_protocol, model.opt.timestep)
    steps = 0
    elapsed = 0.0

    def apply(control: np.ndarray) -> None:
        data.ctrl[:] = control[: model.nu]
        data.eq_active[:] = control[model.nu : model.nu + model.neq]
        data.mocap_pos[0] = control[-7:-4]
        data.mocap_quat[0] = control[-4:]

    def run(controls: np.ndarray) -> float:
        """Seconds of mj_step for one step per control row."""
        total = 0.0
        for control in controls:
            apply(control)
            t0 = time.perf_counter()
            mujoco.mj_step(model, data)
            total += time.perf_counter() - t0
        return total

    for i in range(p.shape[0]):
        if not closes[i]:
            continue
        targets = closing_targets(scene, synergy[i])
        held = hold_control(scene, targets, 1.0, p[i], q[i], grasp_protocol.release)
        mujoco.mj_resetData(model, data)
        mujoco.mj_setState(model, data, init[i], STATE_SPEC)
        apply(held)
        t0 = time.perf_counter()
        for _ in range(n.close):
            mujoco.mj_step(model, data)
        elapsed += time.perf_counter() - t0
        release = release_control(scene, targets, p[i], q[i], n, grasp_protocol.release)
        elapsed += run(release)
        mujoco.mj_getState(model, data, after, STATE_SPEC)
        steps += n.close + release.shape[0]
        if not pushes[i]:
            continue
        for control in push_control(scene, targets, p[i], q[i], grasp_protocol.push_load):
            mujoco.mj_resetData(model, data)
            mujoco.mj_setState(model, data, after, STATE_SPEC)
            apply(control)
            t0 = time.perf_counter()
            for _ in range(n.push):
                mujoco.mj_step(model, data)
            elapsed += time.perf_counter() - t0
            steps += n.push
    return elapsed, steps


def harness(hand: str, p: np.ndarray, q: np.ndarray, synergy: list[str], n_threads: int,
            grasp_protocol: GraspProtocol, expected: np.ndarray) -> float:  # fmt: skip
    """Wall seconds of the grasp test; its verdicts must be ``expected`` (those of the untimed
    run whose steps the figures count)."""
    elapsed, res = _run(hand, p, q, synergy, n_threads, grasp_protocol)
    if not np.array_equal(res.reason, expected):
        raise RuntimeError(f"hand {hand}: verdicts differ from the untimed run's: {res.summary()}")
    return elapsed


def _ratio(a: float, b: float) -> float:
    return a / b if b else float("nan")


def _verdicts(res: GraspResults) -> str:
    return ", ".join(f"{n} {r}" for r, n in collections.Counter(res.reason.tolist()).most_common())


def measure(hand: str, p: np.ndarray, q: np.ndarray, syn: list[str], repeats: int) -> tuple[dict, list[str]]:
    """Figures and printed lines of one hand."""
    trials = p.shape[0]
    name = get_hand(hand).name
    load_scene("hammer", hand)  # compile outside the timings
    evaluate_postures("hammer", p[:2], q[:2], synergy=syn[:2], n_threads=1, hand=hand)  # warm-up
    former, former_steps = counted_run(hand, p, q, syn, FORMER_PROTOCOL)
    default, steps_p = counted_run(hand, p, q, syn, DEFAULT_PROTOCOL)
    if name == KNOWN_GOOD_HAND:
        if not former.success.all():
            raise RuntimeError(f"known-good postures failed: {former.summary()}")
        if not default.success.all():
            raise RuntimeError(f"known-good postures failed under the default protocol: {default.summary()}")
    # the default ends decided pushes: its cost is compared per step it simulated (counted at the
    # rollouts, so the steps of a segment run past a push's decision and dropped count too)
    n = default.meta["steps"]
    full_steps = trials * (n["close"] + n["grip"] + n["release"] + n["settle"] + len(PUSH_PHASES) * n["push"])
    closes, pushes = former_plan(former)

    runs = [bare_loop(hand, p, q, syn, closes, pushes) for _ in range(repeats)]
    bare, steps = min(runs)
    if any(s != former_steps for _, s in runs):
        raise RuntimeError(f"{name} hand: the bare loop ran {runs[0][1]} steps, the grasp test {former_steps}")
    t1 = min(harness(hand, p, q, syn, 1, FORMER_PROTOCOL, former.reason) for _ in range(repeats))
    t2 = min(harness(hand, p, q, syn, 2, FORMER_PROTOCOL, former.reason) for _ in range(repeats))
    tp = min(harness(hand, p, q, syn, 1, DEFAULT_PROTOCOL, default.reason) for _ in range(repeats))
    tp2 = min(harness(hand, p, q, syn, 2, DEFAULT_PROTOCOL, default.reason) for _ in range(repeats))

    step_cost = _ratio(_ratio(tp, steps_p), _ratio(bare, steps))
    figures = {
        "trials": trials,
        "steps": steps,
        "bare_mj_step_s": bare,
        "bare_steps_per_s": _ratio(steps, bare),
        "harness_1thread_s": t1,
        "harness_2thread_s": t2,
        "trials_per_s_1thread": trials / t1,
        "trials_per_s_2thread": trials / t2,
        "steps_per_s_1thread": steps / t1,
        "steps_per_s_2thread": steps / t2,
        "overhead_1thread": _ratio(t1, bare),
        "speedup_2thread": t1 / t2,
        "default_1thread_s": tp,
        "default_2thread_s": tp2,
        "default_steps": steps_p,
        "default_steps_of_all": steps_p / full_steps,
        "default_step_cost_vs_bare": step_cost,
        "default_speedup_2thread": tp / tp2,
        "verdicts_former": dict(collections.Counter(former.reason.tolist())),
        "verdicts_default": dict(collections.Counter(default.reason.tolist())),
    }
    # every trial runs all its steps (the known-good hand): as many per trial; else the total
    per_trial = f" x {steps // trials} steps" if closes.all() and pushes.all() else f", {steps} steps in all"
    lines = [
        f"hammer scene, {name} hand, {trials} trials{per_trial} (best of {repeats})",
        f"verdicts: former protocol {_verdicts(former)}; default protocol {_verdicts(default)}",
        f"{'':28s}{'wall s':>10s}{'trials/s':>10s}{'steps/s':>12s}",
        f"{'bare mj_step loop':28s}{bare:10.2f}{_ratio(trials, bare):10.2f}{_ratio(steps, bare):12.0f}",
        f"{'evaluate_postures 1 thread':28s}{t1:10.2f}{trials / t1:10.2f}{steps / t1:12.0f}",
        f"{'evaluate_postures 2 threads':28s}{t2:10.2f}{trials / t2:10.2f}{steps / t2:12.0f}",
        f"overhead (1 thread / bare) = {_ratio(t1, bare):.3f}  (required <= 1.25)",
        f"2-thread speed-up          = {t1 / t2:.3f}  (required >= 1.6)",
        f"default protocol: {tp:.2f} s (1 thread), {tp2:.2f} s (2 threads) for {steps_p} steps "
        f"({100 * steps_p / full_steps:.0f} % of the steps of every trial run to its end); "
        f"cost per step / bare = {step_cost:.3f}  (required <= 1.25), "
        f"2-thread speed-up = {tp / tp2:.3f}  (required >= 1.6)",
    ]
    return figures, lines


def judgement(trials: int, samples: int, repeats: int) -> tuple[dict, list[str]]:
    """What a user can compare: trials per second per core (1 rollout thread) of holding postures
    (the hammer's fixtures) and of failing ones (random postures of the floor: most touch nothing
    or start inside the object), and the cost of one model's physical judgement at the default
    settings: ``samples`` postures sampled from the full study's run-0 learned model of the
    hammer (:data:`JUDGED_MODEL`) through the default grasp protocol at 1 and 2 threads."""
    from graspaff.mixture import AffordanceMixture
    from sim.floor import sample_postures

    def best(p, q, synergy, n_threads) -> tuple[float, GraspResults]:
        runs = [_run("human", p, q, synergy, n_threads, DEFAULT_PROTOCOL) for _ in range(repeats)]
        return min(r[0] for r in runs), runs[0][1]

    hp, hq, hsyn = _postures(trials)
    fp, fq = sample_postures("hammer", trials, np.random.default_rng(0))
    model = AffordanceMixture.load(JUDGED_MODEL, object_name="hammer")
    mp, mq, _ = model.sample(samples, random_state=0)
    holding, _ = best(hp, hq, hsyn, 1)
    failing, failed = best(fp, fq, ["auto"] * trials, 1)
    one, judged = best(mp, mq, ["auto"] * samples, 1)
    two, _ = best(mp, mq, ["auto"] * samples, 2)
    figures = {"holding_trials_per_s_per_core": trials / holding, "failing_trials_per_s_per_core": trials / failing,
               "failing_verdicts": _verdicts(failed), "judgement_samples": samples,
               "judgement_seconds_1_thread": one, "judgement_seconds_2_threads": two,
               "judgement_successes": int(judged.success.sum())}
    lines = [f"throughput, human-like hand, default protocol, 1 rollout thread = one core (best of {repeats}):",
             f"  holding postures (hammer fixtures)   {trials / holding:8.2f} trials/s per core",
             f"  failing postures (random, {_verdicts(failed)})   {trials / failing:8.2f} trials/s per core",
             f"one model's judgement: {samples} postures sampled from {JUDGED_MODEL.relative_to(REPO)} "
             f"({int(judged.success.sum())} hold): {one:.1f} s on 1 thread, {two:.1f} s on 2 threads"]
    return figures, lines


def _hands(text: str) -> list[str]:
    names = [h.strip() for h in text.split(",")]
    if not names or any(not h for h in names):
        raise ValueError(f"--hands must be a comma-separated list of hands, got {text!r}")
    resolved = [get_hand(h).name for h in names]  # an unknown hand is refused here, naming the known ones
    if len(set(resolved)) != len(resolved):
        raise ValueError(f"--hands names a hand twice: {text!r}")
    return names


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=48)
    ap.add_argument("--repeats", type=int, default=2, help="best of this many runs per figure")
    ap.add_argument("--hands", default="human,shadow",
                    help="comma-separated hands (built-in names or hand folders), each measured against "
                         "its own bare loop (default: human,shadow)")  # fmt: skip
    ap.add_argument("--judgement-samples", type=int, default=500,
                    help="postures of the one-model judgement (the experiment's samples back; 0: skip it)")
    ap.add_argument("--out", type=Path, help="also write the figures as JSON (atomically)")
    args = ap.parse_args()
    if args.trials < 1 or args.repeats < 1 or args.judgement_samples < 0:
        raise ValueError("--trials and --repeats must be positive, --judgement-samples >= 0")
    hands = _hands(args.hands)
    p, q, syn = _postures(args.trials)
    for hand in hands:
        load_scene("hammer", hand)  # a hand whose model does not build is refused before any timing

    per_hand = {}
    for k, hand in enumerate(hands):
        figures, lines = measure(hand, p, q, syn, args.repeats)
        per_hand[get_hand(hand).name] = figures
        if k:
            print()
        print("\n".join(lines), flush=True)
    judged = None
    if args.judgement_samples:
        judged, lines = judgement(args.trials, args.judgement_samples, args.repeats)
        human = per_hand.get(get_hand("human").name)
        if human is not None:  # the bare loop of the same holding postures, measured above
            bare = human["trials"] / human["bare_mj_step_s"]
            lines.insert(2, f"  the bare mj_step loop of those       {bare:8.2f} trials/s per core "
                            f"({human['steps'] // human['trials']} steps each, the default protocol "
                            f"{human['default_steps'] // human['trials']})")
        print()
        print("\n".join(lines), flush=True)
    if args.out:
        atomic_write_json(args.out, {
            "trials": args.trials,
            "repeats": args.repeats,
            "hands": per_hand,
            "judgement": judged,
            "cpus": os.cpu_count(),
            "machine": platform.processor() or platform.machine(),
            "mujoco": mujoco.__version__,
        })  # fmt: skip


if __name__ == "__main__":
    main()
