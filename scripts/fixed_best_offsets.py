"""The fixed-best offset beside the calibrated fixed offset, on the experiment's draws.

For every object: the teacher's demonstrations as ``graspaff experiment`` makes them (seed
``--seed``), the training draw of run ``--run`` and the fixed-best offset from it
(:func:`graspaff.pipeline.seeds.run_draw`, :func:`graspaff.offsets.best_fixed_offset`), the
calibrated offset stored with the demonstrations, each grasp type's mean true offset, and the
RMS spread of each type's reference points under both offsets.

Usage::

    python scripts/fixed_best_offsets.py --objects hammer,spray_bottle,plate,spoon --seed 0 --run 0
"""

from __future__ import annotations

import argparse

import numpy as np

from graspaff.offsets import reference_spread
from graspaff.pipeline.arguments import object_list
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.seeds import run_draw, stage_seed


def _mm(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x * 1000:.1f}" for x in v) + ")"


def main(argv: list[str] | None = None) -> int:
    default = ExperimentConfig()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=object_list, default=default.objects, metavar="A,B,...",
                    help="objects, comma separated (default: the experiment's)")
    ap.add_argument("--seed", type=int, default=default.seed, help="the experiment's master seed")
    ap.add_argument("--run", type=int, default=0, help="which run's training draw")
    args = ap.parse_args(argv)
    from sim.teacher import demonstrate

    for obj in args.objects:
        d = demonstrate(obj, default.n_per_type, seed=stage_seed(args.seed, obj, "demonstrations"))
        draw = run_draw(d, obj, args.run, "fixed-best", args.seed, default.draw)
        train = draw.indices["train"]
        p, q, lab = d.obj_p_hand[train], d.obj_q_hand[train], d.labels[train]
        best = draw.offset
        spread_cal = reference_spread(p, q, lab, d.fixed_offset)
        spread_best = reference_spread(p, q, lab, best)
        print(f"{obj}: calibrated {_mm(d.fixed_offset)} mm, fixed-best {_mm(best)} mm "
              f"({np.linalg.norm(best - d.fixed_offset) * 1000:.1f} mm apart)")
        for k, name in enumerate(d.grasp_names):
            true = d.hand_s_true[d.labels == k].mean(axis=0)
            print(f"  {name:16s} true {_mm(true)} mm; RMS spread calibrated {spread_cal[k] * 1000:5.1f} mm, "
                  f"fixed-best {spread_best[k] * 1000:5.1f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
