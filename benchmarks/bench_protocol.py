"""Where the experiment's time goes, to see what to make faster: one object-run of each object,
stage by stage, and one grasp trial's step split by MuJoCo's own timers (not a test).

1. *Stages.* One run (``runs=1``) of ``graspaff experiment`` at the given settings (default:
   the experiment's, ``ExperimentConfig()``), with the bounds cache off, in a scratch folder,
   once per grasp protocol of ``--grasp-protocols`` (default: ``default`` and the ``reference``
   it is judged against, in the same process, so their ratio is measured on one machine state).
   Per object: the demonstrations (timed here, as the runner does not time them), model
   selection, scoring and sampled-back physics of each algorithm (the records' ``timing``), and
   the ceiling + floor (the bounds' ``seconds``). Every task runs on one core, so these are
   CPU seconds. The projection for ``--project-runs`` runs on ``--workers`` cores assumes
   perfect packing: (runs x the run tasks + the bounds + the demonstrations) / workers (the
   bounds are paid once per grasp protocol, code and library versions: the bounds cache).
2. *Profile.* Each object's family fixtures (``tests/sim/fixtures/known_good``), each stepped
   through one trial of the reference protocol's phases on one ``MjData`` of the scene as that
   protocol runs it (its time step, contacts and hold; close held, grip,
   ramped release, settle, one 1 s push; the grip's scaled force limits are left out: they
   change forces, not the work of a step), replayed from the grasp test's own state and control
   builders (``sim.controls``), with MuJoCo's timers (``MjData.timer``) summed: the share of a
   step spent in collision, the constraint solver, the rest of ``mj_forward`` and the
   integration.

    .venv/bin/python benchmarks/bench_protocol.py [--objects hammer,spoon] [--samples-back 500]
        [--attempts 60] [--workers 2] [--project-runs 30] [--grasp-protocols default,reference]
        [--profile-only] [--out bench.json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from graspaff.files import atomic_write_json
from graspaff.pipeline.arguments import object_list
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.layout import read_bounds
from graspaff.pipeline.runner import run_experiment
from sim.controls import STATE_SPEC, closing_targets, hold_control, initial_states, push_control, release_control
from sim.grasp_protocol import REFERENCE_PROTOCOL, PhaseSteps
from sim.grasp_test import protocol_scene
from sim.objects import OBJECTS
from sim.scene import load_scene
from sim.teacher import demonstrate

FIXTURES = Path(__file__).resolve().parent.parent / "tests" / "sim" / "fixtures" / "known_good"

#: MuJoCo timers of one step: what ``mj_step`` spends its time on.
TIMERS = {
    "collision": mujoco.mjtTimer.mjTIMER_POS_COLLISION,
    "constraint solver": mujoco.mjtTimer.mjTIMER_CONSTRAINT,
    "constraint assembly": mujoco.mjtTimer.mjTIMER_POS_MAKE,
    "kinematics and inertia": mujoco.mjtTimer.mjTIMER_POS_KINEMATICS,
    "forward (all)": mujoco.mjtTimer.mjTIMER_FORWARD,
    "step (all)": mujoco.mjtTimer.mjTIMER_STEP,
}


def stage_times(config: ExperimentConfig, workers: int) -> dict:
    """CPU seconds per object and stage of one run of ``config`` (runs forced to 1), and its wall."""
    with tempfile.TemporaryDirectory(prefix="bench-protocol-") as tmp:
        out = Path(tmp) / "run"
        t0 = time.perf_counter()
        records = run_experiment(config, out, workers=workers, progress=False, use_cache=False)
        wall = time.perf_counter() - t0
        bounds = read_bounds(out) if config.samples_back else {}
    stages: dict[str, dict[str, float]] = {}
    for o in config.objects:
        t0 = time.perf_counter()
        demonstrate(o, seed=config.seed)
        row = {"demonstrations": time.perf_counter() - t0}
        for r in (r for r in records if r.object == o):
            a = r.algorithm
            row[f"select {a}"] = r.timing["select_s"]
            row[f"score {a}"] = r.timing["score_s"]
            row[f"physics {a}"] = r.timing["sim_s"]
        row["ceiling + floor"] = bounds[o]["seconds"] if o in bounds else 0.0
        stages[o] = row
    return {"wall_s": wall, "stages": stages}


def projection(stages: dict[str, dict[str, float]], runs: int, workers: int) -> float:
    """Wall seconds of ``runs`` runs on ``workers`` cores, every task packed perfectly."""
    once = sum(row["demonstrations"] + row["ceiling + floor"] for row in stages.values())
    per_run = sum(v for row in stages.values() for k, v in row.items() if k not in ("demonstrations", "ceiling + floor"))
    return (runs * per_run + once) / workers


def _physics(row: dict[str, float]) -> float:
    """CPU seconds of an object's grasp trials: sampled back, ceiling and floor."""
    return sum(v for k, v in row.items() if k.startswith(("physics", "ceiling")))


