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
(step, foot) cells in step-major order; swing forces are zero and not variables), with
the products of the A_k written out (:func:`condense`).
"""

from __future__ import annotations

import numpy as np

from footforce.dynamics.centroidal import rotation, skew  # the planner's, batched

_IDENTITY = np.eye(3)
_IDENTITY.flags.writeable = False
#: the 13-vector's slices
THETA, POSITION, OMEGA, VELOCITY, GRAVITY = (slice(0, 3), slice(3, 6), slice(6, 9),
                                             slice(9, 12), 12)


def yaw_rotations(yaw: np.ndarray) -> np.ndarray:
    """Rz(psi) (..., 3, 3) of yaws ``yaw`` (...) [rad]: the planner's rotation, level."""
    yaw = np.asarray(yaw, dtype=float)
    return rotation(np.stack([np.zeros_like(yaw), np.zeros_like(yaw), yaw], axis=-1))


def input_blocks(yaw: np.ndarray, feet: np.ndarray, mass: float, inertia: np.ndarray,
                 dt: float) -> np.ndarray:
    """B blocks (M, 13, 3) of M cells: the effect over one step ``dt`` [s] of a force held
    on a foot at ``feet`` (M, 3) [m] (relative to the centre of mass, world axes), on a
    trunk of ``mass`` [kg] and body-axes ``inertia`` (3, 3) [kg m^2] linearised about its
    step's ``yaw`` (M,) [rad]."""
    R = yaw_rotations(yaw)
    body = np.linalg.inv(inertia) @ (R.swapaxes(-1, -2) @ skew(feet))  # I^-1 R^T [r]x
    angular = R @ body  # omega' per unit force: I_w^-1 [r]x
    B = np.zeros((len(feet), 13, 3))
    B[:, THETA] = body * (0.5 * dt * dt)  # Rz^T I_w^-1 [r]x dt^2 / 2
    B[:, POSITION] = _IDENTITY * (0.5 * dt * dt / mass)
    B[:, OMEGA] = angular * dt
    B[:, VELOCITY] = _IDENTITY * (dt / mass)
    return B


def condense(yaw: np.ndarray, dt: float, x0: np.ndarray, B: np.ndarray,
             steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(free (N, 13), Gamma (N, 13, 3M)) with x_{k+1} = free_k + Gamma_k U: the steps
    x_{k+1} = A_k x_k + B_k u_k linearised about ``yaw`` (N,) [rad], of ``dt`` [s], from
    ``x0`` (13,), for M cells with blocks ``B`` (M, 13, 3) (:func:`input_blocks`) at
    ``steps`` (M,).

    The products of the A_k are written out: A_k adds dt Rz(psi_k)^T omega to Theta, dt v
    + dt^2/2 (-g) e_z to p and dt (-g) e_z to v, and keeps omega, v's other components
    and -g. So omega is constant and v, p the ballistic ones, while Theta sums the
    rotated rates: with S_k = sum_{l <= k} dt Rz(psi_l)^T, a cell of step j moves x_{k+1}
    (k >= j) by its own block plus (S_k - S_j) times its omega block (Theta) and (k - j)
    dt times its v block (p)."""
    N, M = len(yaw), len(B)
    S = np.cumsum(yaw_rotations(yaw).swapaxes(-1, -2) * dt, axis=0)  # (N, 3, 3)
    time = dt * np.arange(1, N + 1)  # the ends of the steps
    g = x0[GRAVITY]
    free = np.empty((N, 13))
    free[:, THETA] = x0[THETA] + S @ x0[OMEGA]
    free[:, POSITION] = x0[POSITION] + time[:, None] * x0[VELOCITY]
    free[:, 5] += 0.5 * g * time * time
    free[:, OMEGA] = x0[OMEGA]
    free[:, VELOCITY] = x0[VELOCITY]
    free[:, 11] += g * time
    free[:, GRAVITY] = g
    blocks = B.transpose(1, 0, 2).reshape(13, 3 * M)  # the cells' blocks side by side
    lag = np.arange(N)[:, None] - np.repeat(steps, 3)  # (N, 3M): steps since the cell's
    Gamma = np.empty((N, 13, 3 * M))
    Gamma[:] = blocks
    own = (S[steps] @ B[:, OMEGA]).transpose(1, 0, 2).reshape(3, 3 * M)  # S_j B_omega,j
    Gamma[:, THETA] += S @ blocks[OMEGA] - own
    Gamma[:, POSITION] += (lag * dt)[:, None, :] * blocks[VELOCITY]
    Gamma *= (lag >= 0)[:, None, :]  # a force acts from its own step on
    return free, Gamma
