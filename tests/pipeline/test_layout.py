"""graspaff.pipeline.layout: the ceilings the physical judgement uses."""

from graspaff.pipeline.layout import judged_ceilings, type_ceilings
from graspaff.pipeline.report.sections import per_type_section
from sim.objects import OBJECTS


def _bounds(obj: str) -> dict:
    names = [t.name for t in OBJECTS[obj].grasp_types]
    return {"object": obj, "grasp_names": names,
            "ceiling_auto": {"per_group": [{"success": 0.95 - 0.05 * k} for k in range(len(names))]}}


def test_a_type_the_grasp_test_cannot_judge_has_no_ceiling_in_the_judgement_and_the_others_keep_theirs():
    bottle = _bounds("spray_bottle")
    neck = bottle["grasp_names"].index("neck_precision")
    judged = judged_ceilings(bottle)
    assert judged[neck] is None
    assert [c for k, c in enumerate(judged) if k != neck] == [c for k, c in enumerate(type_ceilings(bottle)) if k != neck]
    assert judged_ceilings(_bounds("hammer")) == type_ceilings(_bounds("hammer"))
    imported = {**_bounds("hammer"), "object": "my_mug"}  # an object folder: nothing known to exempt
    assert judged_ceilings(imported) == type_ceilings(imported)
    assert judged_ceilings(None) is None


def test_the_report_marks_a_type_that_cannot_be_judged_and_says_why():
    text = "\n".join(per_type_section([], {"spray_bottle": _bounds("spray_bottle")}, ["spray_bottle"], ["learned"]))
    assert "- spray_bottle neck_precision: not judgeable, a two-finger pinch" in text
    assert "top_left: not judgeable" not in text
