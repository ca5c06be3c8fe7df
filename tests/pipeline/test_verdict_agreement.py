"""graspaff.pipeline.verdict_agreement: the posture mix, the agreement it computes, and that it
catches a grasp protocol that disagrees with the reference."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from graspaff.pipeline import verdict_agreement as va
from sim.grasp_protocol import parse_protocol
from sim.results import GraspResults

REPO = Path(__file__).resolve().parents[2]
# a test blind to turning: on the test of issue 20 the pushes of m g alone slip none of these
# 30 hammer postures (push_load=0 gave the reference's verdicts), the turn limit slips several
CANDIDATE = "reference:max_rotation=3.2"


def _results(success, reason=None) -> GraspResults:
    success = np.asarray(success, dtype=bool)
    n = success.size
    reason = np.where(success, "ok", "slip") if reason is None else np.asarray(reason)
    nan = np.full(n, np.nan)
    return GraspResults(
        object_name="hammer", success=success, reason=reason, displacement=nan, rotation=nan,
        n_contact_bodies=np.zeros(n, dtype=np.int64), penetration=np.zeros(n), synergy=np.full(n, "auto"),
        closed_with=np.full(n, "power"), palm_clearance=nan, settle_displacement=nan, settle_rotation=nan,
        push_displacement=np.full((n, 6), np.nan), push_rotation=np.full((n, 6), np.nan), push_time=np.full((n, 6), np.nan),
        close_displacement=nan, close_rotation=nan,
        push_grip_force=np.full((n, 6), np.nan), grip_force=nan,
        grip_force_target=nan, contact_set=((),) * n, contact_class=np.full(n, "other"), approach_offset=np.zeros(n),
    )


def _judged(flips_to_fail: int = 0, flips_to_pass: int = 0, criteria=va.CRITERIA) -> dict:
    """:func:`va.agreement` under ``criteria`` of 500 teacher postures that hold and 500 random ones
    that fail (the reference) against the same with the first ``flips_to_fail`` teacher verdicts
    failed and the first ``flips_to_pass`` random ones passed (the candidate)."""
    src = np.array(["teacher"] * 500 + ["random"] * 500)
    ref = np.r_[np.ones(500, bool), np.zeros(500, bool)]
    cand = ref.copy()
    cand[:flips_to_fail] = False
    cand[500 : 500 + flips_to_pass] = True
    return va.agreement({"hammer": src}, {"hammer": _results(ref)}, {"hammer": _results(cand)}, criteria)


def test_agreement_counts_verdicts_per_object_and_source_and_applies_every_criterion():
    same = _judged()
    assert same["passed"] and same["agreement"] == 1.0
    assert same["objects"]["hammer"]["sources"]["teacher"]["reference_success"] == 1.0
    # five flips in 1000 postures: 99.5 % agreement and the object 0.5 points off, at the edges
    five = _judged(5)
    assert five["agreement"] == 0.995 and five["passed"], five["failures"]
    assert five["objects"]["hammer"]["reasons"]["ok -> slip"] == 5
    assert _judged(6)["failures"] == ["hammer: success differs by -0.6 points", "overall agreement 99.40 % < 99.5 %"]
    # flips that cancel in the success fraction still count against the agreement
    cancel = _judged(6, 6)
    assert cancel["failures"] == ["hammer: agreement 98.80 % < 99 %", "overall agreement 98.80 % < 99.5 %"]
    # a source more than 2 points off fails even where the object as a whole does not
    assert _judged(11, 11)["failures"][:2] == ["hammer/teacher: success differs by -2.2 points",
                                               "hammer/random: success differs by +2.2 points"]


def test_the_convergence_criteria_at_their_edges():
    """97 % agreement per object and overall, every object's success within 2 points; no bound per source."""

    def judged(flips_to_fail: int = 0, flips_to_pass: int = 0) -> dict:
        return _judged(flips_to_fail, flips_to_pass, va.CONVERGENCE_CRITERIA)

    assert judged(20)["passed"]  # 2.0 points, 98 % agreement
    assert judged(21)["failures"] == ["hammer: success differs by -2.1 points"]
    assert judged(15, 15)["passed"]  # 97.0 %, the success unchanged, each source 3 points off
    assert judged(16, 15)["failures"] == ["hammer: agreement 96.90 % < 97 %", "overall agreement 96.90 % < 97 %"]
    with pytest.raises(ValueError, match="criteria: unknown bounds"):
        _judged(criteria={"per_type": 0.9})


def _measure(out, n_threads=None):
    return va.measure(out, ["hammer"], 30, 0, ("reference", parse_protocol("reference")),
                      (CANDIDATE, parse_protocol(CANDIDATE)), n_threads)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("agreement")
    return out, _measure(out, n_threads=2)


def test_the_mix_draws_every_source_in_its_share(small_run):
    out, _ = small_run
    with np.load(out / "mix-hammer.npz") as z:
        src, perturbation, synergy = z["source"], z["perturbation"], z["synergy"]
        q = z["obj_q_hand"]
    counts = {s: int((src == s).sum()) for s in va.SOURCES}
    assert counts == {"teacher": 7, "teacher_noisy": 4, "learned": 6, "fixed": 6, "perturbed": 6, "random": 1}
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    moved = perturbation[src == "perturbed"]
    assert ((moved >= 0.005) & (moved <= 0.040)).sum() == 3 and ((moved >= 5) & (moved <= 30)).sum() == 3
    assert set(synergy[src == "teacher"]) <= {"precision", "power"} and set(synergy[src != "teacher"]) == {"auto"}


