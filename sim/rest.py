"""When a push is decided: the object at rest in the hand, with its remaining motion bounded.

A grasp that holds brings the pushed object to rest relative to the hand within a fraction of
a second, and most of a held push is then spent confirming a standstill. :func:`rest_stops`
finds, from each step's increments (:func:`step_increments`), the first step at which a push can end without changing its verdict's footing:

* the object has been *at rest* for ``rest_time``: at every one of those steps its centre of
  mass moved relative to the hand at most ``rest_speed`` and it turned at most
  ``rest_turn_rate`` (the step's increment over the time step), and
* its motion is *bounded* inside the limits: the displacement and rotation from the reference
  pose now, plus the rest rates times the time left in the push (what a creep no faster than
  rest would add), stay within ``rest_margin`` times ``max_displacement`` and ``max_rotation``.

A push that is at rest near a limit therefore runs on: only a standstill that cannot creep out
before the end of the push ends it. The criterion is evaluated at every step, so where a push
ends does not depend on how the pushes are cut into rollouts; a rest that spans two rollouts
carries over (``run``).
"""

from __future__ import annotations

import numpy as np

from sim.grasp_protocol import GraspProtocol, PhaseSteps
from sim.kinematics import motion_from
from sim.scene import Scene


def step_increments(scene: Scene, previous: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each step's centre-of-mass displacement (m) and rotation (rad) from the step before, shape
    (B, T), for the object's poses in the hand frame ``poses`` (B, T, 7)
    (:func:`sim.kinematics.hand_pose_of_object`) following ``previous`` (B, 7); NaN passes through
    (a diverged step is never at rest)."""
    before = np.concatenate([previous[:, None], poses[:, :-1]], axis=1)
    with np.errstate(invalid="ignore"):
        return motion_from(scene, before, poses)


def rest_stops(
    moved: np.ndarray,
    turned: np.ndarray,
    displacement: np.ndarray,
    rotation: np.ndarray,
    run: np.ndarray,
    first_step: int,
    steps: PhaseSteps,
    grasp_protocol: GraspProtocol,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each of a batch of pushes is decided within one rollout of them.

    Parameters
    ----------
    moved, turned : numpy.ndarray, shape (B, T)
        Each step's increments (:func:`step_increments`) at push steps
        ``first_step + 1 .. first_step + T``.
    displacement, rotation : numpy.ndarray, shape (B, T)
        Motion from the protocol's reference pose at those steps (m, rad).
    run : numpy.ndarray of int, shape (B,)
        Consecutive steps at rest that end at step ``first_step``.
    first_step : int
        Push steps run before this rollout.
    steps : PhaseSteps
        The protocol's steps (``push``, ``rest``).
    grasp_protocol : GraspProtocol
        Its rest criterion and motion limits.
    dt : float
        The time step (s).

    Returns
    -------
    kept : numpy.ndarray of int, shape (B,)
        Steps of this rollout the push runs: up to and including the step at which it is
        decided, or ``T`` when it is not.
    run : numpy.ndarray of int, shape (B,)
        Consecutive steps at rest that end at the last kept step.
    ended : numpy.ndarray of bool, shape (B,)
        Whether the push is decided within this rollout (at its last kept step).
    """
    n, t = moved.shape
    with np.errstate(invalid="ignore"):
        at_rest = (moved <= grasp_protocol.rest_speed * dt) & (turned <= grasp_protocol.rest_turn_rate * dt)
    step = np.arange(1, t + 1)
    last_moving = np.maximum.accumulate(np.where(at_rest, 0, step[None, :]), axis=1)
    rested = np.where(last_moving == 0, run[:, None] + step[None, :], step[None, :] - last_moving)
    left = (steps.push - first_step - step) * dt
    with np.errstate(invalid="ignore"):
        bounded = (displacement + grasp_protocol.rest_speed * left
                   <= grasp_protocol.rest_margin * grasp_protocol.max_displacement) & (
            rotation + grasp_protocol.rest_turn_rate * left <= grasp_protocol.rest_margin * grasp_protocol.max_rotation)
    decided = (rested >= steps.rest) & bounded
    ended = decided.any(axis=1)
    kept = np.where(ended, decided.argmax(axis=1) + 1, t)
    return kept, rested[np.arange(n), kept - 1], ended
