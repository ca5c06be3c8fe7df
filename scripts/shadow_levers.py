"""Why the Shadow Hand holds less: its verdicts on the teacher's postures under variants of one lever each.

Each variant changes one thing of the published Shadow Hand (``hand="shadow"``, approach on):
its servo gains (the wheel's kp = 1, which the hand contract refuses and which is measured
here with that bound lifted; a servo saturating at 0.02 rad instead of 0.045), its strength
(force limits x2), the grip rule (no human-range grip: the hand squeezes with all it has), the
push (0.5 m g instead of 1 m g), or the placement (as placed, no approach). The postures are
the teacher's, ``--per-type`` of every type at ``--seed``. One JSON line per variant goes to
``--out`` (rewritten atomically as each finishes; a rerun skips the variants already there).

Usage::

    python scripts/shadow_levers.py --per-type 10 --seed 4711 --out runs/shadow_levers.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections import Counter
from pathlib import Path

from graspaff.files import atomic_write_text, read_jsonl
from graspaff.pipeline.arguments import object_list, script_status
from sim.objects import OBJECTS

#: name -> (saturation error in rad or "wheel" for kp = 1, force-limit factor, protocol)
VARIANTS = {
    "published": (0.045, 1.0, "default:approach=true"),
    "as placed": (0.045, 1.0, "default"),
    "wheel servos (kp 1)": ("wheel", 1.0, "default:approach=true"),
    "stiffer servos (0.02 rad)": (0.02, 1.0, "default:approach=true"),
    "force limits x2": (0.045, 2.0, "default:approach=true"),
    "no human-range grip": (0.045, 1.0, "default:approach=true,human_grip=false"),
    "push 0.5 m g": (0.045, 1.0, "default:approach=true,push_load=0.5"),
}


def _variant_hand(index: int, saturation, strength: float):
    """The Shadow Hand with its servos' gains and force limits changed (checked by the contract
    except for the saturation bound that the wheel's own servos break)."""
    import functools

    from dm_control import mjcf

    import sim.hand_contract
    import sim.shadow_hand as shadow

    def build(saturation_error, strength) -> mjcf.RootElement:
        text, meshes = shadow.shadow_hand_xml(saturation_error, strength)
        return mjcf.from_xml_string(text, assets=meshes)

    # the contract resolves a model builder by name: this variant's is registered for the run
    shadow.lever_variant = functools.partial(build, None if saturation == "wheel" else saturation, strength)
    if saturation == "wheel":
        sim.hand_contract.MAX_SATURATION_ERROR = float("inf")
    return dataclasses.replace(sim.hand_contract.get_hand("shadow"), model="sim.shadow_hand:lever_variant",
                               name=f"shadow_lever_{index}")  # its own name: its own cached scene


def measure(name: str, objects: tuple[str, ...], per_type: int, seed: int, threads: int | None) -> dict:
    """Successes per object and grasp type, and the failure reasons, of one variant."""
    import sim.hand_contract
    from sim.grasp_protocol import parse_protocol
    from sim.grasp_test import evaluate_postures
    from sim.teacher.generate import demonstrate

    saturation, strength, protocol = VARIANTS[name]
    bound = sim.hand_contract.MAX_SATURATION_ERROR
    try:
        hand = _variant_hand(list(VARIANTS).index(name), saturation, strength)
        line = {"variant": name, "per_type": per_type, "seed": seed, "objects": {}}
        for obj in objects:
            demo = demonstrate(obj, per_type, seed=seed)
            res = evaluate_postures(obj, demo.obj_p_hand, demo.obj_q_hand, hand=hand, n_threads=threads,
                                    grasp_protocol=parse_protocol(protocol))
            line["objects"][obj] = {"successes": {g: int(res.success[demo.labels == k].sum())
                                                  for k, g in enumerate(demo.grasp_names)},
                                    "reasons": dict(Counter(str(r) for r in res.reason))}
    finally:
        sim.hand_contract.MAX_SATURATION_ERROR = bound
    return line


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...")
    parser.add_argument("--per-type", type=int, default=10, help="teacher postures per grasp type (default 10)")
    parser.add_argument("--seed", type=int, default=4711, help="seed of the teacher's postures (default 4711)")
    parser.add_argument("--threads", type=int, default=None, help="rollout threads (default: all CPUs)")
    parser.add_argument("--out", type=Path, required=True, help="JSON-lines output")
    args = parser.parse_args(argv)

    def run() -> None:
        lines = read_jsonl(args.out) if args.out.is_file() else []
        done = {(x["variant"], x["per_type"], x["seed"]) for x in lines}
        for name in VARIANTS:
            if (name, args.per_type, args.seed) in done:
                continue
            lines.append(measure(name, tuple(args.objects), args.per_type, args.seed, args.threads))
            atomic_write_text(args.out, "".join(json.dumps(x) + "\n" for x in lines))
            counts = lines[-1]["objects"]
            held = sum(sum(v["successes"].values()) for v in counts.values())
            print(f"{name:28s} {held} held of {sum(args.per_type * len(v['successes']) for v in counts.values())}",
                  flush=True)

    return script_status(run)


if __name__ == "__main__":
    raise SystemExit(main())