def profile(object_name: str) -> dict[str, float]:
    """Seconds per step in each of :data:`TIMERS`, over the object's family fixture trials."""
    fixture = json.loads((FIXTURES / f"{object_name}.json").read_text())["postures"]
    postures = [x for x in fixture if x.get("family")] or fixture
    # the scene as the test runs it: the protocol's step (the bottle's finer), contacts and hold
    scene = protocol_scene(load_scene(object_name), REFERENCE_PROTOCOL)
    model = scene.model
    data = mujoco.MjData(model)
    steps = PhaseSteps.of(REFERENCE_PROTOCOL, model.opt.timestep)
    totals = dict.fromkeys(TIMERS, 0.0)
    n_steps = 0
    for x in postures:
        p = np.array([x["obj_p_hand"]], dtype=float)
        q = np.array([x["obj_q_hand"]], dtype=float)
        q /= np.linalg.norm(q)
        targets = closing_targets(scene, x["synergy"])
        controls = np.concatenate([
            np.repeat(hold_control(scene, targets, 1.0, p[0], q[0], "ramp")[None], steps.close, axis=0),
            release_control(scene, targets, p[0], q[0], steps, "ramp"),
            np.repeat(push_control(scene, targets, p[0], q[0], REFERENCE_PROTOCOL.push_load)[:1], steps.push, axis=0),
        ])  # fmt: skip
        mujoco.mj_resetData(model, data)
        mujoco.mj_setState(model, data, initial_states(scene, p, q, data)[0], STATE_SPEC)
        for control in controls:
            data.ctrl[:] = control[: model.nu]
            data.eq_active[:] = control[model.nu : model.nu + model.neq]
            data.mocap_pos[0] = control[-7:-4]
            data.mocap_quat[0] = control[-4:]
            mujoco.mj_step(model, data)
        for name, timer in TIMERS.items():
            totals[name] += data.timer[timer].duration
        n_steps += controls.shape[0]
    return {name: total / n_steps for name, total in totals.items()} | {"steps": n_steps}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = ExperimentConfig()
    ap.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...",
                    help="objects, comma separated (default: all)")
    ap.add_argument("--samples-back", type=int, default=default.samples_back)
    ap.add_argument("--attempts", type=int, default=default.attempts)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--project-runs", type=int, default=default.runs)
    ap.add_argument("--grasp-protocols", default="default,reference",
                    help="grasp protocols to time, comma separated (sim.grasp_protocol.PROTOCOLS)")
    ap.add_argument("--profile-only", action="store_true", help="only the MuJoCo timer profile")
    ap.add_argument("--out", type=Path, default=None, help="also write everything as JSON")
    args = ap.parse_args()
    result: dict = {"profile": {}}
    print("per step, reference protocol phases (close, grip, release, settle, one push), MuJoCo timers:")
    for o in args.objects:
        prof = profile(o)
        result["profile"][o] = prof
        step = prof["step (all)"]
        shares = ", ".join(f"{k} {100 * prof[k] / step:.0f} %" for k in TIMERS if k != "step (all)")
        print(f"  {o:14s} {1e6 * step:6.1f} us/step ({prof['steps']} steps): {shares}")
    if not args.profile_only:
        protocols = [x for x in args.grasp_protocols.split(",") if x]
        result["protocols"] = {}
        for name in protocols:
            config = ExperimentConfig(objects=tuple(args.objects), runs=1, samples_back=args.samples_back,
                                      attempts=args.attempts, grasp_protocol=name)  # fmt: skip
            config.validate()
            timed = stage_times(config, args.workers)
            timed["projected_wall_s"] = projection(timed["stages"], args.project_runs, args.workers)
            result["protocols"][name] = timed
        first = result["protocols"][protocols[0]]
        names = sorted({k for row in first["stages"].values() for k in row}, key=lambda k: (k.split()[0], k))
        for name, timed in result["protocols"].items():
            print(f"\none object-run of each object, grasp protocol {name!r} ({args.workers} workers, "
                  f"wall {timed['wall_s']:.0f} s), CPU s:")
            print(f"  {'stage':24s}" + "".join(f"{o:>14s}" for o in args.objects))
            for k in names:
                print(f"  {k:24s}" + "".join(f"{timed['stages'][o].get(k, 0.0):14.1f}" for o in args.objects))
        for name, timed in result["protocols"].items():
            print(f"projected, grasp protocol {name!r}: {args.project_runs} runs x {len(args.objects)} objects on "
                  f"{args.workers} cores ~ {timed['projected_wall_s'] / 60:.0f} min (perfect packing)")
        for name in protocols[1:]:
            other = result["protocols"][name]
            physics = {o: _physics(other["stages"][o]) / max(_physics(first["stages"][o]), 1e-9) for o in args.objects}
            print(f"{name!r} / {protocols[0]!r}: wall {other['wall_s'] / first['wall_s']:.2f} x, projection "
                  f"{other['projected_wall_s'] / first['projected_wall_s']:.2f} x; physics per object: "
                  + ", ".join(f"{o} {r:.2f} x" for o, r in physics.items()))
    if args.out:
        atomic_write_json(args.out, result)


if __name__ == "__main__":
    main()
