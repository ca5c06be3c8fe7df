"""The teacher against the physical grasp test (small samples; the full table is
``scripts/calibrate_teacher.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.objects import OBJECTS
from sim.teacher import Variability, demonstrate, physics_calibration

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

N_PER_TYPE = 5
#: Types far below the calibration criterion under the corrected grasp test (100 per type:
#: neck 9 %, docs/sim.md, "The corrected test: where it stands").
SHORT_OF_THE_CRITERION = {("spray_bottle", "neck_precision")}


@pytest.fixture(scope="module")
def calibration():
    return {name: physics_calibration(name, N_PER_TYPE, noise=False, seed=1, n_threads=2) for name in OBJECTS}


def test_every_grasp_type_holds_as_its_type_with_its_synergy(calibration):
    total = sum(c["overall"]["n_type_true"] for c in calibration.values())
    n = sum(c["overall"]["trials"] for c in calibration.values())
    assert n == N_PER_TYPE * sum(len(s.grasp_types) for s in OBJECTS.values())
    # the criterion is >= 90 % overall, >= 80 % per type, type-true, on 100 postures per type
    # (scripts/calibrate_teacher.py); on 5 per type the suite asks for >= 70 % overall and no
    # type below 3 of 5 but the two the retune has not reached
    assert total / n >= 0.70, {k: c["overall"]["n_type_true"] for k, c in calibration.items()}
    for name, c in calibration.items():
        for t, r in c["types"].items():
            assert r["trials"] == N_PER_TYPE
            if (name, t) in SHORT_OF_THE_CRITERION:  # pinned as they are: fails when one improves
                assert r["n_type_true"] <= 2, (name, t, r)
            else:
                assert r["n_type_true"] >= 3, (name, t, r)
            assert 0 <= r["n_type_true"] <= r["successes"]
            assert sum(r["contact_classes"].values()) == r["successes"]
            if (name, t) != ("spray_bottle", "neck_precision"):  # auto_synergy: the palm behind the neck
                assert r["auto"]["n_own_synergy"] >= N_PER_TYPE - 1, (name, t, r["auto"])
                assert r["auto"]["n_type_true"] >= r["n_type_true"] - (N_PER_TYPE - r["auto"]["n_own_synergy"])


def test_validate_in_sim_keeps_only_holding_postures():
    # a teacher whose aperture jumps by centimetres from frame to frame: many postures
    # penetrate or miss (at 1.5 cm the guarded close of issue 20's test still holds all 12)
    clumsy = Variability(aperture_sd_m=(0.0, 0.0, 0.04), correlation_time_s=0.001)
    d = demonstrate("hammer", 6, seed=2, noise=False, validate_in_sim=True, variability=clumsy, n_threads=2)
    tested = d.params["sim_validation"]
    kept = d.counts()
    for k, name in enumerate(d.grasp_names):
        assert tested[name]["trials"] == 6
        assert kept[name] == tested[name]["successes"]
        assert d.sim_success_rate[k] == pytest.approx(tested[name]["successes"] / 6)
    assert 0 < len(d) < 12  # the filter removed the clumsy ones
    assert np.all(np.isfinite(d.sim_success_rate))


def test_calibration_takes_a_protocol():
    """The calibration (and the tuning) judge by the grasp protocol they are given, not a fixed one."""
    from sim.grasp_protocol import FORMER_PROTOCOL

    a = physics_calibration("hammer", 2, noise=False, seed=1, n_threads=2)
    b = physics_calibration("hammer", 2, noise=False, seed=1, n_threads=2, grasp_protocol=FORMER_PROTOCOL)
    assert a["index"] == b["index"]  # the same postures
    assert a["displacement"] != b["displacement"]


def test_settle_family_converges_to_a_clear_nominal_pose():
    """Settling moves a family's nominal pose to where its closed hand held the object, by less
    each iteration, and leaves the open hand clear of the object. (It does not by
    itself shrink the release jump of every family: measured on this one, 6.3 -> 6.9 mm; it
    served as a start for the search, docs/teacher.md.)"""
    import dataclasses

    from scipy.spatial.transform import Rotation

    from sim.placement import placement_penetration
    from sim.teacher import grasp_family
    from sim.teacher.calibration import settle_family

    fam = grasp_family("spray_bottle", "base_front")
    off = dataclasses.replace(
        fam,
        obj_R_hand0=fam.obj_R_hand0 @ Rotation.from_rotvec(np.radians([6.0, -4.0, 0.0])).as_matrix(),
        hand_s0=fam.hand_s0 + [0.004, -0.003, 0.0],
    )
    settled, history = settle_family(off, iterations=2, n_threads=1)
    assert len(history) == 2 and 0 < history[1]["shift_mm"] < history[0]["shift_mm"], history
    assert history[0]["shift_mm"] > 3.0  # it moved the perturbed pose back by millimetres
    p = settled.nominal()
    assert placement_penetration("spray_bottle", p.obj_p_hand, p.obj_q_hand)[0] == 0.0


def test_heldout_rate_counts_type_true_successes_on_its_own_draws():
    from sim.teacher import grasp_family
    from sim.teacher.calibration import heldout_rate

    fam = grasp_family("spoon", "tip")
    a = heldout_rate(fam, n=6, n_threads=2)
    assert a == heldout_rate(fam, n=6, n_threads=2)  # its draws are fixed by its seed
    assert 0.0 <= a["true"] <= a["ok"] <= 1.0 and sum(a["reasons"].values()) == 6
    assert sum(a["classes"].values()) == round(6 * a["ok"]) and a["true"] >= 4 / 6
    spoon = OBJECTS["spoon"].mass * 9.81
    assert 0.0 < a["grip_median"] < 10 * spoon + 10  # the human range of grip (10 m g + 10 N) for the 10.5 g spoon


def test_the_trigger_grasp_puts_the_index_tip_on_the_trigger():
    """``trigger_power`` is a wrap of the neck with the index finger on the trigger (docs/spec.md §5):
    the tuned family must close with the index finger (its tip or middle segment, as a person
    pulls a trigger) touching the trigger; a wider search held more often with the middle
    finger there and the index on the head."""
    from sim.grasp_test import close_hand

    d = demonstrate("spray_bottle", 400, noise=False, seed=4)
    rows = np.flatnonzero(d.labels == d.grasp_names.index("trigger_power"))[::100]
    for i in rows:
        scene, data = close_hand("spray_bottle", d.obj_p_hand[i : i + 1], d.obj_q_hand[i : i + 1], "power")
        names = [(scene.model.geom(g1).name, scene.model.geom(g2).name)
                 for g1, g2 in zip(data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon])]  # fmt: skip
        on_trigger = {a.rsplit("/", 1)[-1] for pair in names for a in pair if "trigger" in {n.rsplit("/", 1)[-1] for n in pair}}
        assert on_trigger & {"index_distal", "index_middle"}, (i, sorted(on_trigger))
