"""select_model: the combinations, executor independence, the choice on two rings."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from graspaff import AffordanceMixture, combinations, select_model, two_rings


@pytest.fixture(scope="module")
def sets():
    def pair(d):
        return d.obj_p_hand, d.obj_q_hand

    train = two_rings(500, random_state=0)
    return train, pair(train), pair(two_rings(125, random_state=1)), pair(two_rings(125, random_state=2))


def test_combinations_count():
    assert len(combinations(3)) == 9
    assert len(combinations(10)) == 65
    assert len(set(combinations(5))) == len(combinations(5))
    assert all(1 <= nw + ng <= 4 and nw >= 0 and ng >= 0 for nw, ng in combinations(4))


def test_select_model_picks_two_girdles_and_ignores_executor(sets):
    truth, train, val_a, val_b = sets
    kw = dict(n_init=10, max_iter=20, fixed_offset=truth.hand_s.mean(axis=0))
    model, table = select_model(train, val_a, val_b, 3, random_state=5, **kw)
    assert [(r.n_watson, r.n_girdle) for r in table] == combinations(3)
    assert (model.n_watson, model.n_girdle) == (0, 2)
    best = min(table, key=lambda r: r.icl_val_b)
    assert (best.n_watson, best.n_girdle) == (0, 2)
    assert best.icl_val_b == pytest.approx(model.icl(*val_b))
    assert best.n_parameters == model.n_parameters()
    with ThreadPoolExecutor(max_workers=2) as pool:
        model_t, table_t = select_model(train, val_a, val_b, 3, random_state=5, executor=pool, **kw)
    assert table_t == table
    assert model_t.to_dict() == model.to_dict()
    # The seed really flows into the fits: unconverged single attempts differ by seed.
    quick = dict(n_init=1, max_iter=2)
    _, t5 = select_model(train, val_a, val_b, 2, random_state=5, **quick)
    _, t6 = select_model(train, val_a, val_b, 2, random_state=6, **quick)
    assert [r.train_ell for r in t5] != [r.train_ell for r in t6]

def test_combination_result_does_not_depend_on_max_components(sets):
    _, train, val_a, val_b = sets
    _, small = select_model(train, val_a, val_b, 1, random_state=3, n_init=3, max_iter=5)
    _, large = select_model(train, val_a, val_b, 2, random_state=3, n_init=3, max_iter=5)
    assert small == large[: len(small)]


def test_select_model_bad_input(sets):
    _, train, val_a, val_b = sets
    with pytest.raises(ValueError, match="max_components"):
        select_model(train, val_a, val_b, 0)
    with pytest.raises(ValueError, match="val_a"):
        select_model(train, val_a[0], val_b, 2)
    with pytest.raises(ValueError, match="n_watson"):
        select_model(train, val_a, val_b, 2, n_watson=1)
    with pytest.raises(ValueError, match="offset"):
        select_model(train, val_a, val_b, 2, offset="sometimes")
    with pytest.raises(ValueError, match="random_state"):
        select_model(train, val_a, val_b, 2, random_state=-1)
    assert isinstance(AffordanceMixture().get_params()["n_init"], int)
    assert np.isfinite(select_model(train, val_a, val_b, 1, n_init=2, max_iter=2)[1][0].icl_val_a)


def test_select_model_races_only_when_asked(sets):
    _, train, val_a, val_b = sets
    kw = dict(random_state=4, n_init=6, max_iter=8)
    plain, plain_table = select_model(train, val_a, val_b, 2, **kw)
    raced, raced_table = select_model(train, val_a, val_b, 2, race=(3, 2), **kw)
    again, again_table = select_model(train, val_a, val_b, 2, race=None, **kw)
    assert again_table == plain_table
    assert [(r.n_watson, r.n_girdle) for r in raced_table] == [(r.n_watson, r.n_girdle) for r in plain_table]
    assert raced_table != plain_table  # 2 of 6 attempts go on: some combination ends elsewhere
    with pytest.raises(ValueError, match="race must be"):
        select_model(train, val_a, val_b, 2, race=(3, 7), **kw)
