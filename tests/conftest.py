"""Shared test fixtures (kept minimal)."""

import math

import numpy as np
import pytest


def leg_jacobian(q, a=(0.085, 0.115, 0.100)):
    """The paper's eq. 9 foot Jacobian of an RRR leg at joint angles q (3,) [rad]."""
    a1, a2, a3 = a
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    reach = a1 + a2 * math.cos(q[1]) + a3 * math.cos(q[1] + q[2])
    up = a2 * math.sin(q[1]) + a3 * math.sin(q[1] + q[2])
    s23, c23 = math.sin(q[1] + q[2]), math.cos(q[1] + q[2])
    return np.array([
        [-reach * s1, -up * c1, -a3 * s23 * c1],
        [reach * c1, -up * s1, -a3 * s23 * s1],
        [0.0, a2 * math.cos(q[1]) + a3 * c23, a3 * c23],
    ])


def rz(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def random_instant(rng, n, *, zero_rate_joints=0):
    """Arrays of a plausible stance instant with n feet (robot of the paper's size).

    Feet near the four hip corners at z = -0.13 m, eq.-9 Jacobians at random bent-knee
    angles, lateral mounting rotations, joint rates in +-[0.1, 1] rad/s (optionally some
    exactly zero), weight ~14.6 N plus small horizontal force and moments.
    """
    corners = np.array([[0.177, 0.2], [0.177, -0.2], [-0.177, 0.2], [-0.177, -0.2]])
    legs = rng.choice(4, size=n, replace=False) if n <= 4 else rng.integers(0, 4, n)
    xy = corners[legs] + rng.uniform(-0.05, 0.05, (n, 2))
    feet = np.column_stack([xy, np.full(n, -0.13)])
    q = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.9, -0.3, n),
                         rng.uniform(-1.8, -0.6, n)])
    jacobians = np.array([leg_jacobian(qi) for qi in q]).reshape(n, 3, 3)
    rotations = np.array([rz(math.pi / 2 if xy_i[1] > 0 else -math.pi / 2) for xy_i in xy]).reshape(n, 3, 3)
    qd = rng.uniform(0.1, 1.0, (n, 3)) * rng.choice([-1.0, 1.0], (n, 3))
    if zero_rate_joints:
        qd.flat[rng.choice(3 * n, zero_rate_joints, replace=False)] = 0.0
    centroid = feet[:, :2].mean(axis=0) if n else np.zeros(2)
    weight = 14.6
    wrench = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), weight,
                       weight * centroid[1] + rng.uniform(-0.1, 0.1),
                       -weight * centroid[0] + rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)])
    free = rng.uniform(-0.05, 0.05, (n, 3))
    return dict(feet=feet, wrench=wrench, jacobians=jacobians, rotations=rotations,
                joint_rates=qd, free_torques=free)


@pytest.fixture(scope="session")
def make_instant():
    """Factory ``make_instant(rng, n, zero_rate_joints=0) -> dict`` of the
    AllocationProblem arrays of a plausible instant (see :func:`random_instant`)."""
    return random_instant
