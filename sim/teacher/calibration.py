"""The teacher against physics: success of its postures in the grasp test, per grasp type.

:func:`physics_calibration` closes teacher postures of every type with the type's own synergy
in the grasp test (``sim.evaluate_postures``) and reports the success rate with its Wilson
interval per type; :func:`settle_family` moves a type's nominal pose to where its own grasp
holds the object, and :func:`tune_family` searches posture corrections that make it hold.
(The fixed-offset algorithm's calibration session is :mod:`sim.teacher.fixed_offset`.)
"""

from __future__ import annotations

import dataclasses

import numpy as np

from sim.grasp_protocol import GraspProtocol
from sim.objects import get_object
from sim.results import TYPE_CLASS
from sim.teacher.grasps import GraspFamily, rest_on_object
from sim.teacher.variability import Variability, sample_sweep

__all__ = ["heldout_rate", "physics_calibration", "retune_family", "settle_family", "tune_family"]


def physics_calibration(
    object_name: str,
    n_per_type: int = 100,
    *,
    noise: bool = False,
    seed: int = 0,
    n_threads: int | None = None,
    variability: Variability | None = None,
    grasp_protocol: GraspProtocol | str = "default",
) -> dict:
    """Success of the teacher's postures in the physical grasp test, per grasp type.

    ``grasp_protocol`` is the grasp test's ``sim.GraspProtocol`` or its name (default
    ``sim.DEFAULT_PROTOCOL``, the corrected test stopping trials that failed).

    A full-size data set is generated (``demonstrate`` with the counts of docs/spec.md §5, so the frames
    come from the same sweeps the experiments use) and ``n_per_type`` frames of each type are
    drawn at random without replacement and tested with the type's synergy.

    Returns
    -------
    dict
        ``object``, ``noise``, ``seed``, ``n_per_type`` and ``types``: per type a dict with
        ``synergy`` and the ``GraspResults.summary`` fields (``trials``, ``successes``,
        ``success``, ``wilson_low``, ``wilson_high``, ``reasons``, ...), among them
        ``n_type_true``: the successes whose contact class is the type's (``"pinch"`` for
        the precision synergy, ``"wrap"`` for power); plus ``overall`` in the same form.
        Each also has ``auto``: ``n_own_synergy``, how many of its postures the grasp test's
        ``"auto"`` closes with the type's synergy (chosen from the palm clearance, before any
        physics), and ``n_type_true``, its type-true successes when closed with ``"auto"``. The
        ``"auto"`` trials that close with the own synergy are the own-synergy trials bitwise,
        so only the others are simulated again.
    """
    from sim.grasp_test import as_auto, evaluate_postures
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
        grasp_protocol=grasp_protocol,
    )
    expected = [TYPE_CLASS[s] for s in synergy]
    auto = as_auto(res, demo.obj_p_hand[pick], demo.obj_q_hand[pick], n_threads=n_threads)
    own = auto.closed_with == np.array(synergy)
    auto_true = auto.type_true(np.array(expected))

    def summarise(mask: np.ndarray, syn: str) -> dict:
        auto = {"n_own_synergy": int(own[mask].sum()), "n_type_true": int(auto_true[mask].sum())}
        return {"synergy": syn, **res.summary(mask=mask, expected_class=expected), "auto": auto}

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
    grasp_protocol: GraspProtocol | str = "default",
) -> dict:
    """Search a correction of a family's nominal pose that holds under the teacher's variability.

    ``grasp_protocol``: the grasp test's ``sim.GraspProtocol`` (or its name) the candidates are judged
    by. A candidate's posture counts only when it holds with the type's contact class
    (``sim.results.TYPE_CLASS``: ``"pinch"`` for the precision synergy, ``"wrap"`` for power).

    The search step of :func:`retune_family`: every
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
    from scipy.spatial.transform import Rotation

    from sim.grasp_test import evaluate_postures

    rng = np.random.default_rng(seed)
    sweep = sample_sweep(2000, girdle=family.girdle, band=family.band, variability=variability, rng=rng)

    def make(rv: np.ndarray, ds: np.ndarray) -> GraspFamily:
        R = family.obj_R_hand0 @ Rotation.from_rotvec(rv).as_matrix()
        return dataclasses.replace(family, obj_R_hand0=R, hand_s0=family.hand_s0 + ds)

    def score(cands: list, k: int, draw_seed: int) -> tuple[np.ndarray, np.ndarray]:
        pick = np.random.default_rng(draw_seed).choice(len(sweep), k, replace=False)
        drawn = sweep.frames(pick)
        poses = [make(*c).sweep_poses(drawn) for c in cands]
        res = evaluate_postures(
            family.object_name,
            np.concatenate([p.obj_p_hand for p in poses]),
            np.concatenate([p.obj_q_hand for p in poses]),
            synergy=family.synergy,
            n_threads=n_threads,
            grasp_protocol=grasp_protocol,
        )
        held = res.type_true(TYPE_CLASS[family.synergy])
        ok = held.reshape(len(cands), k)
        disp = np.where(held, res.displacement, 0.02).reshape(len(cands), k)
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


def settle_family(
    family: GraspFamily,
    *,
    iterations: int = 3,
    n_theta: int = 6,
    clearance: float = 0.001,
    backoff_step: float = 0.0005,
    n_threads: int | None = None,
    grasp_protocol: GraspProtocol | str = "default",
) -> tuple[GraspFamily, list[dict]]:
    """Move a family's nominal pose to the pose its own grasp holds the object in.

    A tracker records a hand on an object it holds: the pose after the fingers closed and the
    object settled in the hand, not a construction of landmarks on features. A family whose
    nominal pose is not that equilibrium is placed off it, and the object jumps when the hold
    is released, a jump the grasp test would judge as the grasp's own motion. Fixed-point iteration: the nominal postures (``n_theta`` approach
    angles of a girdle family, the mode of a Watson one; the band's middle), resting on the
    object as the teacher's frames do (:func:`~sim.teacher.grasps.rest_on_object`), are closed in the
    grasp test (``grasp_protocol``, a ``sim.GraspProtocol`` or its name); the object's pose in the hand at
    the end of the settle, rotated back to ``theta = 0`` and averaged over the angles, becomes the
    new nominal; the hand is then backed off along its −z in ``backoff_step`` steps until the
    open hand clears the object at every nominal posture, plus ``clearance`` (the squeeze
    presses the object into the soft contacts: the settled pose itself penetrates). Postures
    that fail ``unstable`` or ``no_contact`` are left out of the mean; when all fail the
    iteration stops.

    Returns
    -------
    (GraspFamily, list of dict)
        The settled family and one entry per iteration: ``reasons`` of the nominal postures,
        ``shift_mm`` (change of ``hand_s0``), ``turn_deg`` (change of ``obj_R_hand0``) and
        ``backoff_mm``.
    """
    from scipy.spatial.transform import Rotation

    from sim.grasp_test import evaluate_postures
    from sim.placement import placement_penetration

    # the approach angles of GraspFamily.nominal(n_theta)
    theta = np.linspace(0.0, 2.0 * np.pi, n_theta, endpoint=False) if family.girdle else np.zeros(1)
    hand_z = np.array([0.0, 0.0, 1.0])
    history = []
    for _ in range(int(iterations)):
        nominal = rest_on_object(family.object_name, family.nominal(n_theta))
        res = evaluate_postures(
            family.object_name, nominal.obj_p_hand, nominal.obj_q_hand, synergy=family.synergy,
            n_threads=n_threads, record=True, grasp_protocol=grasp_protocol,
        )
        rotations, offsets = [], []
        for k, rec in enumerate(res.records):
            if res.reason[k] in ("unstable", "no_contact", "penetration"):
                continue
            last = np.flatnonzero(rec.phase == "settle")[-1]
            obj_R_hand = Rotation.from_quat(rec.hand_q_obj[last], scalar_first=True).inv()
            obj_p_hand = -obj_R_hand.apply(rec.hand_p_obj[last])
            rotations.append(Rotation.from_rotvec(-theta[k] * family.axis) * obj_R_hand)
            offsets.append(obj_R_hand.inv().apply(nominal.obj_ref_points[k] - obj_p_hand))
        entry = {"reasons": [str(r) for r in res.reason]}
        if not rotations:
            history.append(entry)
            break
        R0 = Rotation.concatenate(rotations).mean()
        s0 = np.mean(offsets, axis=0)
        backoff = 0.0
        while True:
            trial = dataclasses.replace(family, obj_R_hand0=R0.as_matrix(), hand_s0=s0 + (backoff + clearance) * hand_z)
            placed = trial.nominal(n_theta)
            if placement_penetration(family.object_name, placed.obj_p_hand, placed.obj_q_hand).max() == 0.0:
                break
            backoff += backoff_step
        entry.update(
            shift_mm=float(1e3 * np.linalg.norm(trial.hand_s0 - family.hand_s0)),
            turn_deg=float(np.degrees((Rotation.from_matrix(family.obj_R_hand0).inv() * R0).magnitude())),
            backoff_mm=1e3 * backoff,
        )
        history.append(entry)
        family = trial
    return family, history


#: The rounds of :func:`retune_family`'s two passes of :func:`tune_family` (n, deg, m).
RETUNE_PASSES = (
    ((48, 12.0, 0.010), (40, 6.0, 0.005), (32, 3.0, 0.0025)),
    ((40, 5.0, 0.004), (32, 2.5, 0.002)),
)

#: Small steps only (``retune_family(passes=LOCAL_PASSES)``): a family whose contacts must stay
#: where they are (the index on the bottle's trigger) or that is close to holding already.
LOCAL_PASSES = (
    ((40, 6.0, 0.004), (32, 3.0, 0.002)),
    ((32, 3.0, 0.002), (32, 1.5, 0.001)),
)

#: The teacher's variability with every drawn posture from a take of its own (two frames), for
#: scoring and held-out rates: a 12 s take's wobbles are slow (correlation time 1 s), so 48
#: postures drawn from one 2000-frame sweep are few independent draws and its held-out rate is
#: biased by the sweep's means (plate rim: 81 % held out on one sweep, 64 % on the default seed's
#: calibration draws, 74 % on independent draws).
INDEPENDENT_DRAWS = dataclasses.replace(Variability(), take_duration_s=2.0 / Variability().frame_rate_hz)


def heldout_rate(
    family: GraspFamily,
    *,
    n: int = 96,
    seed: int = 99,
    variability: Variability = INDEPENDENT_DRAWS,
    n_threads: int | None = None,
    grasp_protocol: GraspProtocol | str = "default",
) -> dict:
    """Type-true success of ``n`` postures drawn with the teacher's variability from draws
    that :func:`tune_family` does not score on (sweep seed ``seed``), resting on the object.
    ``variability``: default :data:`INDEPENDENT_DRAWS` (the families retuned before it was
    introduced were judged with ``n=48`` draws of one ``Variability()`` sweep).

    Returns ``{"ok", "true", "reasons", "classes", "grip_median"}``: the success fraction, the
    type-true fraction, failure counts, contact classes of the successes and their median grip
    force (N).
    """
    from collections import Counter

    from sim.grasp_test import evaluate_postures

    sweep = sample_sweep(2000, girdle=family.girdle, band=family.band, variability=variability, rng=np.random.default_rng(seed))
    pick = np.random.default_rng(seed + 1).choice(len(sweep), n, replace=False)
    poses = family.sweep_poses(sweep.frames(pick))
    res = evaluate_postures(
        family.object_name, poses.obj_p_hand, poses.obj_q_hand, synergy=family.synergy, n_threads=n_threads,
        grasp_protocol=grasp_protocol,
    )
    held = res.type_true(TYPE_CLASS[family.synergy])
    return {
        "ok": float(res.success.mean()),
        "true": float(held.mean()),
        "reasons": dict(Counter(res.reason.tolist())),
        "classes": dict(Counter(res.contact_class[res.success].tolist())),
        "grip_median": float(np.median(res.grip_force[res.success])) if res.success.any() else float("nan"),
    }


def retune_family(
    family: GraspFamily,
    *,
    settle: bool = True,
    target: float = 0.95,
    passes: tuple = RETUNE_PASSES,
    variability: Variability = INDEPENDENT_DRAWS,
    n_threads: int | None = None,
    grasp_protocol: GraspProtocol | str = "default",
) -> tuple[GraspFamily, list[dict]]:
    """The procedure that produced the families of :mod:`sim.teacher.grasps`, each from the start
    its comment names (run by ``scripts/calibrate_teacher.py --tune``; a start other than the
    family in ``grasps.py`` is set with ``dataclasses.replace``): :func:`settle_family`
    (2 iterations, when ``settle``), then up to two passes of :func:`tune_family`
    (``passes``: :data:`RETUNE_PASSES`, or :data:`LOCAL_PASSES` for small steps; seeds 10 and
    11; 12 screening and 48 checking draws of ``variability``), keeping whichever stage has the
    best :func:`heldout_rate` (on the same ``variability``) and stopping once it reaches
    ``target``. The families tuned before :data:`INDEPENDENT_DRAWS` were tuned with
    ``variability=Variability()``, 8 / 32 draws and a 48-draw held-out rate.

    Returns the best family and one log entry per stage (``stage`` and its held-out rate).
    """
    from scipy.spatial.transform import Rotation

    kw = {"n_threads": n_threads, "grasp_protocol": grasp_protocol}
    log = [{"stage": "start", **heldout_rate(family, variability=variability, **kw)}]
    best = (log[0]["true"], family)
    if settle:
        settled, _ = settle_family(family, iterations=2, **kw)
        log.append({"stage": "settled", **heldout_rate(settled, variability=variability, **kw)})
        if log[-1]["true"] >= best[0]:
            best = (log[-1]["true"], settled)
    for k, rounds in enumerate(passes):
        if best[0] >= target:
            break
        start = best[1]
        res = tune_family(start, rounds=rounds, screen_draws=12, check_draws=48, keep=6, seed=10 + k,
                          variability=variability, **kw)
        R = start.obj_R_hand0 @ Rotation.from_rotvec(np.radians(res["rotvec_deg"])).as_matrix()
        tuned = dataclasses.replace(start, obj_R_hand0=R, hand_s0=np.array(res["hand_s0"]))
        log.append({"stage": f"tune{k}", **heldout_rate(tuned, variability=variability, **kw)})
        if log[-1]["true"] > best[0]:
            best = (log[-1]["true"], tuned)
    return best[1], log
