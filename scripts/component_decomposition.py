"""Which half of a learned component costs its sampled-back success: the reference-point
Gaussian, the orientation density, or their independence?

A component of the mixture draws a reference point ``c ~ N(mu_j, Sigma_j)`` and, independently,
an orientation ``q`` from its Dimroth-Watson or girdle density, and places the hand at
``p = c - R(q) s_j``. The teacher's postures of the component's grasp type define the same
three things empirically under the component's own offset ``s_j``: reference points
``p_i + R(q_i) s_j`` and orientations ``q_i``, paired. Five posture sets, ``--n`` each, are run
through the grasp test (``auto``, default protocol) for every component of one learned model:

- ``teacher``: the teacher's postures of the type (what the ceiling measures);
- ``teacher, shuffled``: the teacher's reference points paired with the orientations of other
  postures of the type: the teacher's marginals, with the independence the model assumes;
- ``model c, teacher q``: the component's reference points, the teacher's orientations;
- ``teacher c, model q``: the teacher's reference points, the component's orientations;
- ``model``: the component's own samples (what the experiment's sampled-back success measures).

Usage (the models and demonstrations of a finished experiment, e.g. the full study remade with
the command its report prints)::

    python scripts/component_decomposition.py --results runs/full-study --object hammer \\
        --run 0 --n 150 --seed 0

About 6 min for a two-component model at n = 150 on one core (2.5 min with ``--threads 2``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from graspaff.demonstrations import Demonstrations
from graspaff.exceptions import InputError
from graspaff.mixture import AffordanceMixture
from graspaff.pipeline.layout import demonstrations_path, model_relpath
from graspaff.results import read_jsonl
from graspaff.rotations import quat_to_matrix

CASES = ("teacher", "teacher, shuffled", "model c, teacher q", "teacher c, model q", "model")


def posture_sets(model: AffordanceMixture, component: int, teacher_p: np.ndarray, teacher_q: np.ndarray,
                 n: int, rng: np.random.Generator) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The five posture sets of :data:`CASES` for one component and its type's teacher postures.

    ``teacher_p``, ``teacher_q``: the type's demonstrated hand poses, of which ``n`` are drawn
    without replacement; every set is ``n`` hand poses ``(obj_p_hand, obj_q_hand)``.
    """
    if teacher_p.shape[0] < n:
        raise ValueError(f"n: the type has {teacher_p.shape[0]} teacher postures, fewer than n = {n}")
    s = model.offsets_[component]
    pick = rng.choice(teacher_p.shape[0], size=n, replace=False)
    tq = teacher_q[pick]
    tc = teacher_p[pick] + quat_to_matrix(tq) @ s
    mc = rng.multivariate_normal(model.means_[component], model.covariances_[component], size=n)
    mq = np.asarray(model.orientations_[component].sample(n, rng), dtype=float)
    shuffled = tq[rng.permutation(n)]

    def place(c: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return c - quat_to_matrix(q) @ s, q

    return {"teacher": (teacher_p[pick], tq), "teacher, shuffled": place(tc, shuffled),
            "model c, teacher q": place(mc, tq), "teacher c, model q": place(tc, mq), "model": place(mc, mq)}


def component_types(results_dir: Path, object_name: str, run: int) -> tuple[str, list[int]]:
    """The learned model's path and each component's majority grasp type, from the results file."""
    rec = next((r for r in read_jsonl(results_dir / "results.jsonl")
                if r["object"] == object_name and r["run"] == run and r["algorithm"] == "learned"), None)
    if rec is None:
        raise InputError(f"has no learned result of {object_name} run {run}", path=results_dir / "results.jsonl",
                         field="--object/--run")
    comps = sorted(rec["match"]["components"], key=lambda c: c["component"])
    return rec.get("model_path", model_relpath(object_name, run, "learned")), [c["majority_type"] for c in comps]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, required=True, help="folder of a finished experiment")
    ap.add_argument("--object", required=True, help="object name")
    ap.add_argument("--run", type=int, default=0, help="run whose learned model is decomposed")
    ap.add_argument("--n", type=int, default=150, help="postures per set")
    ap.add_argument("--seed", type=int, default=0, help="seed of the draws and of the grasp test")
    ap.add_argument("--threads", type=int, default=1, help="grasp-test threads")
    args = ap.parse_args(argv)
    for name in ("run", "seed"):
        if getattr(args, name) < 0:
            ap.error(f"--{name}: must be >= 0, got {getattr(args, name)}")
    for name in ("n", "threads"):
        if getattr(args, name) < 1:
            ap.error(f"--{name}: must be >= 1, got {getattr(args, name)}")
    from sim.grasp_test import evaluate_postures

    try:
        model_path, types = component_types(args.results, args.object, args.run)
        model = AffordanceMixture.load(args.results / model_path)
        demos = Demonstrations.load(demonstrations_path(args.results, args.object))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rng = np.random.default_rng(args.seed)
    print(f"{args.object} run {args.run}, learned model, {args.n} postures per set ('auto', default protocol)")
    print("| component | kind | grasp type | " + " | ".join(CASES) + " |")
    print("| --- " * (3 + len(CASES)) + "|")
    for j, k in enumerate(types):
        if k is None:  # no test sample was assigned to it: it has no grasp type to compare with
            print(f"| {j} | {model.kinds_[j]} | — |" + " — |" * len(CASES))
            continue
        own = demos.labels == k
        try:
            sets = posture_sets(model, j, demos.obj_p_hand[own], demos.obj_q_hand[own], args.n, rng)
        except ValueError as exc:
            print(f"error: --{exc}", file=sys.stderr)
            return 2
        cells = [np.mean(evaluate_postures(args.object, p, q, synergy="auto", seed=args.seed,
                                           n_threads=args.threads).success) for p, q in sets.values()]
        print(f"| {j} | {model.kinds_[j]} | {demos.grasp_names[k]} | " + " | ".join(f"{c:.3f}" for c in cells) + " |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
