"""The convex MPC's model: single-rigid-body dynamics of the trunk, linearised about the
reference yaw (Di Carlo et al., IROS 2018, eqs. 13-16), discretised per step and
condensed over the horizon.

State x (13,) = (Theta, p, omega, v, -g): roll/pitch/yaw [rad], centre of mass [m],
angular velocity (world axes) [rad/s], velocity [m/s], and the gravity state -g [m/s^2]
(constant). With the feet r_i relative to the centre of mass (world axes) and the forces
F_i on them [N], for small roll and pitch::

    Theta' = Rz(psi)^T omega            (psi: the step's linearisation yaw)
    p'     = v
    omega' = I_w^-1 sum_i r_i x F_i     (I_w = Rz(psi) I Rz(psi)^T, the gyroscopic term dropped)
    v'     = sum_i F_i / m + (0, 0, -g)

so x' = A_c(psi) x + B_c(psi, r) u. Each step holds its forces and feet for ``dt``
(zero-order hold); A_c is nilpotent (A_c^3 = 0, and so is the augmented [[A_c, B_c], [0,
0]]), so the discretisation exp([[A_c, B_c], [0, 0]] dt) is exactly I + M dt + M^2
dt^2 / 2: A_k = I + A_c dt + A_c^2 dt^2/2, B_k = B_c dt + A_c B_c dt^2/2 -- the exact
solution of the linearised model over the step, not an Euler approximation.

Condensed: X = (x_1, ..., x_N) = Phi x_0 + Gamma U over the stance cells' forces U (the
(step, foot) cells in step-major order; swing forces are zero and not variables).
"""

from __future__ import annotations

import numpy as np

#: the 13-vector's slices
THETA, POSITION, OMEGA, VELOCITY, GRAVITY = (slice(0, 3), slice(3, 6), slice(6, 9),
                                             slice(9, 12), 12)


def yaw_rotations(yaw: np.ndarray) -> np.ndarray:
    """Rz(psi) (..., 3, 3) of yaws ``yaw`` (...) [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros(np.shape(yaw) + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1] = c, -s, s, c
    R[..., 2, 2] = 1.0
    return R


def skew(r: np.ndarray) -> np.ndarray:
    """[r]x (..., 3, 3) with [r]x F = r x F for r (..., 3)."""
    S = np.zeros(r.shape + (3,))
    S[..., 0, 1], S[..., 0, 2] = -r[..., 2], r[..., 1]
    S[..., 1, 0], S[..., 1, 2] = r[..., 2], -r[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -r[..., 1], r[..., 0]
    return S


def step_matrices(yaw: np.ndarray, dt: float) -> np.ndarray:
    """A_k (N, 13, 13) of the steps linearised about ``yaw`` (N,) [rad], step ``dt`` [s]."""
    N = len(yaw)
    A = np.broadcast_to(np.eye(13), (N, 13, 13)).copy()
    A[:, THETA, OMEGA] = yaw_rotations(yaw).swapaxes(-1, -2) * dt
    A[:, POSITION, VELOCITY] = np.eye(3) * dt
    A[:, 11, GRAVITY] = dt
    A[:, 5, GRAVITY] = 0.5 * dt * dt
    return A


def input_blocks(yaw: np.ndarray, feet: np.ndarray, mass: float, inertia: np.ndarray,
                 dt: float) -> np.ndarray:
    """B blocks (M, 13, 3) of M cells: the effect over one step ``dt`` [s] of a force held
    on a foot at ``feet`` (M, 3) [m] (relative to the centre of mass, world axes), on a
    trunk of ``mass`` [kg] and body-axes ``inertia`` (3, 3) [kg m^2] linearised about its
    step's ``yaw`` (M,) [rad]."""
    R = yaw_rotations(yaw)
    inverse = R @ np.linalg.inv(inertia) @ R.swapaxes(-1, -2)  # I_w^-1
    angular = inverse @ skew(feet)  # omega' per unit force
    B = np.zeros((len(feet), 13, 3))
    B[:, THETA] = R.swapaxes(-1, -2) @ angular * (0.5 * dt * dt)
    B[:, POSITION] = np.eye(3) * (0.5 * dt * dt / mass)
    B[:, OMEGA] = angular * dt
    B[:, VELOCITY] = np.eye(3) * (dt / mass)
    return B


def condense(A: np.ndarray, B: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Phi (N, 13, 13), Gamma (N, 13, 3M)) with x_{k+1} = Phi_k x_0 + Gamma_k U for steps
    x_{k+1} = A_k x_k + B_k u_k: ``A`` (N, 13, 13), ``B`` (M, 13, 3) the cells' blocks
    and ``steps`` (M,) their steps, non-decreasing (so each step's columns follow the
    earlier steps')."""
    N, M = len(A), len(B)
    Phi = np.empty((N, 13, 13))
    Gamma = np.zeros((N, 13, 3 * M))
    ends = 3 * np.searchsorted(steps, np.arange(N), side="right")  # columns of steps <= k
    previous, start = np.eye(13), 0
    for k in range(N):
        Phi[k] = A[k] @ previous
        previous, end = Phi[k], ends[k]
        if k and start:
            Gamma[k, :, :start] = A[k] @ Gamma[k - 1, :, :start]
        Gamma[k, :, start:end] = B[start // 3:end // 3].transpose(1, 0, 2).reshape(13, -1)
        start = end
    return Phi, Gamma
