"""``demonstrate``: the synthetic teacher's recording session for one object.

Session (all random choices from ``seed``, one independent stream per part, so changing the
count of one grasp type does not change the others):

1. for each grasp type in ``ObjectSpec`` order, a continuous sweep of ``n`` frames over the
   type's family (:mod:`sim.teacher.variability`, :mod:`sim.teacher.grasps`) — the true
   postures, reference points and offsets;
2. the tracker records the session (:func:`sim.teacher.tracker.simulate_recording`: two
   sensors, per-sensor noise when ``noise`` is on, optional cable artefact) and the
   object-frame postures are computed back from the two sensors' readings;
3. the fixed-offset calibration session (:func:`sim.teacher.fixed_offset.calibrate_fixed_offset`);
4. optionally (``validate_in_sim``) every posture is closed with its type's synergy in the
   grasp test and only the ones that hold are kept.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from graspaff.demonstrations import FORMAT, Demonstrations
from graspaff.exceptions import InputError
from graspaff.provenance import code_version, library_versions
from sim.objects import OBJECTS, get_object
from sim.teacher.fixed_offset import calibrate_fixed_offset
from sim.teacher.grasps import grasp_families
from sim.teacher.tracker import (
    CableArtefact,
    Recording,
    TrackerNoise,
    postures_from_readings,
    simulate_recording,
)
from sim.teacher.variability import Variability, sample_sweep

__all__ = ["demonstrate", "demonstrate_with_recording", "resolve_counts"]

# Independent random streams (SeedSequence spawn keys) of one session.
_STREAM_TRACKER = 1
_STREAM_CALIBRATION = 2
_STREAM_TYPE0 = 100


def resolve_counts(object_name: str, n_per_type) -> dict[str, int]:
    """Samples per type: None -> docs/spec.md §5 counts; an int -> that many of every type; a mapping
    type -> count (types not named get 0)."""
    spec = get_object(object_name)
    if n_per_type is None:
        return {g.name: g.n_samples for g in spec.grasp_types}
    if isinstance(n_per_type, Mapping):
        unknown = set(n_per_type) - set(spec.grasp_names)
        if unknown:
            raise ValueError(
                f"n_per_type: {sorted(unknown)} are not grasp types of {spec.name} {spec.grasp_names}"
            )
        counts = {name: n_per_type.get(name, 0) for name in spec.grasp_names}
    else:
        counts = {name: n_per_type for name in spec.grasp_names}
    for name, c in counts.items():
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 0:
            raise ValueError(f"n_per_type: count of {name!r} must be an integer >= 0, got {c!r}")
    if sum(counts.values()) == 0:
        raise ValueError("n_per_type: asks for no samples at all")
    return {k: int(v) for k, v in counts.items()}


def demonstrate_with_recording(
    object_name: str,
    n_per_type=None,
    *,
    seed: int = 0,
    noise: bool = True,
    validate_in_sim: bool = False,
    variability: Variability | None = None,
    tracker_noise: TrackerNoise | None = None,
    artefact: CableArtefact | None = None,
    n_threads: int | None = None,
) -> tuple[Demonstrations, Recording]:
    """:func:`demonstrate`, also returning the tracker recording of the whole session.

    The recording holds every frame, also those a ``validate_in_sim`` filter drops.
    """
    spec = get_object(object_name)
    if spec.folder is not None:
        raise InputError(f"{spec.folder} is an imported object: the teacher demonstrates the built-in objects only "
                         f"({', '.join(OBJECTS)}); an imported object has no grasp types, so its postures come from "
                         "a posture file (sim.evaluate_postures) or a model (graspaff evaluate --object)", field="object")
    counts = resolve_counts(spec.name, n_per_type)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"must be an integer >= 0, got {seed!r}", field="seed")
    for name, flag in (("noise", noise), ("validate_in_sim", validate_in_sim)):
        if not isinstance(flag, (bool, np.bool_)):  # "no" is truthy: only a real boolean is unambiguous
            raise InputError(f"must be True or False, got {flag!r}", field=name)
    variability = Variability() if variability is None else variability
    if not isinstance(variability, Variability):
        raise ValueError(f"variability: must be a Variability, got {type(variability).__name__}")
    tracker_noise = TrackerNoise() if tracker_noise is None else tracker_noise
    fams = grasp_families(spec.name)

    def stream(key: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(key,)))

    parts, labels = [], []
    t0, take0 = 0.0, 0
    for k, (name, fam) in enumerate(fams.items()):
        n = counts[name]
        if n == 0:
            continue
        sweep = sample_sweep(
            n,
            girdle=fam.girdle,
            band=fam.band,
            variability=variability,
            rng=stream(_STREAM_TYPE0 + k),
            time_offset=t0,
            take_offset=take0,
        )
        parts.append((sweep, fam.sweep_poses(sweep)))
        labels.append(np.full(n, k, dtype=np.int64))
        t0 = sweep.time[-1] + 1.0 / variability.frame_rate_hz + variability.take_gap_s
        take0 = int(sweep.take[-1]) + 1
    time = np.concatenate([s.time for s, _ in parts])
    take = np.concatenate([s.take for s, _ in parts])
    p_true = np.concatenate([p.obj_p_hand for _, p in parts])
    q_true = np.concatenate([p.obj_q_hand for _, p in parts])
    ref = np.concatenate([p.obj_ref_points for _, p in parts])
    hand_s = np.concatenate([p.hand_s for _, p in parts])
    labels = np.concatenate(labels)

    recording = simulate_recording(
        p_true,
        q_true,
        time,
        take,
        object_name=spec.name,
        rng=stream(_STREAM_TRACKER),
        noise=tracker_noise if noise else None,
        artefact=artefact,
    )
    _, p_meas, q_meas, n_unpaired = postures_from_readings(recording)
    if n_unpaired:
        raise RuntimeError(f"tracker simulation lost {n_unpaired} frames")  # pairing is exact here

    calib = calibrate_fixed_offset(spec.name, stream(_STREAM_CALIBRATION), variability=variability)
    params = {
        "format": FORMAT,
        "seed": int(seed),
        "code_version": code_version(),
        "versions": library_versions(),
        "noise": bool(noise),
        "n_per_type": counts,
        "variability": variability.to_dict(),
        "tracker_noise": {
            "position_sd_m": tracker_noise.position_sd_m,
            "orientation_sd_deg": tracker_noise.orientation_sd_deg,
            "applied": bool(noise),
        },
        "artefact": None if artefact is None else {
            "center_deg": artefact.center_deg,
            "width_deg": artefact.width_deg,
            "shift_m": list(artefact.shift_m),
            "tilt_deg": artefact.tilt_deg,
            "take_probability": artefact.take_probability,
        },
        "hand_T_sensor": [list(v) for v in recording.hand_T_sensor],
        "obj_T_sensor": [list(v) for v in recording.obj_T_sensor],
        "fixed_offset_calibration": calib.to_dict(),
        "validate_in_sim": bool(validate_in_sim),
    }
    demo = Demonstrations(
        object_name=spec.name,
        obj_p_hand=p_meas,
        obj_q_hand=q_meas,
        labels=labels,
        grasp_names=spec.grasp_names,
        kinds=spec.kinds,
        synergies=tuple(f.synergy for f in fams.values()),
        obj_ref_points=ref,
        hand_s_true=hand_s,
        obj_p_hand_true=p_true,
        obj_q_hand_true=q_true,
        time=time,
        take=take,
        fixed_offset=calib.offset,
        sim_success_rate=np.full(len(fams), np.nan),
        params=params,
    )
    if validate_in_sim:
        demo = _validate(demo, seed=int(seed), n_threads=n_threads)
    return demo, recording


def _validate(demo: Demonstrations, *, seed: int, n_threads: int | None) -> Demonstrations:
    """Keep the postures that pass the grasp test with their type's synergy; record rates."""
    from sim.grasp_test import evaluate_postures

    synergy = [demo.synergies[k] for k in demo.labels]
    res = evaluate_postures(
        demo.object_name, demo.obj_p_hand, demo.obj_q_hand, synergy=synergy, seed=seed, n_threads=n_threads
    )
    ok = np.asarray(res.success, dtype=bool)
    rate = np.full(len(demo.grasp_names), np.nan)
    tested = {}
    for k, name in enumerate(demo.grasp_names):
        m = demo.labels == k
        if m.any():
            rate[k] = float(np.mean(ok[m]))
            tested[name] = {"trials": int(m.sum()), "successes": int(ok[m].sum())}
    kept = demo.subset(ok)
    kept.sim_success_rate = rate
    kept.params["sim_validation"] = tested
    return kept


