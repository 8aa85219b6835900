"""An allocator inside a controller that knows nothing of footforce's gait engine.

A trunk controller of some four-legged robot produces, every control tick, a desired
body wrench; the state estimator says where the feet are and which are on the ground.
This script plays both with made-up numbers (a 12 kg robot swaying its trunk while it
trots in place) and hands them to a footforce allocator - only foot positions, stance
flags and a wrench, plus Jacobians and joint rates for the torque objective.

Run:  python examples/custom_controller.py
"""

from __future__ import annotations

import time

import numpy as np

import allocation

MASS, G = 12.0, 9.81  # [kg], [m/s^2]
HIPS = np.array([[0.2, 0.1, 0.0], [0.2, -0.1, 0.0], [-0.2, 0.1, 0.0], [-0.2, -0.1, 0.0]])  # [m]
RATE_HZ = 1000
TICKS = 2000  # two seconds of control


def my_state_estimator(t: float):
    """Feet (4, 3) in the body frame [m] and stance flags (4,): a trot in place at 1 Hz,
    both diagonal pairs on the ground for the first and last 10 % of each half period."""
    feet = HIPS + [0.0, 0.0, -0.3]
    half = (t % 1.0) < 0.5
    overlap = (t % 0.5) < 0.05 or (t % 0.5) > 0.45
    stance = np.array([half, not half, not half, half]) | overlap
    return feet, stance


def my_trunk_controller(t: float) -> np.ndarray:
    """Desired wrench [N, N m]: carry the weight, sway sideways, a little roll moment."""
    return np.array([0.0, 8.0 * np.sin(2 * np.pi * t), MASS * G, 0.6 * np.sin(2 * np.pi * t), 0.0, 0.0])


def leg_jacobian(foot_in_hip: np.ndarray) -> np.ndarray:
    """A made-up but non-singular 3x3 Jacobian per foot (a real robot has its own)."""
    x, y, z = foot_in_hip
    return np.array([[0.0, z, 0.5 * z], [-z, 0.0, 0.0], [y, -x - 0.1, -0.5 * x - 0.15]])


def main() -> None:
    # Allocators keep warm-start state per instance: make one per controller and reuse it.
    allocator = allocation.get_allocator("qp-force", solver="daqp", cone="pyramid", fallback="soft")
    worst_residual, failures, elapsed = 0.0, 0, []
    for tick in range(TICKS):
        t = tick / RATE_HZ
        feet, stance = my_state_estimator(t)
        problem = allocation.AllocationProblem(feet[stance], my_trunk_controller(t), mu=0.6, fz_min=2.0, fz_max=150.0)
        start = time.perf_counter()
        result = allocator.allocate(problem)
        elapsed.append(time.perf_counter() - start)
        if not result.status.ok:
            failures += 1  # a real controller would log result.reason and keep result.forces (the fallback)
        worst_residual = max(worst_residual, result.wrench_residual())
    print(f"{TICKS} ticks at {RATE_HZ} Hz with {allocator.name}: median allocate() {np.median(elapsed) * 1e6:.1f} us, "
          f"p99 {np.percentile(elapsed, 99) * 1e6:.1f} us, worst wrench residual {worst_residual:.2e}, not-ok ticks {failures}")

    # The torque objective needs the legs: Jacobians (leg frame), rotations, joint rates.
    feet, stance = my_state_estimator(0.0)
    J = np.array([leg_jacobian(f - h) for f, h in zip(feet, HIPS)])[stance]
    torque_problem = allocation.AllocationProblem(
        feet[stance], my_trunk_controller(0.0), jacobians=J, joint_rates=np.zeros((int(stance.sum()), 3)), mu=0.6
    )
    result = allocation.get_allocator("qp-torque").allocate(torque_problem)
    print(f"qp-torque: {result.status.name}, forces [N]:\n{np.round(result.forces, 3)}\ncontact torques [N m]:\n{np.round(result.contact_torques, 3)}")


if __name__ == "__main__":
    main()
