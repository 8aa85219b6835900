"""The join of the two halves: allocation problems built from a gait-engine trajectory."""

from __future__ import annotations

import numpy as np

from footforce.allocation import BatchAllocation, BatchProblem, get_allocator
from footforce.allocation.problem import wrench_residuals as equilibrium_residuals
from footforce.problem_defaults import Bounds


def batch_problem(trajectory, *, mu=None, fz_min: float = 0.0, fz_max: float = np.inf, torque_limits=None) -> BatchProblem:
    """Every sample of ``trajectory`` as one :class:`allocation.BatchProblem` (4 legs,
    stance mask per sample), with the friction coefficient and bounds given and the
    robot's Joule weights ``config.robot.joule_weights`` (4, 3) [W/(N m)^2] (the
    ``min-joule`` and ``qp-joule`` objectives)."""
    return BatchProblem(
        trajectory.feet,
        trajectory.stance,
        trajectory.wrench,
        jacobians=trajectory.jacobians,
        rotations=trajectory.rotations,
        joint_rates=trajectory.qd,
        free_torques=trajectory.free_torques,
        mu=mu,
        fz_min=fz_min,
        fz_max=fz_max,
        torque_limits=torque_limits,
        joule_weights=trajectory.config.robot.joule_weights,
    )


def problem_options(trajectory, bounds: Bounds = Bounds()) -> dict:
    """``bounds`` as :func:`batch_problem` keywords for ``trajectory``'s robot: the robot's
    own torque limits (``config.robot.torque_limits``) where ``bounds`` asks for them, none
    where they are all inf (the paper's robot)."""
    return bounds.problem_options(robot_limits=trajectory.config.robot.torque_limits)


def allocate_trajectory(trajectory, allocator, *, mu=None, bounds: Bounds = Bounds(), **options) -> BatchAllocation:
    """Forces of ``allocator`` (a name, with ``options``, or an instance) at every sample
    of ``trajectory``, each problem with friction ``mu`` and ``bounds``
    (:func:`problem_options`)."""
    if isinstance(allocator, str):
        allocator = get_allocator(allocator, **options)
    return allocator.allocate_batch(batch_problem(trajectory, mu=mu, **problem_options(trajectory, bounds)))


def wrench_residuals(trajectory, forces: np.ndarray) -> np.ndarray:
    """Per sample ``||C F - W||_inf`` [N or N m] of body-frame forces (N, 4, 3) [N] (swing
    feet must carry zero force; their force counts against the residual if not)."""
    forces = np.asarray(forces, dtype=float)
    swing_force = np.abs(np.where(trajectory.stance[..., None], 0.0, forces)).max(axis=(1, 2))
    return np.maximum(equilibrium_residuals(trajectory.feet, forces, trajectory.wrench), swing_force)