def test_a_protocol_blind_to_turning_is_caught(small_run):
    out, measured = small_run
    summary = json.loads((out / "agreement.json").read_text())
    assert not measured["passed"] and not summary["passed"]
    assert summary["candidate"] == CANDIDATE and summary["reference"] == "reference"
    reasons = summary["objects"]["hammer"]["reasons"]
    text = (out / "agreement.md").read_text()
    assert reasons.get("slip -> ok", 0) >= 1 and "NOT met" in text
    # the confusion table: a reference row of slips with some of them graded ok by the candidate
    row = next(ln for ln in text.splitlines() if ln.startswith("| slip |"))
    header = next(ln for ln in text.splitlines() if ln.startswith("| hammer | ok |"))
    assert int(row.split("|")[2]) == reasons["slip -> ok"] and header.split("|")[2].strip() == "ok"


def test_a_rerun_resumes_from_the_files(small_run, monkeypatch):
    out, measured = small_run
    import sim.grasp_test

    def refuse(*args, **kwargs):
        raise AssertionError("simulated again")

    monkeypatch.setattr(sim.grasp_test, "evaluate_postures", refuse)
    monkeypatch.setattr("sim.teacher.demonstrate", refuse)
    again = _measure(out)
    assert again["passed"] == measured["passed"] and again["objects"] == measured["objects"]


def test_the_command_line_exits_1_when_a_criterion_fails(small_run):
    """The script over the kept files (nothing simulated again): the tables, exit status 1."""
    out, _ = small_run
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "verdict_agreement.py"), "--objects", "hammer",
                           "--n", "30", "--candidate", CANDIDATE, "--out", str(out)],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 1, proc.stderr
    assert "NOT met" in proc.stdout and proc.stdout == (out / "agreement.md").read_text() + "\n"


def _record(settle_shift_mm: float = 0.0, push_turn_deg: float = 0.0, pushes: int = 3):
    """A trial's record: two samples per phase up to the settle, then ``pushes`` samples of push_+x;
    the object 1 mm along x from the hand, moved ``settle_shift_mm`` along y at the settle's last
    sample and turned ``push_turn_deg`` about z at the second push sample."""
    from sim.results import TrialRecord

    phases = ["close", "close", "grip", "grip", "release", "release", "settle", "settle"] + ["push_+x"] * pushes
    p = np.tile([0.001, 0.0, 0.0], (len(phases), 1))
    q = np.tile([1.0, 0.0, 0.0, 0.0], (len(phases), 1))
    p[7, 1] += settle_shift_mm / 1000
    if pushes > 1:
        half = np.radians(push_turn_deg) / 2
        q[9] = [np.cos(half), 0.0, 0.0, np.sin(half)]
    return TrialRecord(time=np.arange(len(phases)) * 0.02, phase=np.array(phases), hand_p_obj=p, hand_q_obj=q)


def test_phase_divergence_finds_the_phase_where_two_runs_part():
    ref = dataclasses.replace(_results([True, True, True]), records=(_record(), _record(), _record()))
    cand = dataclasses.replace(_results([True, False, True]),
                               records=(_record(), _record(settle_shift_mm=2.0), _record(push_turn_deg=3.0, pushes=2)))
    d = va.phase_divergence(ref, cand)
    assert d["phases"] == ["close", "grip", "release", "settle", "pushes"] and d["n_flipped"] == 1
    assert d["mm"]["median"][:3] == [0.0, 0.0, 0.0] and d["mm"]["over"] == [0, 0, 0, 1, 0]
    np.testing.assert_allclose(d["mm"]["flipped"], [0, 0, 0, 2.0, 0], atol=1e-9)  # the flipped trial parts at the settle
    assert d["deg"]["over"] == [0, 0, 0, 0, 1]  # the third turns in the push the two runs both reached
    np.testing.assert_allclose(max(d["deg"]["p90"]), 0.8 * 3.0, rtol=1e-6)
    with pytest.raises(ValueError, match="record=True"):
        va.phase_divergence(_results([True]), _results([True]))
    with pytest.raises(ValueError, match="3 reference trials against 1"):
        va.phase_divergence(ref, dataclasses.replace(_results([True]), records=(_record(),)))


def test_the_command_line_reports_the_divergence_of_recorded_runs(tmp_path):
    """A test against itself parts nowhere; the table is in the report and the summary."""
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "verdict_agreement.py"), "--objects", "hammer",
                           "--n", "6", "--reference", "default", "--candidate", "default", "--divergence",
                           "--threads", "1", "--out", str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    d = json.loads((tmp_path / "agreement.json").read_text())["divergence"]["hammer"]
    assert d["n"] == 6 and d["n_flipped"] == 0 and d["mm"]["over"] == [0] * 5
    assert "| hammer | settle | 0.000 mm, 0.00° | 0.00 mm, 0.00° | 0, 0 | – |" in proc.stdout
    # the table again from the kept summary, whose NaN (nothing flipped) JSON holds as null
    summary = json.loads((tmp_path / "agreement.json").read_text())
    assert va.markdown(summary) == (tmp_path / "agreement.md").read_text()
