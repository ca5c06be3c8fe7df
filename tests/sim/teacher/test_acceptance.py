"""sim.teacher.acceptance: the teacher's acceptance criterion at its edges."""

import pytest

from sim.objects import OBJECTS
from sim.teacher import acceptance


def _calibration(true_a: int, true_b: int, grip: float, n: int = 100, grip_b: float | None = None) -> dict:
    types = {"a": {"trials": n, "n_type_true": true_a, "median_grip_force": grip},
             "b": {"trials": n, "n_type_true": true_b, "median_grip_force": grip if grip_b is None else grip_b}}
    return {"types": types, "overall": {"trials": 2 * n, "n_type_true": true_a + true_b, "median_grip_force": grip}}


def test_holding_needs_ninety_percent_overall_and_eighty_per_type_as_their_type():
    assert acceptance.judge(_calibration(100, 80, 10.0), 5.0)[0]  # 180/200 = 90 %, a type at 80 %
    assert not acceptance.judge(_calibration(100, 79, 10.0), 5.0)[0]  # 179/200
    assert not acceptance.judge(_calibration(89, 90, 10.0), 5.0)[0]  # both types >= 80 %, 179/200 overall
    assert acceptance.judge(_calibration(81, 99, 10.0), 5.0)[0]
    one_type_short = _calibration(100, 100, 10.0)
    one_type_short["types"]["a"]["n_type_true"] = 79  # overall still 200/200
    assert not acceptance.judge(one_type_short, 5.0)[0]


def test_grip_limit_is_ten_weights_plus_ten_newtons_inclusive():
    weight = 0.6 * 9.81
    limit = 10 * weight + 10
    assert acceptance.judge(_calibration(100, 100, limit), weight) == (True, True, pytest.approx(limit))
    assert not acceptance.judge(_calibration(100, 100, limit + 1e-9), weight)[1]
    assert not acceptance.judge(_calibration(100, 100, float("nan")), weight)[1]  # no successes


def test_every_type_must_grip_within_the_limit_not_only_the_objects_median():
    weight = 0.4 * 9.81
    limit = 10 * weight + 10
    assert acceptance.judge(_calibration(100, 100, 20.0, grip_b=limit), weight)[1]
    # the object's median (20 N) is well inside; one type over the limit fails the object
    assert not acceptance.judge(_calibration(100, 100, 20.0, grip_b=limit + 1e-9), weight)[1]
    assert not acceptance.judge(_calibration(100, 100, 20.0, grip_b=float("nan")), weight)[1]  # a type never held


def test_an_exempt_type_is_left_out_of_both_holding_counts_and_not_of_the_grip():
    exempt = {"b": "cannot be judged"}
    assert acceptance.judge(_calibration(90, 0, 10.0), 5.0, exempt)[0]  # 90/100 over the judged type
    assert not acceptance.judge(_calibration(89, 100, 10.0), 5.0, exempt)[0]  # 89/100, though 189/200 in all
    assert not acceptance.judge(_calibration(100, 100, 10.0, grip_b=61.0), 5.0, exempt)[1]  # limit 60 N
    with pytest.raises(ValueError, match=r"exempt: no grasp type \['c'\]"):
        acceptance.judge(_calibration(100, 100, 10.0), 5.0, {"c": "?"})


def test_the_bottles_neck_pinch_is_the_only_exempt_type_and_the_table_names_it():
    exempt = {(o.name, t): why for o in OBJECTS.values() for t, why in o.not_judgeable.items()}
    assert list(exempt) == [("spray_bottle", "neck_precision")]
    summary = {"trials": 100, "n_type_true": 15, "median_grip_force": 20.0, "success": 0.4, "wilson_low": 0.3,
               "wilson_high": 0.5, "synergy": "precision", "reasons": {"ok": 40, "slip": 60},
               "auto": {"n_own_synergy": 9, "n_type_true": 0}}
    run = {"types": {"neck_precision": summary, "base_front": {**summary, "n_type_true": 95}},
           "overall": {**summary, "trials": 200, "n_type_true": 110}}
    results = {"n_per_type": 100, "seed": 0, "code_version": "x",
               "objects": {"spray_bottle": {"noise_off": run, "noise_on": run, "pass": True, "grip_pass": True,
                                            "grip_limit": 59.1, "holding_exempt": {"neck_precision": exempt["spray_bottle", "neck_precision"]}}}}
    assert "- spray_bottle: holding PASS (95/100 type-true over the judged types; neck_precision exempt: a two-finger" \
        in acceptance.markdown(results)
