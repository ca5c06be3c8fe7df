#!/usr/bin/env python
"""Robustness of the teacher's grasps to load and friction: the table in docs/sim.md.

For every object and grasp type, ``--n`` noise-free teacher postures (``demonstrate(...,
noise=False, seed=--seed)``, drawn per type with ``default_rng(--seed + 1)``) are closed with
the type's synergy under the grasp test's default protocol, then again with the push load at
2 and 3 x m g and with every sliding friction scaled by 0.6 and 0.3. The grip stays set for
the load and friction the hand expects (1 x m g, the documented friction: ``grip_load`` and the
grip target ignore ``push_load`` and ``friction_scale``), as a person's would on a surprise.
A human-range grip must lose to both; the former protocol's squeeze hardly notices friction.

    .venv/bin/python scripts/robustness_sweep.py --n 12 --out runs/robustness

Writes ``robustness.json`` and ``robustness.md`` into ``--out`` atomically after every object.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from graspaff.files import atomic_write_json, atomic_write_text
from graspaff.pipeline.arguments import object_list
from graspaff.provenance import code_version
from sim.objects import OBJECTS

LOADS = (1.0, 2.0, 3.0)
FRICTION_SCALES = (0.6, 0.3)


def sweep_object(name: str, n: int, seed: int, grasp_protocol: str, n_threads: int | None) -> dict:
    """Per grasp type: successes (type-true) at each load and friction scale, and the median
    grip force of the successes at load 1, friction 1."""
    from sim.grasp_protocol import PROTOCOLS
    from sim.grasp_test import evaluate_postures
    from sim.results import TYPE_CLASS
    from sim.teacher.generate import demonstrate

    base = PROTOCOLS[grasp_protocol]
    demo = demonstrate(name, n_per_type=max(200, n), noise=False, seed=seed)
    rng = np.random.default_rng(seed + 1)
    picks = [rng.choice(np.flatnonzero(demo.labels == k), n, replace=False) for k in range(len(demo.grasp_names))]
    pick = np.concatenate(picks)
    synergy = [demo.synergies[k] for k in demo.labels[pick]]
    expected = [TYPE_CLASS[s] for s in synergy]
    conditions = {f"load {load:g}": dataclasses.replace(base, push_load=load) for load in LOADS}
    conditions |= {f"friction x {s:g}": dataclasses.replace(base, friction_scale=s) for s in FRICTION_SCALES}
    results = {
        key: evaluate_postures(name, demo.obj_p_hand_true[pick], demo.obj_q_hand_true[pick], synergy=synergy,
                               grasp_protocol=proto, n_threads=n_threads)
        for key, proto in conditions.items()
    }  # fmt: skip
    labels = demo.labels[pick]
    nominal = results["load 1"]
    types = {}
    for k, grasp in enumerate(demo.grasp_names):
        mask = labels == k
        held = nominal.success[mask]
        types[grasp] = {
            "n": int(mask.sum()),
            "synergy": demo.synergies[k],
            **{key: int(r.success[mask].sum()) for key, r in results.items()},
            **{f"{key} type-true": int(r.type_true(expected)[mask].sum()) for key, r in results.items()},
            "grip_median": float(np.median(nominal.grip_force[mask][held])) if held.any() else float("nan"),
        }
    return {"types": types, "conditions": list(conditions)}


def markdown(out: dict) -> str:
    keys = [f"load {load:g}" for load in LOADS] + [f"friction x {s:g}" for s in FRICTION_SCALES]
    lines = [
        f"Teacher postures (noise off, seed {out['seed']}), {out['n']} per type, own synergy, grasp "
        f"protocol `{out['grasp_protocol']}`, code {out['code_version']}: successes (type-true in brackets) at "
        "push load 1-3 x m g and friction x 0.6 / 0.3 (load 1), grip set for 1 x m g and the documented friction; "
        "median grip force over the successes at load 1 (N).",
        "",
        "| object | type | synergy | " + " | ".join(keys) + " | grip N |",
        "| --- | --- | --- | " + " | ".join("---" for _ in keys) + " | --- |",
    ]
    for name, r in out["objects"].items():
        for grasp, t in r["types"].items():
            cells = " | ".join(f"{t[k]} ({t[k + ' type-true']})" for k in keys)
            lines.append(f"| {name} | {grasp} | {t['synergy']} | {cells} | {t['grip_median']:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from sim.grasp_protocol import PROTOCOLS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...",
                    help="objects, comma separated (default: all)")
    ap.add_argument("--n", type=int, default=12, help="postures per grasp type (default 12)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--grasp-protocol", choices=list(PROTOCOLS), default="default",
                    help="the grasp test's protocol by name (sim.grasp_protocol.PROTOCOLS)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--out", type=Path, default=Path("runs/robustness"))
    args = ap.parse_args(argv)
    if args.n < 1:
        ap.error("--n must be >= 1")
    out = {"n": args.n, "seed": args.seed, "grasp_protocol": args.grasp_protocol, "code_version": code_version(),
           "objects": {}}
    for name in args.objects:
        t0 = time.time()
        out["objects"][name] = sweep_object(name, args.n, args.seed, args.grasp_protocol, args.threads)
        atomic_write_json(args.out / "robustness.json", out)
        atomic_write_text(args.out / "robustness.md", markdown(out))
        print(f"{name}: {time.time() - t0:.0f} s", flush=True)
    print((args.out / "robustness.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
