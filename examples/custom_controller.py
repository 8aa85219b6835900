"""An allocator inside a controller that knows nothing of footforce's gait engine.

A trunk controller of some four-legged robot produces, every control tick, a desired
body wrench; the state estimator says where the feet are and which are on the ground.
This script plays both with made-up numbers (a 12 kg robot stepping in place, one leg at
a time, its trunk swaying sideways) and hands them to a footforce allocator - only foot
positions, stance flags and a wrench, plus Jacobians and joint rates for the torque
objective.

Run:  python examples/custom_controller.py
"""

from __future__ import annotations

import time

import numpy as np

from footforce import allocation

MASS, G = 12.0, 9.81  # [kg], [m/s^2]
HIPS = np.array([[0.2, 0.1, 0.0], [0.2, -0.1, 0.0], [-0.2, 0.1, 0.0], [-0.2, -0.1, 0.0]])  # [m]
FOOT_DEPTH = 0.3  # [m] feet below the hips
RATE_HZ = 1000
TICKS = 2000  # two seconds of control: one stepping cycle


def my_state_estimator(t: float):
    """Feet (4, 3) in the body frame [m], stance flags (4,), and which leg is lifted (or
    None): every 0.5 s one leg (LF, RH, RF, LH) swings for 0.3 s, all four stand between."""
    feet = HIPS + [0.0, 0.0, -FOOT_DEPTH]
    slot, into = divmod(t, 0.5)
    lifted = (0, 3, 1, 2)[int(slot) % 4] if into < 0.3 else None
    stance = np.ones(4, dtype=bool)
    if lifted is not None:
        stance[lifted] = False
    return feet, stance, lifted


def my_trunk_controller(t: float, lifted) -> np.ndarray:
    """Desired wrench [N, N m] about the body origin: carry the weight, sway sideways, and
    put the centre of pressure at the centroid of the support triangle while a leg swings
    (the weight shift any walking controller makes)."""
    force = np.array([0.0, 8.0 * np.sin(2 * np.pi * t), MASS * G])
    cop = np.zeros(3) if lifted is None else -HIPS[lifted] / 3
    cop[2] = -FOOT_DEPTH
    return np.concatenate([force, np.cross(cop, force)])


def leg_jacobian(foot_in_hip: np.ndarray) -> np.ndarray:
    """A made-up but non-singular 3x3 Jacobian per foot (a real robot has its own)."""
    x, y, z = foot_in_hip
    return np.array([[0.0, z, 0.5 * z], [-z, 0.0, 0.0], [y, -x - 0.1, -0.5 * x - 0.15]])


def main() -> None:
    # Allocators keep warm-start state per instance: make one per controller and reuse it.
    # controller_allocator: qp-force with the recommended fallback="soft" (admissible forces
    # on an infeasible tick, not zeros).
    allocator = allocation.controller_allocator("qp-force", solver="daqp", cone="pyramid")
    worst_residual, failures, elapsed = 0.0, 0, []
    for tick in range(TICKS):
        t = tick / RATE_HZ
        feet, stance, lifted = my_state_estimator(t)
        problem = allocation.AllocationProblem(feet[stance], my_trunk_controller(t, lifted), mu=0.6, fz_min=2.0, fz_max=150.0)
        start = time.perf_counter()
        result = allocator.allocate(problem)
        elapsed.append(time.perf_counter() - start)
        if not result.status.ok:
            failures += 1  # a real controller would log result.reason and keep result.forces (the fallback)
        worst_residual = max(worst_residual, result.wrench_residual())
    print(f"{TICKS} ticks at {RATE_HZ} Hz with {allocator.name}: median allocate() {np.median(elapsed) * 1e6:.1f} us, "
          f"p99 {np.percentile(elapsed, 99) * 1e6:.1f} us, worst wrench residual {worst_residual:.2e}, not-ok ticks {failures}")

    # The torque objective needs the legs: Jacobians (leg frame), rotations, joint rates.
    feet, stance, lifted = my_state_estimator(0.1)
    J = np.array([leg_jacobian(f - h) for f, h in zip(feet, HIPS)])[stance]
    torque_problem = allocation.AllocationProblem(
        feet[stance], my_trunk_controller(0.1, lifted), jacobians=J, joint_rates=np.zeros((int(stance.sum()), 3)), mu=0.6
    )
    result = allocation.get_allocator("qp-torque").allocate(torque_problem)
    print(f"qp-torque: {result.status.name}, forces [N]:\n{np.round(result.forces, 3)}\ncontact torques [N m]:\n{np.round(result.contact_torques, 3)}")


if __name__ == "__main__":
    main()
