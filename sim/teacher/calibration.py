"""The teacher against physics: success of its postures in the grasp test, per grasp type.

:func:`physics_calibration` closes teacher postures of every type with the type's own synergy
in the grasp test (``sim.evaluate_postures``) and reports the success rate with its Wilson
interval per type; :func:`tune_family` searches a type's posture corrections that make it hold.
(The fixed-offset baseline's calibration session is :mod:`sim.teacher.fixed_offset`.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sim.objects import get_object
from sim.teacher.grasps import GraspFamily
from sim.teacher.variability import Variability, sample_sweep

if TYPE_CHECKING:  # the grasp test imports MuJoCo; the teacher does not need it to load
    from sim.grasp_test import GraspProtocol

__all__ = ["physics_calibration", "tune_family"]


def physics_calibration(
    object_name: str,
    n_per_type: int = 100,
    *,
    noise: bool = False,
    seed: int = 0,
    n_threads: int | None = None,
    variability: Variability | None = None,
    protocol: GraspProtocol | None = None,
) -> dict:
    """Success of the teacher's postures in the physical grasp test, per grasp type.

    ``protocol`` is the grasp test's ``sim.GraspProtocol`` (default ``sim.DEFAULT_PROTOCOL``).

    A full-size data set is generated (``demonstrate`` with the SPEC counts, so the frames
    come from the same sweeps the experiments use) and ``n_per_type`` frames of each type are
    drawn at random without replacement and tested with the type's synergy.

    Returns
    -------
    dict
        ``object``, ``noise``, ``seed``, ``n_per_type`` and ``types``: per type a dict with
        ``synergy`` and the ``GraspResults.summary`` fields (``n``, ``n_success``,
        ``success_fraction``, ``wilson_low``, ``wilson_high``, ``reasons``, ...), among them
        ``n_type_true``: the successes whose contact class is the type's (``"pinch"`` for
        the precision synergy, ``"wrap"`` for power); plus ``overall`` in the same form.
    """
    from sim.grasp_test import evaluate_postures
    from sim.teacher.generate import demonstrate

    spec = get_object(object_name)
    if not isinstance(n_per_type, (int, np.integer)) or n_per_type < 1:
        raise ValueError(f"n_per_type: must be an integer >= 1, got {n_per_type!r}")
    demo = demonstrate(spec.name, seed=seed, noise=noise, variability=variability)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(7,)))
    picks = []
    for k in range(len(demo.grasp_names)):
        idx = np.flatnonzero(demo.labels == k)
        picks.append(rng.choice(idx, size=min(int(n_per_type), idx.size), replace=False))
    pick = np.concatenate(picks)
    synergy = [demo.synergies[k] for k in demo.labels[pick]]
    res = evaluate_postures(
        spec.name,
        demo.obj_p_hand[pick],
        demo.obj_q_hand[pick],
        synergy=synergy,
        seed=seed,
        n_threads=n_threads,
        **({} if protocol is None else {"protocol": protocol}),
    )

    # a precision type succeeds as its own type only as a pinch, a power type only as a wrap
    expected = np.where(np.asarray(synergy) == "precision", "pinch", "wrap")

    def summarise(mask: np.ndarray, syn: str) -> dict:
        return {"synergy": syn, **res.summary(mask=mask, expected_class=expected)}

    labels = demo.labels[pick]
    types = {
        name: summarise(labels == k, demo.synergies[k]) for k, name in enumerate(demo.grasp_names)
    }
    return {
        "object": spec.name,
        "noise": bool(noise),
        "seed": int(seed),
        "n_per_type": int(n_per_type),
        "protocol": res.meta["protocol"],
        "types": types,
        "overall": summarise(np.ones(labels.size, dtype=bool), "per type"),
        "displacement": res.displacement.tolist(),
        "labels": labels.tolist(),
        "index": pick.tolist(),
        "reason": [str(r) for r in res.reason],
    }


def tune_family(
    family: GraspFamily,
    *,
    rounds: tuple[tuple[int, float, float], ...] = ((40, 8.0, 0.006), (40, 4.0, 0.003)),
    screen_draws: int = 6,
    check_draws: int = 24,
    keep: int = 5,
    seed: int = 0,
    variability: Variability = Variability(),
    n_threads: int | None = None,
    protocol: GraspProtocol | None = None,
) -> dict:
    """Search a correction of a family's nominal pose that holds under the teacher's variability.

    ``protocol``: the grasp test's ``sim.GraspProtocol`` the candidates are judged by (default
    ``sim.DEFAULT_PROTOCOL``).

    The procedure that produced the corrections written in :mod:`sim.teacher.grasps`: every
    round perturbs the current best nominal pose (``n`` candidates: a hand-side rotation with
    N(0, ``ang_deg``^2) rotation-vector components and a shift of ``hand_s0`` with N(0,
    ``shift_m``^2) components), scores each on ``screen_draws`` postures drawn with the
    teacher's variability (successes minus mean displacement / 2 cm), re-tests the ``keep``
    best on ``check_draws`` fixed draws, and keeps the best success rate.

    Returns
    -------
    dict
        ``rotvec_deg`` and ``shift_m`` (the correction relative to ``family``), ``rate``
        (its success on the check draws), ``start_rate`` and ``hand_s0`` (corrected).
    """
    import dataclasses

    from scipy.spatial.transform import Rotation

    from sim.grasp_test import evaluate_postures

    rng = np.random.default_rng(seed)
    sweep = sample_sweep(2000, girdle=family.girdle, band=family.band, variability=variability, rng=rng)

    def make(rv: np.ndarray, ds: np.ndarray) -> GraspFamily:
        R = family.obj_R_hand0 @ Rotation.from_rotvec(rv).as_matrix()
        return dataclasses.replace(family, obj_R_hand0=R, hand_s0=family.hand_s0 + ds)

    def score(cands: list, k: int, draw_seed: int) -> tuple[np.ndarray, np.ndarray]:
        pick = np.random.default_rng(draw_seed).choice(len(sweep), k, replace=False)
        poses = [
            make(*c).poses(sweep.theta[pick], sweep.u[pick], sweep.roll[pick], sweep.tilt[pick], sweep.aperture[pick])
            for c in cands
        ]
        res = evaluate_postures(
            family.object_name,
            np.concatenate([p.obj_p_hand for p in poses]),
            np.concatenate([p.obj_q_hand for p in poses]),
            synergy=family.synergy,
            n_threads=n_threads,
            **({} if protocol is None else {"protocol": protocol}),
        )
        ok = res.success.reshape(len(cands), k)
        disp = np.where(res.success, res.displacement, 0.02).reshape(len(cands), k)
        return ok, disp

    best = (np.zeros(3), np.zeros(3))
    start_rate = best_rate = float(score([best], check_draws, seed + 1)[0].mean())
    for it, (n, ang_deg, shift_m) in enumerate(rounds):
        cands = [best] + [
            (best[0] + rng.normal(size=3) * np.radians(ang_deg), best[1] + rng.normal(size=3) * shift_m)
            for _ in range(int(n) - 1)
        ]
        ok, disp = score(cands, screen_draws, seed + 100 + it)
        top = np.argsort(-(ok.sum(axis=1) - disp.mean(axis=1) / 0.02), kind="stable")[:keep]
        ok2, _ = score([cands[i] for i in top], check_draws, seed + 1)
        for j, i in enumerate(top):
            if ok2[j].mean() > best_rate:
                best_rate, best = float(ok2[j].mean()), cands[i]
    return {
        "object": family.object_name,
        "grasp_type": family.name,
        "rotvec_deg": np.degrees(best[0]).tolist(),
        "shift_m": best[1].tolist(),
        "rate": best_rate,
        "start_rate": start_rate,
        "hand_s0": (family.hand_s0 + best[1]).tolist(),
    }
