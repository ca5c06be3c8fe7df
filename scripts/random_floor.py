"""Random-posture floor of the physical grasp test: the success rate any learned model must beat.

Postures: orientation uniform on SO(3) (Haar), position uniform in the object's bounding box
(of its collision geometry, in the object frame) grown by ``--margin`` (10 cm) on every side.
Each is run through ``sim.evaluate_postures`` with the generic ``auto`` closing strategy.

Usage::

    python scripts/random_floor.py --n 2000 --objects hammer,spray_bottle,plate,spoon \\
        --seed 0 --out runs/random_floor.json
    python scripts/random_floor.py --n 2000 --objects objects/mug --out runs/mug_floor.json

(``objects/mug``: a folder of ``graspaff import-object``, docs/own_object.md.)

Per object it prints the success fraction with its 95 % Wilson interval and the count of every
failure reason; the JSON (written atomically: temp file + ``os.replace``) holds, per object,
that summary, the sampled postures and the full per-posture results.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from graspaff.files import atomic_write_json
from graspaff.pipeline.arguments import object_or_folder_list
from sim.floor import MARGIN, object_aabb, sample_postures
from sim.objects import OBJECTS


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
            f"{name:13s} success {summary['successes']}/{n} = {summary['success']:.4f} "
            f"(95% Wilson [{summary['wilson_low']:.4f}, {summary['wilson_high']:.4f}]); {reasons}; "
            f"{elapsed:.0f} s",
            flush=True,
        )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="postures per object (default 2000)")
    parser.add_argument("--objects", type=object_or_folder_list, default=tuple(OBJECTS), metavar="A,B,...",
                        help="objects or folders of graspaff import-object, comma separated (default: all built-in)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--margin", type=float, default=MARGIN, help="bounding-box growth, m (default 0.10)")
    parser.add_argument("--threads", type=int, default=None, help="rollout threads (default: all CPUs)")
    parser.add_argument("--out", type=Path, required=True, help="output JSON path")
    args = parser.parse_args(argv)
    try:
        result = run(args.objects, args.n, args.seed, args.margin, args.threads)
    except ValueError as err:
        print(f"random_floor: {err}", file=sys.stderr)
        return 2
    atomic_write_json(args.out, result)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
