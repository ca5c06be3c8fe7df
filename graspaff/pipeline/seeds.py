"""Seed streams and the draws they make.

Every random choice of an experiment gets its own seed from ``numpy.random.SeedSequence`` over
``(seed, crc32(object), stage, run)``; the stage names what the seed is for (the draw, the
selection of each algorithm, the samples back, ...). Tasks carry their seeds and simulate with
one thread, so the numbers are identical whatever executor, worker count or finishing order.
"""

from __future__ import annotations

import zlib
from typing import Sequence

import numpy as np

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
