"""Model selection over the number and kinds of components (docs/spec.md §3, "Model selection").

For every ``(n_watson, n_girdle)`` with ``1 <= n_watson + n_girdle <= max_components``:
fit :class:`~graspaff.mixture.AffordanceMixture` on the training set, keeping the attempt
with the best ICL on validation set A; then keep the combination with the best ICL on
validation set B.
"""

from __future__ import annotations

from concurrent.futures import Executor, Future
from dataclasses import asdict, dataclass
from numbers import Integral
from typing import Any, Sequence

import numpy as np

from graspaff.mixture import AffordanceMixture, check_race

Pair = tuple[Any, Any]


@dataclass(frozen=True)
class SelectionRow:
    """Scores of one combination; ICLs lower is better, log-likelihoods with the base
    measure of :meth:`AffordanceMixture.score_samples`."""

    n_watson: int
    n_girdle: int
    n_parameters: int
    icl_val_a: float
    icl_val_b: float
    cll_val_b: float
    train_ell: float

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary of the row."""
        return asdict(self)


def combinations(max_components: int) -> list[tuple[int, int]]:
    """All ``(n_watson, n_girdle)`` with ``1 <= n_watson + n_girdle <= max_components``."""
    return [
        (nw, total - nw) for total in range(1, max_components + 1) for nw in range(total, -1, -1)
    ]


def combination_seed(
    root: np.random.SeedSequence, n_watson: int, n_girdle: int
) -> np.random.SeedSequence:
    """Seed of one combination: a child of ``root`` keyed by the combination itself, so it
    does not depend on which other combinations run, in which order or where."""
    return np.random.SeedSequence(root.entropy, spawn_key=tuple(root.spawn_key) + (n_watson, n_girdle))


def _fit_one(
    n_watson: int,
    n_girdle: int,
    seed: np.random.SeedSequence,
    params: dict[str, Any],
    train: Pair,
    val_a: Pair,
    val_b: Pair,
    race: tuple[int, int] | None = None,
) -> tuple[AffordanceMixture, SelectionRow]:
    model = AffordanceMixture(n_watson=n_watson, n_girdle=n_girdle, random_state=seed, **params)
    model.fit(*train, validation=val_a, race=race)
    row = SelectionRow(
        n_watson=n_watson,
        n_girdle=n_girdle,
        n_parameters=model.n_parameters(),
        icl_val_a=model.icl(*val_a),
        icl_val_b=model.icl(*val_b),
        cll_val_b=model.cll(*val_b),
        train_ell=model.ell(*train),
    )
    return model, row


def _check_set(pair: Any, name: str) -> Pair:
    if not isinstance(pair, (tuple, list)) or len(pair) != 2:
        raise ValueError(f"{name} must be a pair (obj_p_hand, obj_q_hand)")
    return tuple(pair)  # type: ignore[return-value]


def select_model(
    train: Pair,
    val_a: Pair,
    val_b: Pair,
    max_components: int,
    *,
    random_state: Any = None,
    executor: Executor | None = None,
    race: tuple[int, int] | None = None,
    **mixture_params: Any,
) -> tuple[AffordanceMixture, list[SelectionRow]]:
    """Choose the number and kinds of components by ICL on two validation sets.

    Parameters
    ----------
    train, val_a, val_b : ``(obj_p_hand, obj_q_hand)`` pairs.
    max_components : largest total number of components ``B``.
    random_state : None, int or SeedSequence; every combination gets its own seed derived
        from it and the combination (:func:`combination_seed`), so results do not depend on
        the executor.
    executor : any ``concurrent.futures.Executor``; one task per combination. Default:
        in-process, one after another.
    race : optional ``(steps, keep)``: the approximate, opt-in shortcut of
        :meth:`AffordanceMixture.fit` (after ``steps`` EM steps only the ``keep`` best
        attempts by training log-likelihood go on). Off by default, the paper's schedule.
    **mixture_params : passed to every :class:`AffordanceMixture` (offset, fixed_offset,
        n_init, max_iter, zeta, ...); not ``n_watson``/``n_girdle``/``random_state``.

    Returns
    -------
    model : the chosen fitted model.
    table : one :class:`SelectionRow` per combination, in :func:`combinations` order.
    """
    if not isinstance(max_components, Integral) or max_components < 1:
        raise ValueError(f"max_components must be a positive int, got {max_components!r}")
    for reserved in ("n_watson", "n_girdle", "random_state"):
        if reserved in mixture_params:
            raise ValueError(f"mixture_params must not contain {reserved!r}; select_model sets it")
    sets = [_check_set(s, n) for s, n in ((train, "train"), (val_a, "val_a"), (val_b, "val_b"))]
    # Validate the shared parameters once, before any work is submitted.
    shared = AffordanceMixture(**mixture_params)
    shared._check_params()
    check_race(race, shared.n_init)
    if isinstance(random_state, np.random.SeedSequence):
        root = random_state
    elif random_state is None or (isinstance(random_state, Integral) and random_state >= 0):
        root = np.random.SeedSequence(random_state)
    else:
        raise ValueError(
            f"random_state must be None, a non-negative int or a SeedSequence, got {random_state!r}"
        )
    combos = combinations(max_components)
    args = [(nw, ng, combination_seed(root, nw, ng), mixture_params, *sets, race) for nw, ng in combos]
    if executor is None:
        results = [_fit_one(*a) for a in args]
    else:
        futures: Sequence[Future] = [executor.submit(_fit_one, *a) for a in args]
        results = [f.result() for f in futures]
    table = [row for _, row in results]
    best = int(np.argmin([row.icl_val_b for row in table]))
    return results[best][0], table
