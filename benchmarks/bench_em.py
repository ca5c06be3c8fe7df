"""EM throughput: graspaff's batched-restart EM vs scikit-learn's GaussianMixture.

Both fit the same N poses with M components, ``n_init`` restarts of ``max_iter`` steps and
``tol = 0``: graspaff the learned-offset affordance model (``M // 2`` Watson and the rest
girdle components), scikit-learn ``GaussianMixture(covariance_type="full",
init_params="random")`` on the 7 columns (position + quaternion). Throughput is
sample x component x iteration x restart per second; each timing is the best of
``--repeats`` runs. Then where one fit's time goes (``--stages``: every stage of the real
fit, from a profile of the public ``fit``, per component count and offset mode), and one full model selection
(``select_model`` at ``--max-components``, every combination with ``n_init`` x ``max_iter``,
in-process) per offset mode.

``--object NAME`` replaces the two synthetic rings by a teacher draw of that object
(``sim.teacher.demonstrate``, 1000 / 250 / 250 samples as ``graspaff experiment`` draws
them) and runs both offset modes, the fixed one with the object's hand-measured offset.

Run: ``python benchmarks/bench_em.py`` (N = 1000, M in {2, 5, 10}, 60 restarts of 20 steps) or
``--quick``. On a shared
machine use ``--threads 1 --clock cpu``: process CPU time is what each library itself
spends, so the ratio does not depend on how much of a core other jobs leave it.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import platform
import pstats
import time
import warnings
from pathlib import Path

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture

import graspaff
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


def _object_sets(name: str, n: int):
    """Train / validation A / validation B of a teacher draw, and the hand-measured offset."""
    from graspaff.pipeline.seeds import draw_indices
    from sim.teacher import demonstrate

    d = demonstrate(name, None, seed=0)
    idx = draw_indices(d.labels.shape[0], (n, n // 4, n // 4, 0), seed=1)
    pair = {k: (d.obj_p_hand[v], d.obj_q_hand[v]) for k, v in idx.items()}
    return pair["train"], pair["val_a"], pair["val_b"], np.asarray(d.fixed_offset, dtype=float)


#: Stages of one fit, each a function or method that ``fit`` calls: (label, the graspaff module
#: that defines it, its name). They are found in a profile of the public ``fit`` (cProfile with
#: the benchmark's clock), so the benchmark needs none of the estimator's private names; a
#: stage's time is the profile's cumulative time of that function.
STAGES = (
    ("set-up: feature table", "mixture", "_feature_table"),
    ("set-up: initial conditions", "mixture", "_initial_state"),
    ("coefficients (G -> feature basis)", "mixture", "_coefficients"),
    ("E-step product", "mixture", "log_densities"),
    ("E-step max / exp / normalise", "mixture", "normalise"),
    ("M-step moments product", "mixture", "moments"),
    ("M-step: offset, mean, covariance", "position", "update_offset_gaussian"),
    ("M-step: precisions, log det", "position", "precision_and_log_det"),
    ("M-step: scatter_eigh", "orientation", "scatter_eigh"),
    ("M-step: kappa inversion (Watson)", "orientation", "watson_kappa_from_dispersion"),
    ("M-step: kappa inversion (girdle)", "orientation", "girdle_kappa_from_dispersion"),
    ("M-step: log-normalisers", "mixture", "_log_norms"),
    ("M-step (all of it)", "mixture", "_m_step"),
)


def _profiled_fit(model: AffordanceMixture, train, val, clock) -> tuple[float, dict[str, float]]:
    """Seconds of one ``model.fit`` and each stage's share of them, from a profile of it."""
    profile = cProfile.Profile(clock)
    t0 = clock()
    profile.runcall(model.fit, *train, validation=val)
    total = clock() - t0
    stats = pstats.Stats(profile).stats  # (file, line, name) -> (cc, nc, tottime, cumtime, callers)
    package = Path(graspaff.__file__).parent
    totals, missing = {}, []
    for label, module, name in STAGES:
        where = str(package / f"{module}.py")
        found = [v[3] for (file, _, fn), v in stats.items() if file == where and fn == name]
        if not found:  # a renamed or moved stage would otherwise print as 0 ms
            missing.append(f"{module}.{name} ({label})")
        totals[label] = sum(found)
    if missing:
        raise KeyError(f"stages that one fit never called (renamed or moved?): {', '.join(missing)}")
    return total, totals


