"""EM throughput: graspaff's batched-restart EM vs scikit-learn's GaussianMixture.

Both fit the same N poses with M components, ``n_init`` restarts of ``max_iter`` steps and
``tol = 0``: graspaff the learned-offset affordance model (``M // 2`` Watson and the rest
girdle components), scikit-learn ``GaussianMixture(covariance_type="full",
init_params="random")`` on the 7 columns (position + quaternion). Throughput is
sample x component x iteration x restart per second; each timing is the best of
``--repeats`` runs. Then one full model selection (``select_model`` at
``--max-components``, every combination with ``n_init`` x ``max_iter``, in-process).

Run: ``python benchmarks/bench_em.py`` (the issue's sizes) or ``--quick``. On a shared
machine use ``--threads 1 --clock cpu``: process CPU time is what each library itself
spends, so the ratio does not depend on how much of a core other jobs leave it.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture

from graspaff import AffordanceMixture, combinations, select_model, two_rings


CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


def _best_time(fn, repeats: int, clock=time.perf_counter) -> float:
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times)


def _data(n: int, seed: int):
    d = two_rings(n // 2, position_noise=0.003, orientation_noise_deg=2.0, random_state=seed)
    return d.obj_p_hand, d.obj_q_hand


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="M in {2, 5}, selection up to 3")
    parser.add_argument("--n", type=int, default=1000, help="training samples")
    parser.add_argument("--components", type=int, nargs="+", default=None)
    parser.add_argument("--n-init", type=int, default=60)
    parser.add_argument("--max-iter", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-components", type=int, default=None, help="0 skips selection")
    parser.add_argument("--threads", type=int, default=None,
                        help="BLAS threads for both libraries (default: BLAS's own choice)")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall",
                        help="wall time, or process CPU time (meaningful with --threads 1: "
                             "spinning BLAS threads count as CPU time too)")
    args = parser.parse_args()
    if args.threads is not None:
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=args.threads):
            run(args)
    else:
        run(args)


def run(args: argparse.Namespace) -> None:
    """Time both libraries and print the table."""
    comps = args.components or ([2, 5] if args.quick else [2, 5, 10])
    max_comp = args.max_components if args.max_components is not None else (3 if args.quick else 10)
    clock = CLOCKS[args.clock]
    p, q = _data(args.n, 0)
    X = np.hstack([p, q])
    print(f"python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} CPUs; "
          f"N={args.n}, restarts={args.n_init}, iterations={args.max_iter}, tol=0, "
          f"best of {args.repeats}, BLAS threads {args.threads or 'default'}, {args.clock} clock")
    print(f"{'M':>3s} {'graspaff s':>11s} {'sklearn s':>10s} {'graspaff /s':>12s} "
          f"{'sklearn /s':>11s} {'ratio':>6s}")
    for M in comps:
        work = args.n * M * args.max_iter * args.n_init
        ours = AffordanceMixture(M // 2, M - M // 2, n_init=args.n_init, max_iter=args.max_iter,
                                 tol=0.0, random_state=0)
        t_ours = _best_time(lambda: ours.fit(p, q), args.repeats, clock)
        ref = GaussianMixture(M, covariance_type="full", n_init=args.n_init, max_iter=args.max_iter,
                              tol=0.0, init_params="random", random_state=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            t_ref = _best_time(lambda: ref.fit(X), args.repeats, clock)
        print(f"{M:3d} {t_ours:11.3f} {t_ref:10.3f} {work / t_ours:12.3g} {work / t_ref:11.3g} "
              f"{t_ref / t_ours:6.1f}")
    if max_comp > 0:
        val_a, val_b = _data(args.n // 4, 1), _data(args.n // 4, 2)
        n_combos = len(combinations(max_comp))
        t0 = clock()
        model, _ = select_model((p, q), val_a, val_b, max_comp, random_state=0,
                                n_init=args.n_init, max_iter=args.max_iter)
        dt = clock() - t0
        print(f"model selection, max_components={max_comp}: {n_combos} combinations x "
              f"{args.n_init} attempts x {args.max_iter} steps on {args.n} samples: {dt:.1f} s "
              f"(chose {model.n_watson} Watson + {model.n_girdle} girdle)")


if __name__ == "__main__":
    main()
