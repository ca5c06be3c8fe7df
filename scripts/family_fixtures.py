#!/usr/bin/env python
"""Known-good fixtures from the teacher's families: one posture per grasp type.

For every grasp type, the family's nominal posture (approach angle 0, the band's middle,
resting on the object) and the family's noise-free postures of ``--draws`` variability draws
are tested under the default protocol with the type's synergy. Of those that hold *as their type* (a precision type as a ``pinch``, a power type as
a ``wrap``; failing that, of those that hold at all, the class in the note) and whose two shifted copies fail as ``tests/sim/test_known_good.py`` asks
(15 cm back along the hand's -z: ``no_contact``; forward by 3 cm, or by the posture's palm
distance from its reference point + 5 mm where that is more, as for a pinch of a spoon's
handle 5 cm above the palm (``into_m``): ``penetration``), the one with the largest margin
(the smaller of ``1 - displacement / max_displacement`` and ``1 - rotation / max_rotation`` under
the reference protocol, in the note) replaces that type's ``"family"`` posture in
``tests/sim/fixtures/known_good/<object>.json``: a known-good posture at the edge of a limit
flips with a solver release or a finer step, and then tests nothing. (Until 2026-12-22 the first
qualifying candidate was taken; the fixtures made then stay until their type is regenerated.)
Postures of other provenance stay. It is also tested under the former protocol, and
``protocols`` lists both where it passes both.

    .venv/bin/python scripts/family_fixtures.py [--objects hammer,spoon] [--grasps rim] [--draws 24]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from graspaff.files import atomic_write_text
from graspaff.pipeline.arguments import object_list
from sim.grasp_protocol import PROTOCOLS
from sim.grasp_test import evaluate_postures
from sim.objects import OBJECTS
from sim.results import TYPE_CLASS
from sim.teacher.grasps import grasp_families, rest_on_object
from sim.teacher.variability import Variability, sample_sweep

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "sim" / "fixtures" / "known_good"
AWAY, INTO = 0.15, 0.03


def _candidates(family, draws: int, seed: int):
    nominal = family.nominal()
    sweep = sample_sweep(draws, girdle=family.girdle, band=family.band, variability=Variability(),
                         rng=np.random.default_rng(seed))  # fmt: skip
    drawn = family.sweep_poses(sweep)
    rested = rest_on_object(family.object_name, nominal)
    p = np.concatenate([rested.obj_p_hand, drawn.obj_p_hand])
    q = np.concatenate([rested.obj_q_hand, drawn.obj_q_hand])
    s = np.concatenate([rested.hand_s, drawn.hand_s])
    return p, q, s, ["nominal"] + [f"variability draw {k} (seed {seed})" for k in range(draws)]


def qualifying(family, draws: int, seed: int) -> dict | None:
    """The first candidate posture of ``family`` that is known good, or None."""
    p, q, s, labels = _candidates(family, draws, seed)
    expected = TYPE_CLASS[family.synergy]
    hand_z = Rotation.from_quat(q, scalar_first=True).as_matrix()[:, :, 2]
    into = np.maximum(INTO, s[:, 2] + 0.005)
    n = len(labels)
    checks = {}
    for name, grasp_protocol in PROTOCOLS.items():
        res = evaluate_postures(family.object_name, np.concatenate([p, p - AWAY * hand_z, p + into[:, None] * hand_z]),
                                np.concatenate([q, q, q]), synergy=family.synergy,
                                grasp_protocol=grasp_protocol)  # fmt: skip
        checks[name] = (res, res.reason[n : 2 * n] == "no_contact", res.reason[2 * n :] == "penetration")
    res, away, pushed_in = checks["reference"]
    good = res.type_true(np.full(3 * n, expected))[:n] & away & pushed_in
    if not good.any():  # a grasp that holds, but not as its type: still a known-good posture
        good = res.success[:n] & away & pushed_in
    if not good.any():
        return None
    limits = PROTOCOLS["reference"]
    margin = np.minimum(1.0 - res.displacement[:n] / limits.max_displacement, 1.0 - res.rotation[:n] / limits.max_rotation)
    k = int(np.argmax(np.where(good, margin, -np.inf)))
    protocols = [name for name, (r, a, i) in checks.items() if r.success[k] and a[k] and i[k]]
    return {
        "grasp_type": family.name,
        "synergy": family.synergy,
        "obj_p_hand": p[k].tolist(),
        "obj_q_hand": q[k].tolist(),
        "note": (
            f"family posture ({labels[k]}) of sim.teacher.grasps: reference protocol "
            f"{1e3 * res.displacement[k]:.1f} mm / {np.degrees(res.rotation[k]):.1f} deg from placement, closes as "
            f"{res.contact_class[k]}, grip {res.grip_force[k]:.1f} N, margin {margin[k]:.2f} (the largest of "
            f"{int(good.sum())} qualifying of {n} candidates)"
        ),
        "protocols": sorted(protocols, key=list(PROTOCOLS).index),
        "family": True,
        **({"into_m": round(float(into[k]), 4)} if into[k] > INTO else {}),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=object_list, default=tuple(OBJECTS), metavar="A,B,...",
                    help="objects, comma separated (default: all)")
    ap.add_argument("--grasps", type=lambda s: tuple(s.split(",")), metavar="A,B,...",
                    help="grasp types to regenerate, comma separated (default: every type of each object)")
    ap.add_argument("--draws", type=int, default=24)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args(argv)
    types = {name: grasp_families(name) for name in args.objects}
    unknown = set(args.grasps or ()) - {t for families in types.values() for t in families}
    if unknown:
        ap.error(f"--grasps: {sorted(unknown)} are grasp types of none of {', '.join(args.objects)}")
    missing = []
    for name in args.objects:
        path = FIXTURES / f"{name}.json"
        data = json.loads(path.read_text()) if path.exists() else {"object": name, "postures": []}
        for family in (f for f in types[name].values() if args.grasps is None or f.name in args.grasps):
            found = qualifying(family, args.draws, args.seed)
            if found is None:
                missing.append(f"{name}:{family.name}")
                print(f"{name} {family.name}: no qualifying family posture", flush=True)
                continue
            data["postures"] = [
                x for x in data["postures"] if not (x.get("family") and x["grasp_type"] == family.name)
            ] + [found]
            print(f"{name} {family.name}: {found['note']}; protocols {found['protocols']}", flush=True)
        atomic_write_text(path, json.dumps(data, indent=2) + "\n")
    if missing:
        print(f"no family fixture for {missing}")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
