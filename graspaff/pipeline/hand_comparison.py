"""The same postures closed by several hands: does an affordance demonstrated by a person hold in a robot's hand?

Per object and hand (docs/hands.md) the grasp test runs on

* ``teacher``: the teacher's postures (``sim.teacher.demonstrate``, ``per_type`` of every grasp
  type, tracker noise on), closed with ``auto``, under the default grasp protocol: placed where
  the person's hand was;
* ``teacher_approach``: the same postures with the protocol's approach (``approach=true``: the
  hand backs off along its −z until it does not penetrate, up to 5 cm, then closes), as a robot
  executing a demonstrated pose would: a bigger hand starts clear of the object;
* ``floor``: ``floor`` random postures (``sim.floor.sample_postures``), ``auto``: the success
  any placement earns by chance, per hand;
* ``model`` (given a models folder): ``samples`` postures sampled from the object's learned
  model: ``OBJECT.json`` in the folder (``graspaff fit``), or, in an experiment's folder
  (``graspaff experiment``, it holds ``config.json``), the chosen model of run ``run`` and
  ``algorithm``.

Every hand gets the same postures (they are drawn from the seed, the object and the source
only), so each row compares the hands on identical input. Results go to ``OUT/results.jsonl``,
one line per (object, hand, source), rewritten atomically as each finishes; a rerun skips what
is there (resume); ``OUT/comparison.md`` is the table of every line.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from graspaff.exceptions import InputError
from graspaff.files import atomic_write_text, read_jsonl
from graspaff.pipeline.layout import model_relpath
from sim.objects import OBJECTS

SOURCES = ("teacher", "teacher_approach", "floor", "model")
"""The posture sources, in the table's order."""


@dataclasses.dataclass(frozen=True)
class Comparison:
    """What to compare: objects, hands (names or folders), posture counts, the models (a folder
    of ``OBJECT.json``, or an experiment's folder with the ``run`` and ``algorithm`` whose models
    are taken; ``None``: no model rows), the seed, the rollout threads and the output folder."""

    out: Path
    objects: tuple[str, ...] = tuple(OBJECTS)
    hands: tuple[str, ...] = ("human", "shadow")
    per_type: int = 20
    floor: int = 200
    models: Path | None = None
    samples: int = 200
    run: int = 0
    algorithm: str = "learned"
    seed: int = 0
    threads: int | None = None

    def model_path(self, name: str) -> Path:
        """The learned model of ``name`` that the ``model`` rows sample from."""
        if (self.models / "config.json").is_file():
            return self.models / model_relpath(name, self.run, self.algorithm)
        return self.models / f"{name}.json"

    def settings(self) -> dict:
        """What a results line depends on besides its object, hand and source."""
        return {"per_type": self.per_type, "floor": self.floor, "samples": self.samples, "seed": self.seed,
                "models": None if self.models is None else str(self.models), "run": self.run,
                "algorithm": self.algorithm}


def _postures(name: str, source: str, plan: Comparison):
    """Postures (p, q), per-posture group labels and group names of one object and source."""
    rng = np.random.default_rng(np.random.SeedSequence([plan.seed, list(OBJECTS).index(name), SOURCES.index(source)]))
    if source in ("teacher", "teacher_approach"):
        from sim.teacher.generate import demonstrate

        demo = demonstrate(name, plan.per_type, seed=plan.seed)
        return demo.obj_p_hand, demo.obj_q_hand, demo.labels, list(demo.grasp_names)
    if source == "floor":
        from sim.floor import sample_postures

        p, q = sample_postures(name, plan.floor, rng)
        return p, q, np.zeros(len(p), dtype=np.int64), ["random"]
    from graspaff.mixture import AffordanceMixture

    model = AffordanceMixture.load(plan.model_path(name), object_name=name)
    p, q, labels = model.sample(plan.samples, random_state=int(rng.integers(2**31)))
    return p, q, np.asarray(labels), [f"component {j} ({k})" for j, k in enumerate(model.kinds_)]


