"""Which update order of the offset Gaussian gives better held-out CLL? (It decides the default.)

Fits the learned-offset model with ``update="joint"`` and ``update="parallel"`` from the same
seeds (hence the same initial conditions) on two-ring sets and compares the completed
log-likelihood on an independent test set from the same generator. Settings: the paper's
schedule (``n_init`` attempts x ``max_iter`` steps, best training ELL kept), and single
attempts, where differences in convergence speed are not hidden by the restarts.

Run: ``python benchmarks/compare_update_orders.py [--seeds 10]``; prints one line per setting
and a paired t-test (scipy.stats.ttest_rel) of joint minus parallel.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import stats

from graspaff import AffordanceMixture, two_rings

SETTINGS = {
    # name: (generator keywords, model keywords)
    "rings 1mm/0.2deg, heights 10/14cm": ({}, {}),
    "rings 1mm/0.2deg, same height": ({"heights": (0.12, 0.12)}, {}),
    "rings 5mm/2deg, same height": (
        {"heights": (0.12, 0.12), "position_noise": 0.005, "orientation_noise_deg": 2.0},
        {},
    ),
    "rings 5mm/2deg, heights 10/14cm, 3 girdles": (
        {"position_noise": 0.005, "orientation_noise_deg": 2.0},
        {"n_girdle": 3},
    ),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--n-per-ring", type=int, default=500)
    args = parser.parse_args()
    print(f"{'setting':44s} {'attempts':>8s} {'iters':>5s}  mean test CLL/sample "
          f"joint  parallel  diff   p (paired t)  joint wins")
    for name, (gen, extra) in SETTINGS.items():
        for n_init, max_iter in ((60, 20), (1, 20), (1, 5)):
            res = {"joint": [], "parallel": []}
            for seed in range(args.seeds):
                train = two_rings(args.n_per_ring, random_state=seed, **gen)
                test = two_rings(args.n_per_ring, random_state=10_000 + seed, **gen)
                for order in res:
                    kw = {"n_watson": 0, "n_girdle": 2, **extra}
                    model = AffordanceMixture(
                        fixed_offset=train.hand_s.mean(axis=0), n_init=n_init,
                        max_iter=max_iter, random_state=seed, update=order, **kw,
                    ).fit(train.obj_p_hand, train.obj_q_hand)
                    res[order].append(model.cll(test.obj_p_hand, test.obj_q_hand) / len(test.labels))
            j, p = np.array(res["joint"]), np.array(res["parallel"])
            diff = j - p
            pval = stats.ttest_rel(j, p).pvalue if np.any(diff != 0) else 1.0
            print(f"{name:44s} {n_init:8d} {max_iter:5d}  {j.mean():21.4f} {p.mean():9.4f} "
                  f"{diff.mean():+9.2e} {pval:10.3g}  {int((diff > 1e-9).sum())}/{len(diff)}")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"({time.perf_counter() - t0:.0f} s)")
