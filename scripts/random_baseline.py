"""Random-posture floor of the physical grasp test (issue 3): the rate any learned model must beat.

Postures: orientation uniform on SO(3) (Haar), position uniform in the object's bounding box
(of its collision geometry, in the object frame) grown by ``--margin`` (10 cm) on every side.
Each is run through ``sim.evaluate_postures`` with the generic ``auto`` closing strategy.

Usage::

    python scripts/random_baseline.py --n 2000 --objects hammer spray_bottle plate spoon \\
        --seed 0 --out runs/random_baseline.json

Per object it prints the success fraction with its 95 % Wilson interval and the count of every
failure reason; the JSON (written atomically: temp file + ``os.replace``) holds, per object,
that summary, the sampled postures and the full per-posture results.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from graspaff.rotations import random_quaternions  # noqa: E402
from sim.objects import OBJECTS, get_object  # noqa: E402

MARGIN = 0.10


def geom_aabb(model, data, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact axis-aligned bounding box (lo, hi) of one geom in the world frame."""
    import mujoco

    pos, rot = data.geom_xpos[geom], data.geom_xmat[geom].reshape(3, 3)
    size, kind = model.geom_size[geom], model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start, n = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        pts = model.mesh_vert[start : start + n] @ rot.T + pos
        return pts.min(axis=0), pts.max(axis=0)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        half = np.abs(rot) @ size
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        axis = rot[:, 2]
        half = np.abs(axis) * size[1] + size[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, None))
    elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        half = np.abs(rot[:, 2]) * size[1] + size[0]
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        half = np.full(3, size[0])
    else:
        raise ValueError(f"geom: bounding box of geom type {int(kind)} is not implemented")
    return pos - half, pos + half


def object_aabb(object_name: str) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (lo, hi) of an object's collision geoms in its object frame (metres)."""
    import mujoco

    from sim.scene import model_path

    get_object(object_name)
    model = mujoco.MjModel.from_xml_path(str(model_path(object_name)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geoms = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    boxes = [geom_aabb(model, data, g) for g in geoms]
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def sample_postures(object_name: str, n: int, rng: np.random.Generator, margin: float = MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random postures (obj_p_hand (n,3), obj_q_hand (n,4)) around ``object_name``."""
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if not np.isfinite(margin) or margin < 0:
        raise ValueError(f"margin must be a finite non-negative length, got {margin!r}")
    lo, hi = object_aabb(object_name)
    obj_p_hand = rng.uniform(lo - margin, hi + margin, size=(int(n), 3))
    obj_q_hand = random_quaternions(int(n), rng)
    return obj_p_hand, obj_q_hand


def run(objects: list[str], n: int, seed: int, margin: float = MARGIN, n_threads: int | None = None) -> dict:
    """Sample and test ``n`` postures per object; one ``SeedSequence`` child stream per object."""
    from sim.grasp_test import evaluate_postures

    streams = np.random.SeedSequence(seed).spawn(len(objects))
    out = {"n": n, "seed": seed, "margin": margin, "synergy": "auto", "objects": {}}
    for name, stream in zip(objects, streams):
        p, q = sample_postures(name, n, np.random.default_rng(stream), margin)
        start = time.perf_counter()
        results = evaluate_postures(name, p, q, synergy="auto", n_threads=n_threads)
        elapsed = time.perf_counter() - start
        summary = results.summary()
        lo, hi = object_aabb(name)
        out["objects"][name] = {
            "summary": summary,
            "aabb": [lo.tolist(), hi.tolist()],
            "seconds": elapsed,
            "obj_p_hand": p.tolist(),
            "obj_q_hand": q.tolist(),
            "results": json.loads(results.to_json()),
        }
        reasons = ", ".join(f"{k} {v}" for k, v in summary["reasons"].items() if v)
        print(
            f"{name:13s} success {summary['n_success']}/{n} = {summary['success_fraction']:.4f} "
            f"(95% Wilson [{summary['wilson_low']:.4f}, {summary['wilson_high']:.4f}]); {reasons}; "
            f"{elapsed:.0f} s",
            flush=True,
        )
    return out


def write_json_atomic(obj: dict, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(obj))
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="postures per object (default 2000)")
    parser.add_argument("--objects", nargs="+", default=list(OBJECTS), help="object names (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--margin", type=float, default=MARGIN, help="bounding-box growth, m (default 0.10)")
    parser.add_argument("--threads", type=int, default=None, help="rollout threads (default: all CPUs)")
    parser.add_argument("--out", type=Path, required=True, help="output JSON path")
    args = parser.parse_args(argv)
    try:
        for name in args.objects:
            get_object(name)
        result = run(args.objects, args.n, args.seed, args.margin, args.threads)
    except ValueError as err:
        print(f"random_baseline: {err}", file=sys.stderr)
        return 2
    write_json_atomic(result, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