def run_one(name: str, hand: str, source: str, plan: Comparison, postures: tuple) -> dict:
    """The grasp test of one object, hand and source on ``postures`` (:func:`_postures`),
    summarised per group (grasp type or component)."""
    from sim.grasp_protocol import DEFAULT_PROTOCOL
    from sim.grasp_test import evaluate_postures

    protocol = dataclasses.replace(DEFAULT_PROTOCOL, approach=source == "teacher_approach")
    p, q, labels, groups = postures
    start = time.perf_counter()
    res = evaluate_postures(name, p, q, synergy="auto", seed=plan.seed, n_threads=plan.threads,
                            grasp_protocol=protocol, hand=hand)
    seconds = time.perf_counter() - start
    rows = []
    for k, group in enumerate(groups):
        s = res.summary(mask=labels == k)
        rows.append({"group": group, "trials": s["trials"], "successes": s["successes"],
                     "reasons": {r: c for r, c in s["reasons"].items() if c},
                     "contact_classes": s["contact_classes"],
                     # JSON has no NaN: a group without successes has no grip
                     "median_grip_force": s["median_grip_force"] if s["successes"] else None})
    total = res.summary()
    return {"object": name, "hand": hand, "source": source, "trials": total["trials"],
            "successes": total["successes"], "reasons": {r: c for r, c in total["reasons"].items() if c},
            "groups": rows, "seconds": seconds, "settings": plan.settings()}


def table(lines: list[dict], hands: list[str]) -> str:
    """Markdown: per object, source and group, ``successes/trials`` of every hand."""
    out = ["# The same postures closed by each hand", "",
           "`successes/trials` per grasp type (teacher), component (model) or for random postures "
           "(floor); in brackets the commonest failure. Written by `scripts/compare_hands.py`.", "",
           "| object | source | group | " + " | ".join(hands) + " |",
           "| --- | --- | --- | " + " | ".join("---" for _ in hands) + " |"]
    found = {(line["object"], line["source"], line["hand"]): line for line in lines}
    for name in dict.fromkeys(line["object"] for line in lines):
        for source in SOURCES:
            first = next((found[(name, source, h)] for h in hands if (name, source, h) in found), None)
            if first is None:
                continue
            for k, group in enumerate(g["group"] for g in first["groups"]):
                cells = []
                for h in hands:
                    line = found.get((name, source, h))
                    if line is None:
                        cells.append("—")
                        continue
                    g = line["groups"][k]
                    failures = {r: c for r, c in g["reasons"].items() if r != "ok"}
                    worst = max(failures, key=failures.get, default=None)
                    cells.append(f"{g['successes']}/{g['trials']}" + (f" ({worst})" if worst else ""))
                out.append(f"| {name} | {source} | {group} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def compare(plan: Comparison) -> list[dict]:
    """Run every (object, source, hand) of ``plan`` not yet in ``plan.out``; return every line."""
    from sim.hand_contract import get_hand

    for key in ("per_type", "floor", "samples"):
        if getattr(plan, key) < 1:
            raise InputError(f"must be >= 1, got {getattr(plan, key)}", field=key.replace("_", "-"))
    hands = list(plan.hands)
    for hand in hands:
        get_hand(hand)
    sources = [s for s in SOURCES if s != "model" or plan.models is not None]
    if plan.models is not None:
        for name in plan.objects:
            if not plan.model_path(name).is_file():
                raise InputError(f"no model {plan.model_path(name).relative_to(plan.models)} in the models folder",
                                 path=plan.models, field="models")
    plan.out.mkdir(parents=True, exist_ok=True)
    path = plan.out / "results.jsonl"
    lines = read_jsonl(path) if path.is_file() else []
    settings = plan.settings()
    for line in lines:
        if line["settings"] != settings:
            raise InputError(f"holds results of other settings ({line['settings']}, not {settings}): "
                             "give another output folder", path=path)
    done = {(line["object"], line["hand"], line["source"]) for line in lines}
    for name in plan.objects:
        for source in sources:
            missing = [hand for hand in hands if (name, hand, source) not in done]
            # drawn once for every hand: the same postures, and the teacher or model read once
            postures = _postures(name, source, plan) if missing else None
            for hand in missing:
                line = run_one(name, hand, source, plan, postures)
                lines.append(line)
                atomic_write_text(path, "".join(json.dumps(x) + "\n" for x in lines))
                print(f"{name:13s} {source:16s} {hand:8s} {line['successes']}/{line['trials']} "
                      f"{line['reasons']} {line['seconds']:.0f} s", flush=True)
    atomic_write_text(plan.out / "comparison.md", table(lines, hands))
    print(plan.out / "comparison.md")
    return lines


