"""Tune a hand's closing synergies on the teacher's postures: a seeded (1+1) evolution strategy.

A new hand (docs/hands.md) needs ``precision`` and ``power`` targets that close it on the
postures people demonstrate. This search changes those two target vectors only (``open``, the
grasp protocol, the postures and the hand's model stay as they are) and keeps a candidate when it
scores at least as well as the best so far:

* **score**: the mean over every object's grasp types of the fraction of the type's teacher
  postures (``sim.teacher.demonstrate`` at ``tuning_seed``) that succeed when closed with
  ``auto``, so that an object with six types weighs no more than one with two;
* **candidate**: the best targets plus a normal step (``step`` rad, on each target with
  probability ``mutation_rate``), clipped to the servos' control ranges; the step shrinks by
  ``shrink`` after ``patience`` candidates in a row that did not improve (a search that has
  found the region refines it).

Every random choice flows from ``seed``; every candidate is one line of the log (``log``:
JSON lines, appended atomically), and a search given the log of an interrupted one replays it
and continues with the same numbers it would have drawn. The score is measured on tuning seeds;
a hand's published figures must come from other seeds (the held-out calibration,
``scripts/compare_hands.py``).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from graspaff.files import atomic_write_text, read_jsonl
from sim.grasp_protocol import DEFAULT_PROTOCOL, GraspProtocol
from sim.hand_contract import CLOSING_SYNERGIES, HandSpec, get_hand


def with_synergies(hand: HandSpec, targets: dict[str, Sequence[float]]) -> HandSpec:
    """``hand`` with the closing synergies in ``targets`` replaced (each one target per actuator)."""
    return dataclasses.replace(hand, synergies=tuple((name, tuple(float(v) for v in targets.get(name, values)))
                                                     for name, values in hand.synergies))  # fmt: skip


def teacher_score(hand: HandSpec, demos: dict, grasp_protocol: GraspProtocol = DEFAULT_PROTOCOL,
                  n_threads: int | None = None) -> tuple[float, dict[str, list[int]]]:
    """Mean per-type success of ``hand`` on ``demos`` (object -> Demonstrations) and, per
    object, the successes of each grasp type."""
    from sim.grasp_test import evaluate_postures

    fractions, counts = [], {}
    for name, demo in demos.items():
        res = evaluate_postures(name, demo.obj_p_hand, demo.obj_q_hand, hand=hand, synergy="auto",
                                grasp_protocol=grasp_protocol, n_threads=n_threads)
        counts[name] = []
        for k in range(len(demo.grasp_names)):
            mask = demo.labels == k
            counts[name].append(int(res.success[mask].sum()))
            fractions.append(res.success[mask].mean())
    return float(np.mean(fractions)), counts


def tune(hand: HandSpec | str, demos: dict, *, iterations: int, seed: int = 0, step: float = 0.3,
         mutation_rate: float = 0.4, shrink: float = 0.5, patience: int = 10,
         grasp_protocol: GraspProtocol = DEFAULT_PROTOCOL, log: Path | None = None, n_threads: int | None = None,
         score: Callable[..., tuple[float, dict]] = teacher_score) -> tuple[HandSpec, list[dict]]:
    """Search ``iterations`` candidates from ``hand``'s synergies; return the best hand and the log lines.

    Line 0 is the starting hand. With ``log`` an existing file is replayed (its candidates are
    not simulated again) and every new line is appended to it.
    """
    from sim.scene import load_scene

    hand = get_hand(hand)
    scene = load_scene(next(iter(demos)), hand)
    low, high = scene.model.actuator_ctrlrange[scene.hand_act].T
    rng = np.random.default_rng(seed)
    done = read_jsonl(log) if log is not None and log.is_file() else []
    lines: list[dict] = []

    def evaluate(targets: dict[str, np.ndarray], index: int) -> float:
        if index < len(done):
            line = done[index]
            if any(not np.allclose(line[n], targets[n]) for n in CLOSING_SYNERGIES):
                raise ValueError(f"log: line {index} of {log} is not what this search draws: another seed or start")
        else:
            value, counts = score(with_synergies(hand, targets), demos, grasp_protocol, n_threads)
            line = {"candidate": index, "score": value, "successes": counts,
                    **{n: np.round(targets[n], 6).tolist() for n in CLOSING_SYNERGIES}}
        lines.append(line)
        if log is not None and index >= len(done):
            atomic_write_text(log, "".join(json.dumps(x) + "\n" for x in lines))
        return float(line["score"])

    best = {n: np.round([hand.synergy(n)[a] for a in hand.actuators], 6) for n in CLOSING_SYNERGIES}
    best_score = evaluate(best, 0)
    stale = 0
    for index in range(1, iterations + 1):
        candidate = {}
        for n in CLOSING_SYNERGIES:
            change = rng.normal(0.0, step, best[n].size) * (rng.random(best[n].size) < mutation_rate)
            candidate[n] = np.round(np.clip(best[n] + change, low, high), 6)
        value = evaluate(candidate, index)
        if value >= best_score:
            stale = 0 if value > best_score else stale + 1
            best, best_score = candidate, value
        else:
            stale += 1
        if stale >= patience:
            step, stale = step * shrink, 0
    return with_synergies(hand, best), lines
