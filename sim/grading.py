"""The grasp test's verdicts: motion and contact limits of a trial, and divergence of a simulation.

:func:`grade` judges a trial that ran its six pushes stably (``ok``, ``slip`` or
``lost_contact``) from its worst motion (:func:`worst_motion`); :func:`beyond_limits` is the
motion test alone, with which the default protocol stops a trial that can no longer pass;
:func:`unstable_trajectories` flags rollouts whose simulation diverged (graded ``unstable``),
:func:`unstable_steps` the steps at which it had.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from sim.grasp_protocol import MAX_SPEED, GraspProtocol
from sim.kinematics import dof_lever_arms
from sim.scene import Scene

GRADED = ("ok", "slip", "lost_contact")
"""The verdicts of trials whose motion was judged."""


def grade(
    settle_motion: Sequence[float], push_motion: ArrayLike, push_contacts: Sequence[int], grasp_protocol: GraspProtocol
) -> str:
    """Verdict of a trial that ran all six pushes stably: ``"ok"``, ``"slip"`` or ``"lost_contact"``.

    Parameters
    ----------
    settle_motion : (displacement m, rotation rad)
        Worst motion over the release and settle, from the pose at placement; counted only
        when ``grasp_protocol.reference == "placement"``.
    push_motion : array_like, shape (6, 2)
        Worst (displacement, rotation) of each push from the protocol's reference pose.
    push_contacts : sequence of int
        Hand bodies touching the object at the end of each push.
    grasp_protocol : GraspProtocol
    """
    worst = worst_motion(settle_motion, push_motion, grasp_protocol)
    if worst[0] > grasp_protocol.max_displacement or worst[1] > grasp_protocol.max_rotation:
        return "slip"
    if min(push_contacts) < grasp_protocol.min_contact_bodies:
        return "lost_contact"
    return "ok"


def worst_motion(settle_motion: ArrayLike, push_motion: ArrayLike, grasp_protocol: GraspProtocol) -> np.ndarray:
    """Worst (displacement, rotation) over the pushes (axis -2 of ``push_motion``) and, with
    ``reference="placement"``, the release and settle: what :func:`grade` judges."""
    worst = np.fmax.reduce(np.asarray(push_motion, dtype=np.float64), axis=-2)
    if grasp_protocol.reference == "placement":
        worst = np.fmax(np.asarray(settle_motion, dtype=np.float64), worst)
    return worst


def beyond_limits(motion: Sequence[float] | np.ndarray, grasp_protocol: GraspProtocol) -> bool:
    """Whether a worst (displacement, rotation) breaks :func:`grade`'s motion limits."""
    return bool(motion[0] > grasp_protocol.max_displacement or motion[1] > grasp_protocol.max_rotation)


def unstable_trajectories(scene: Scene, states: np.ndarray, t0: np.ndarray, max_speed: float = MAX_SPEED,
                          lever_arms: np.ndarray | None = None) -> np.ndarray:
    """Per trajectory of rollout ``states`` (batch, nstep, nstate) started at times ``t0``, whether
    it diverged at some step (:func:`unstable_steps`)."""
    return unstable_steps(scene, states, t0, max_speed, lever_arms).any(axis=1)


def unstable_steps(scene: Scene, states: np.ndarray, t0: np.ndarray, max_speed: float = MAX_SPEED,
                   lever_arms: np.ndarray | None = None) -> np.ndarray:
    """Per step (batch, nstep) of rollout ``states`` (batch, nstep, nstate) started at times ``t0``,
    whether the simulation has diverged there: non-finite values, a MuJoCo reset (time not
    advancing) or a material point faster than ``max_speed`` (``|qvel|`` times
    ``lever_arms``, by default :func:`sim.kinematics.dof_lever_arms` of the scene's model, which
    a caller checking many rollouts computes once)."""
    model = scene.model
    if lever_arms is None:
        lever_arms = dof_lever_arms(model)
    nstep = states.shape[1]
    expected = t0[:, None] + model.opt.timestep * np.arange(1, nstep + 1)[None, :]
    time_ok = np.abs(states[:, :, 0] - expected) < 0.5 * model.opt.timestep
    finite = np.isfinite(states).all(axis=2)
    qvel = states[:, :, 1 + model.nq : 1 + model.nq + model.nv]
    with np.errstate(invalid="ignore"):
        slow = (np.abs(qvel) * lever_arms).max(axis=2) < max_speed
    return ~(time_ok & finite & slow)