def stage_breakdown(train, val, M: int, offset: str, fixed_offset, args, clock) -> None:
    """Print where one fit (``fit`` with validation, as model selection calls it) spends its
    time; best of ``--repeats`` for the total, the stages from that same run."""
    model = AffordanceMixture(M // 2, M - M // 2, offset=offset, fixed_offset=fixed_offset,
                              n_init=args.n_init, max_iter=args.max_iter, random_state=0)
    best = None
    for _ in range(args.repeats):
        total, totals = _profiled_fit(model, train, val, clock)
        t0 = clock()
        model.icl(*val)
        totals["row scores (icl, cll on one set)"] = clock() - t0
        if best is None or total < best[0]:
            best = (total, totals)
    total, totals = best
    print(f"one fit, M={M} ({M // 2} Watson + {M - M // 2} girdle), offset={offset}: "
          f"{total * 1e3:.0f} ms")
    inside = sum(v for k, v in totals.items() if k.startswith(("set-up", "coefficients", "E-step"))
                 or k in ("M-step moments product", "M-step (all of it)"))
    for label, value in totals.items():
        print(f"    {label:38s} {value * 1e3:8.1f} ms  {100 * value / total:5.1f} %")
    rest = total - inside
    print(f"    {'rest (loop, ELL sums, validation ICL)':38s} {rest * 1e3:8.1f} ms  "
          f"{100 * rest / total:5.1f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="M in {2, 5}, selection up to 3")
    parser.add_argument("--n", type=int, default=1000, help="training samples")
    parser.add_argument("--components", type=int, nargs="+", default=None)
    parser.add_argument("--n-init", type=int, default=60)
    parser.add_argument("--max-iter", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-components", type=int, default=None, help="0 skips selection")
    parser.add_argument("--object", default=None,
                        help="teacher data of this object instead of two rings; both offsets")
    parser.add_argument("--stages", action="store_true",
                        help="per-stage breakdown of one fit per component count and offset")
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
    if args.object is None:
        (p, q), val_a, val_b = _data(args.n, 0), _data(args.n // 4, 1), _data(args.n // 4, 2)
        offsets, fixed_offset = ("learned",), None
    else:
        (p, q), val_a, val_b, fixed_offset = _object_sets(args.object, args.n)
        offsets = ("learned", "fixed")
    X = np.hstack([p, q])
    print(f"python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} CPUs; "
          f"N={args.n}, restarts={args.n_init}, iterations={args.max_iter}, tol=0, "
          f"best of {args.repeats}, BLAS threads {args.threads or 'default'}, {args.clock} clock, "
          f"data {args.object or 'two rings'}, load average {os.getloadavg()[0]:.1f}")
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
    if args.stages:
        for M in comps:
            for offset in offsets:
                stage_breakdown((p, q), val_a, M, offset, fixed_offset, args, clock)
    if max_comp <= 0:
        return
    n_combos = len(combinations(max_comp))
    for offset in offsets:
        t0 = clock()
        model, _ = select_model((p, q), val_a, val_b, max_comp, random_state=0, offset=offset,
                                fixed_offset=fixed_offset, n_init=args.n_init, max_iter=args.max_iter)
        dt = clock() - t0
        print(f"model selection, offset={offset}, max_components={max_comp}: {n_combos} "
              f"combinations x {args.n_init} attempts x {args.max_iter} steps on {args.n} samples: "
              f"{dt:.1f} s (chose {model.n_watson} Watson + {model.n_girdle} girdle)")


if __name__ == "__main__":
    main()
