"""Benchmark of the batched grasp test on the hammer scene (not a test).

Measures, in one run:

* trials per second of ``sim.evaluate_postures`` at 1 and 2 rollout threads;
* the harness overhead: its 1-thread wall time divided by the time of a bare Python loop of
  ``mujoco.mj_step`` that simulates the same trials (same model, same initial states, same
  controls, same total number of steps) on one ``MjData``. The bare loop replays
  ``FORMER_PROTOCOL`` (close + settle, then six 1 s pushes = 3500 steps of 2 ms), whose controls
  are fixed in advance, from the grasp test's own state and control builders (``sim.controls``);
* the default protocol's cost per simulated step relative to that bare loop, at 1 and 2
  threads (its grip uses one model per trial and its pushes start from targets read after the
  settle, which a bare loop would have to rebuild, so it is compared per step).

The postures are the hammer's known-good fixtures (half precision, half power), so every trial
runs all its steps. Usage::

    .venv/bin/python benchmarks/bench_trials.py [--trials 48] [--repeats 2] [--out bench.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import mujoco
import numpy as np

from graspaff.files import atomic_write_json
from sim import evaluate_postures
from sim.controls import STATE_SPEC, closing_targets, hold_control, initial_states, push_control, release_control
from sim.grasp_protocol import DEFAULT_PROTOCOL, FORMER_PROTOCOL, PhaseSteps
from sim.scene import load_scene

FIXTURE = Path(__file__).resolve().parent.parent / "tests" / "sim" / "fixtures" / "known_good" / "hammer.json"


def _postures(n: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
    data = json.loads(FIXTURE.read_text())["postures"]
    idx = np.arange(n) % len(data)
    p = np.array([data[i]["obj_p_hand"] for i in idx], dtype=float)
    q = np.array([data[i]["obj_q_hand"] for i in idx], dtype=float)
    return p, q / np.linalg.norm(q, axis=1, keepdims=True), [data[i]["synergy"] for i in idx]


def bare_loop(p: np.ndarray, q: np.ndarray, synergy: list[str]) -> tuple[float, int]:
    """Seconds spent in ``mj_step`` for the same trials, and the number of steps."""
    scene = load_scene("hammer")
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


def harness(p: np.ndarray, q: np.ndarray, synergy: list[str], n_threads: int) -> tuple[float, int]:
    t0 = time.perf_counter()
    res = evaluate_postures("hammer", p, q, synergy=synergy, n_threads=n_threads, grasp_protocol=FORMER_PROTOCOL)
    elapsed = time.perf_counter() - t0
    if not res.success.all():
        raise RuntimeError(f"known-good postures failed: {res.summary()}")
    return elapsed, int(res.success.size)


def default_protocol(p: np.ndarray, q: np.ndarray, synergy: list[str], n_threads: int) -> tuple[float, int]:
    """Seconds of the default protocol on the same postures, and its steps (the postures all
    hold, so no trial stops early and each runs its six pushes)."""
    t0 = time.perf_counter()
    res = evaluate_postures("hammer", p, q, synergy=synergy, n_threads=n_threads, grasp_protocol=DEFAULT_PROTOCOL)
    elapsed = time.perf_counter() - t0
    if not res.success.all():
        # A failed trial stops early under this protocol, and the step count below assumes none did.
        raise RuntimeError(f"known-good postures failed under the default protocol: {res.summary()}")
    n = res.meta["steps"]
    pre = n["close"] + n["grip"] + n["release"] + n["settle"]
    return elapsed, p.shape[0] * (pre + res.push_displacement.shape[1] * n["push"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=48)
    ap.add_argument("--repeats", type=int, default=2, help="best of this many runs per figure")
    ap.add_argument("--out", type=Path, help="also write the figures as JSON (atomically)")
    args = ap.parse_args()
    if args.trials < 1 or args.repeats < 1:
        raise ValueError("--trials and --repeats must be positive")
    p, q, syn = _postures(args.trials)
    load_scene("hammer")  # compile outside the timings
    evaluate_postures("hammer", p[:2], q[:2], synergy=syn[:2], n_threads=1)  # warm-up

    bare, steps = min(bare_loop(p, q, syn) for _ in range(args.repeats))
    t1 = min(harness(p, q, syn, 1)[0] for _ in range(args.repeats))
    t2 = min(harness(p, q, syn, 2)[0] for _ in range(args.repeats))
    tp, steps_p = min(default_protocol(p, q, syn, 1) for _ in range(args.repeats))
    tp2, _ = min(default_protocol(p, q, syn, 2) for _ in range(args.repeats))

    figures = {
        "trials": args.trials,
        "steps": steps,
        "bare_mj_step_s": bare,
        "bare_steps_per_s": steps / bare,
        "harness_1thread_s": t1,
        "harness_2thread_s": t2,
        "trials_per_s_1thread": args.trials / t1,
        "trials_per_s_2thread": args.trials / t2,
        "steps_per_s_1thread": steps / t1,
        "steps_per_s_2thread": steps / t2,
        "overhead_1thread": t1 / bare,
        "speedup_2thread": t1 / t2,
        "default_1thread_s": tp,
        "default_2thread_s": tp2,
        "default_steps": steps_p,
        "default_step_cost_vs_bare": (tp / steps_p) / (bare / steps),
        "default_speedup_2thread": tp / tp2,
        "cpus": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "mujoco": mujoco.__version__,
    }
    print(f"hammer scene, {args.trials} trials x {steps // args.trials} steps (best of {args.repeats})")
    print(f"{'':28s}{'wall s':>10s}{'trials/s':>10s}{'steps/s':>12s}")
    print(f"{'bare mj_step loop':28s}{bare:10.2f}{args.trials / bare:10.2f}{steps / bare:12.0f}")
    print(f"{'evaluate_postures 1 thread':28s}{t1:10.2f}{args.trials / t1:10.2f}{steps / t1:12.0f}")
    print(f"{'evaluate_postures 2 threads':28s}{t2:10.2f}{args.trials / t2:10.2f}{steps / t2:12.0f}")
    print(f"overhead (1 thread / bare) = {t1 / bare:.3f}  (required <= 1.25)")
    print(f"2-thread speed-up          = {t1 / t2:.3f}  (required >= 1.6)")
    print(f"default protocol: {tp:.2f} s (1 thread), {tp2:.2f} s (2 threads) for {steps_p} steps; "
          f"cost per step / bare = {(tp / steps_p) / (bare / steps):.3f}  (required <= 1.25), "
          f"2-thread speed-up = {tp / tp2:.3f}  (required >= 1.6)")
    if args.out:
        atomic_write_json(args.out, figures)


if __name__ == "__main__":
    main()
