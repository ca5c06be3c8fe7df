"""Which half of a learned component costs its sampled-back success: the reference-point
Gaussian, the orientation density, or their independence?

A component of the mixture draws a reference point ``c ~ N(mu_j, Sigma_j)`` and, independently,
an orientation ``q`` from its Dimroth-Watson or girdle density, and places the hand at
``p = c - R(q) s_j``. The teacher's postures of the component's grasp type define the same
three things empirically under the component's own offset ``s_j``: reference points
``p_i + R(q_i) s_j`` and orientations ``q_i``, paired. :func:`posture_sets` makes five posture
sets of one component, which :func:`decompose` runs through the grasp test (``auto``, default
grasp protocol) for every component of one learned model of a finished experiment:

- ``teacher``: the teacher's postures of the type (what the ceiling measures);
- ``teacher, shuffled``: the teacher's reference points paired with the orientations of other
  postures of the type: the teacher's marginals, with the independence the model assumes;
- ``model c, teacher q``: the component's reference points, the teacher's orientations;
- ``teacher c, model q``: the teacher's reference points, the component's orientations;
- ``model``: the component's own samples (what the experiment's sampled-back success measures).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from graspaff.demonstrations import Demonstrations
from graspaff.exceptions import InputError
from graspaff.mixture import AffordanceMixture
from graspaff.pipeline.layout import demonstrations_path
from graspaff.pipeline.records import ResultsRecord, ResultsStore
from graspaff.rotations import quat_to_matrix

CASES = ("teacher", "teacher, shuffled", "model c, teacher q", "teacher c, model q", "model")


def posture_sets(model: AffordanceMixture, component: int, teacher_p: np.ndarray, teacher_q: np.ndarray,
                 n: int, rng: np.random.Generator) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The five posture sets of :data:`CASES` for one component and its type's teacher postures.

    Parameters
    ----------
    model : graspaff.mixture.AffordanceMixture
        A fitted model.
    component : int
        Which of its components.
    teacher_p, teacher_q : ndarray, shapes (M, 3) and (M, 4)
        The type's demonstrated hand poses ``obj_p_hand``, ``obj_q_hand``; ``n`` are drawn
        without replacement.
    n : int
        Postures per set.
    rng : numpy.random.Generator

    Returns
    -------
    dict
        Case name -> ``(obj_p_hand, obj_q_hand)``, ``n`` hand poses each.

    Raises
    ------
    ValueError
        When the type has fewer than ``n`` teacher postures.
    """
    if teacher_p.shape[0] < n:
        raise ValueError(f"n: the type has {teacher_p.shape[0]} teacher postures, fewer than n = {n}")
    hand_s = model.offsets_[component]
    pick = rng.choice(teacher_p.shape[0], size=n, replace=False)
    tq = teacher_q[pick]
    tc = teacher_p[pick] + quat_to_matrix(tq) @ hand_s
    mc = rng.multivariate_normal(model.means_[component], model.covariances_[component], size=n)
    mq = np.asarray(model.orientations_[component].sample(n, rng), dtype=float)
    shuffled = tq[rng.permutation(n)]

    def place(c: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return c - quat_to_matrix(q) @ hand_s, q

    return {"teacher": (teacher_p[pick], tq), "teacher, shuffled": place(tc, shuffled),
            "model c, teacher q": place(mc, tq), "teacher c, model q": place(tc, mq), "model": place(mc, mq)}


def component_types(records: Iterable[ResultsRecord], object_name: str, run: int,
                    path: str | os.PathLike) -> tuple[str, list[int | None]]:
    """The learned model's path and each component's majority grasp type, from the records.

    Parameters
    ----------
    records : iterable of graspaff.pipeline.records.ResultsRecord
        An experiment's records (:class:`graspaff.pipeline.records.ResultsStore`).
    object_name, run
        Whose learned model.
    path : path-like
        The results file they were read from (named in the error).

    Raises
    ------
    InputError
        When the records hold no learned result of the object and run (naming ``--object/--run``).
    """
    rec = next((r for r in records if r.object == object_name and r.run == run and r.algorithm == "learned"), None)
    if rec is None:
        raise InputError(f"has no learned result of {object_name} run {run}", path=path, field="--object/--run")
    comps = sorted(rec.match.components, key=lambda c: c.component)
    return rec.model_path, [c.majority_type for c in comps]


def decompose(results_dir: str | os.PathLike, object_name: str, run: int, n: int, seed: int,
              n_threads: int = 1) -> Iterator[str]:
    """The decomposition table of one learned model, line by line as each row is measured.

    A component without a majority grasp type (no test sample assigned to it, or none of its
    types holding more than half of them) has no type to compare with: its row is empty (``—``).

    Raises
    ------
    InputError
        When the results hold no such model, a file is malformed, or a type has fewer than
        ``n`` teacher postures (naming ``--n``); raised when the line it concerns is reached.
    """
    from sim.grasp_test import evaluate_postures

    results_dir = Path(results_dir)
    # the table needs the model's path and each component's majority type, not the physical
    # judgement, so the bounds are not read
    records = ResultsStore(results_dir / "results.jsonl").records()
    model_path, types = component_types(records, object_name, run, results_dir / "results.jsonl")
    model = AffordanceMixture.load(results_dir / model_path)
    demos = Demonstrations.load(demonstrations_path(results_dir, object_name))
    rng = np.random.default_rng(seed)
    yield f"{object_name} run {run}, learned model, {n} postures per set ('auto', default protocol)"
    yield "| component | kind | grasp type | " + " | ".join(CASES) + " |"
    yield "| --- " * (3 + len(CASES)) + "|"
    for j, k in enumerate(types):
        if k is None:
            yield f"| {j} | {model.kinds_[j]} | — |" + " — |" * len(CASES)
            continue
        own = demos.labels == k
        try:
            sets = posture_sets(model, j, demos.obj_p_hand[own], demos.obj_q_hand[own], n, rng)
        except ValueError as exc:
            raise InputError(str(exc).removeprefix("n: "), field="--n") from None
        cells = [np.mean(evaluate_postures(object_name, p, q, synergy="auto", seed=seed, n_threads=n_threads).success)
                 for p, q in sets.values()]
        yield f"| {j} | {model.kinds_[j]} | {demos.grasp_names[k]} | " + " | ".join(f"{c:.3f}" for c in cells) + " |"