def demonstrate(
    object_name: str,
    n_per_type=None,
    *,
    seed: int = 0,
    noise: bool = True,
    validate_in_sim: bool = False,
    variability: Variability | None = None,
    tracker_noise: TrackerNoise | None = None,
    artefact: CableArtefact | None = None,
    n_threads: int | None = None,
) -> Demonstrations:
    """Synthetic demonstrations of ``object_name`` with ground truth.

    Parameters
    ----------
    object_name
        A key of ``sim.objects.OBJECTS``.
    n_per_type
        None (default): the docs/spec.md §5 counts (``GraspType.n_samples``); an int: that many frames
        of every type; a mapping grasp type -> count.
    seed
        Seed of every random choice (same seed -> identical data and file).
    noise
        Apply the tracker's per-sensor noise (0.76 mm, 0.15 deg RMS per axis). The teacher's
        own variability is always there (it is part of the grasp families).
    validate_in_sim
        Close every posture with its type's synergy in the physical grasp test and keep only
        those that hold; the per-type pass rates go to ``sim_success_rate``.
    variability, tracker_noise, artefact
        Override the teacher's variability, the tracker noise levels, or switch on the cable
        artefact (off by default).
    n_threads
        Threads for the grasp test (``validate_in_sim``).

    Returns
    -------
    Demonstrations
    """
    demo, _ = demonstrate_with_recording(
        object_name,
        n_per_type,
        seed=seed,
        noise=noise,
        validate_in_sim=validate_in_sim,
        variability=variability,
        tracker_noise=tracker_noise,
        artefact=artefact,
        n_threads=n_threads,
    )
    return demo
