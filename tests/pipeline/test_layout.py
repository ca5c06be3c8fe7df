"""graspaff.pipeline.layout: the ceilings the physical judgement uses, and the types it leaves
unjudged, as the bounds file names them."""

import pytest

from graspaff.exceptions import InputError
from graspaff.pipeline.layout import check_bounds, judged_ceilings, type_ceilings
from graspaff.pipeline.report.sections import per_type_section
from sim.objects import OBJECTS

SUMMARY = {"success": 0.5, "ci": [0.4, 0.6], "reasons": {}}


def _bounds(obj: str, **extra) -> dict:
    """Bounds as the bounds task writes them (``not_judgeable`` from the object's grasp types)."""
    names = [t.name for t in OBJECTS[obj].grasp_types]
    unjudged = OBJECTS[obj].not_judgeable
    auto = {**SUMMARY, "per_group": [{"trials": 10, "success": 0.95 - 0.05 * k, "ci": [0.5, 1.0]}
                                     for k in range(len(names))]}
    return {"object": obj, "grasp_names": names, "not_judgeable": unjudged, "ceiling_auto": auto,
            "ceiling_own": SUMMARY, "floor": SUMMARY, **extra}


def test_a_type_the_grasp_test_cannot_judge_has_no_ceiling_in_the_judgement_and_the_others_keep_theirs():
    bottle = _bounds("spray_bottle")
    neck = bottle["grasp_names"].index("neck_precision")
    judged = judged_ceilings(bottle)
    assert judged[neck] is None
    assert [c for k, c in enumerate(judged) if k != neck] == [c for k, c in enumerate(type_ceilings(bottle)) if k != neck]
    assert judged_ceilings(_bounds("hammer")) == type_ceilings(_bounds("hammer"))
    before = {k: v for k, v in bottle.items() if k != "not_judgeable"}  # bounds made before the decision
    assert judged_ceilings(before) == type_ceilings(before)
    assert judged_ceilings(None) is None


@pytest.mark.parametrize("unjudged", [["neck_precision"], {"neck": "a reason"}, {"neck_precision": ""}])
def test_bounds_naming_an_unknown_type_or_no_reason_are_refused(unjudged):
    check_bounds(_bounds("spray_bottle"), "b.json")
    with pytest.raises(InputError, match=r"b.json: not_judgeable: must map grasp types of grasp_names"):
        check_bounds(_bounds("spray_bottle", not_judgeable=unjudged), "b.json")


def test_the_report_marks_a_type_that_cannot_be_judged_and_says_why():
    text = "\n".join(per_type_section([], {"spray_bottle": _bounds("spray_bottle")}, ["spray_bottle"], ["learned"]))
    assert "- spray_bottle neck_precision: not judgeable, a two-finger pinch" in text
    assert "top_left: not judgeable" not in text
