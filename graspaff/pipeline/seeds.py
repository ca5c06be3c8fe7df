"""Seed streams and the draws they make.

Every random choice of an experiment gets its own seed from ``numpy.random.SeedSequence`` over
``(seed, crc32(object), stage, run)``; the stage names what the seed is for (the draw, the
selection of each algorithm, the samples back, ...). Tasks carry their seeds and simulate with
one thread, so the numbers are identical whatever executor, worker count or finishing order.

:func:`run_draw` is the experiment's draw of one (object, run, algorithm): the run task and
every script that repeats part of a run take it from there, so they cannot drift apart.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from graspaff.algorithms import algorithm_offset, offset_mode

if TYPE_CHECKING:
    from graspaff.demonstrations import Demonstrations

DRAW_NAMES = ("train", "val_a", "val_b", "test")

#: Seed streams; appending new ones never changes existing numbers.
_STAGES = {
    "demonstrations": 0,
    "draw": 1,
    "select_learned": 2,
    "select_fixed": 3,
    "sample_learned": 4,
    "sample_fixed": 5,
    "sim_learned": 6,
    "sim_fixed": 7,
    "ceiling": 8,
    "floor": 9,
    "select_fixed-best": 10,
    "sample_fixed-best": 11,
    "sim_fixed-best": 12,
}


def stage_seed(seed: int, object_name: str, stage: str, run: int = 0) -> int:
    """The 32-bit seed of one random choice, from ``(seed, object, stage, run)``."""
    ss = np.random.SeedSequence([int(seed), zlib.crc32(object_name.encode()), _STAGES[stage], int(run)])
    return int(ss.generate_state(1)[0])


def draw_indices(n_total: int, sizes: Sequence[int], seed: int) -> dict[str, np.ndarray]:
    """Disjoint index sets ``train, val_a, val_b, test`` drawn without replacement.

    Raises
    ------
    ValueError
        When the sizes add up to more than ``n_total``.
    """
    sizes = [int(s) for s in sizes]
    if sum(sizes) > n_total:
        raise ValueError(f"draw: {sum(sizes)} samples requested from a data set of {n_total}")
    perm = np.random.default_rng(seed).permutation(n_total)[: sum(sizes)]
    cuts = np.cumsum(sizes)[:-1]
    return dict(zip(DRAW_NAMES, np.split(perm, cuts)))


@dataclass(frozen=True)
class RunDraw:
    """The experiment's draw of one (object, run, algorithm) (:func:`run_draw`).

    Attributes
    ----------
    indices : dict of str to ndarray of int
        Rows of the demonstrations in each set of :data:`DRAW_NAMES`.
    seeds : dict of str to int
        Seed of each random choice: ``draw`` (the sets), ``select`` (model selection),
        ``sample`` (the postures sampled back) and ``sim`` (their grasp test).
    offset : ndarray, shape (3,)
        The algorithm's offset, m, hand frame: the fixed variants' one offset, the learned
        variant's start (``"fixed-best"`` computes it from the training draw and its labels).
    offset_mode : str
        The :class:`graspaff.mixture.AffordanceMixture` ``offset`` mode of the algorithm.
    """

    indices: Mapping[str, np.ndarray]
    seeds: Mapping[str, int]
    offset: np.ndarray
    offset_mode: str

    def sets(self, demos: Demonstrations) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Each set's ``(obj_p_hand, obj_q_hand)`` of ``demos`` (as tracked, noise included)."""
        return {k: (demos.obj_p_hand[v], demos.obj_q_hand[v]) for k, v in self.indices.items()}

    def select_params(self, attempts: int, steps: int, zeta: float) -> dict[str, Any]:
        """Keyword arguments of :func:`graspaff.selection.select_model` for this run.

        ``attempts``, ``steps`` and ``zeta`` are the experiment's (``ExperimentConfig``).
        """
        return {"random_state": self.seeds["select"], "n_init": attempts, "max_iter": steps, "zeta": zeta,
                "offset": self.offset_mode, "fixed_offset": self.offset}


def run_draw(demos: Demonstrations, object_name: str, run: int, algorithm: str, seed: int,
             sizes: Sequence[int]) -> RunDraw:
    """The experiment's draw of one (object, run, algorithm).

    Parameters
    ----------
    demos : graspaff.demonstrations.Demonstrations
        The object's demonstrations (made with ``stage_seed(seed, object_name, "demonstrations")``).
    object_name : str
    run : int
        The run number (every run draws anew).
    algorithm : str
        One of :data:`graspaff.algorithms.ALGORITHMS`.
    seed : int
        The experiment's master seed.
    sizes : sequence of 4 int
        Sizes of train, validation A, validation B and test (``ExperimentConfig.draw``).

    Raises
    ------
    ValueError
        When the sizes add up to more than the demonstrations hold, or the algorithm is unknown.
    """
    draw_seed = stage_seed(seed, object_name, "draw", run)
    indices = draw_indices(demos.labels.shape[0], sizes, draw_seed)
    train = indices["train"]
    offset = algorithm_offset(algorithm, demos.fixed_offset, demos.obj_p_hand[train], demos.obj_q_hand[train],
                              demos.labels[train])
    seeds = {"draw": draw_seed, **{stage: stage_seed(seed, object_name, f"{stage}_{algorithm}", run)
                                   for stage in ("select", "sample", "sim")}}
    return RunDraw(indices=indices, seeds=seeds, offset=offset, offset_mode=offset_mode(algorithm))
