"""The fixed-best offset (issue 11 §5) beside the calibrated fixed offset, on the experiment's draws.

For every object: the teacher's demonstrations as ``graspaff experiment`` makes them (seed
``--seed``), the training draw of run ``--run``, the calibrated offset stored with the
demonstrations and :func:`graspaff.offsets.best_fixed_offset` from that draw, each grasp type's
mean true offset, and the RMS spread of each type's reference points under both offsets.

Usage::

    python scripts/fixed_best_offsets.py --objects hammer spray_bottle plate spoon --seed 0 --run 0
"""

from __future__ import annotations

import argparse

import numpy as np

from graspaff.offsets import best_fixed_offset, reference_spread
from graspaff.pipeline.config import DEFAULT_DRAW, ExperimentConfig
from graspaff.pipeline.seeds import draw_indices, stage_seed


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", nargs="+", default=list(ExperimentConfig().objects))
    ap.add_argument("--seed", type=int, default=0, help="the experiment's master seed")
    ap.add_argument("--run", type=int, default=0, help="which run's training draw")
    args = ap.parse_args(argv)
    from sim.teacher import demonstrate

    def mm(v):
        return "(" + ", ".join(f"{x * 1000:.1f}" for x in v) + ")"

    for obj in args.objects:
        d = demonstrate(obj, None, seed=stage_seed(args.seed, obj, "demonstrations"))
        train = draw_indices(d.labels.shape[0], DEFAULT_DRAW, stage_seed(args.seed, obj, "draw", args.run))["train"]
        p, q, lab = d.obj_p_hand[train], d.obj_q_hand[train], d.labels[train]
        best = best_fixed_offset(p, q, lab, d.fixed_offset)
        spread_cal = reference_spread(p, q, lab, d.fixed_offset)
        spread_best = reference_spread(p, q, lab, best)
        print(f"{obj}: calibrated {mm(d.fixed_offset)} mm, fixed-best {mm(best)} mm "
              f"({np.linalg.norm(best - d.fixed_offset) * 1000:.1f} mm apart)")
        for k, name in enumerate(d.grasp_names):
            true = d.hand_s_true[d.labels == k].mean(axis=0)
            print(f"  {name:16s} true {mm(true)} mm; RMS spread calibrated {spread_cal[k] * 1000:5.1f} mm, "
                  f"fixed-best {spread_best[k] * 1000:5.1f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
