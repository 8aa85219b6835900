"""The convex MPC's QP of one :class:`~footforce.control.mpc_problem.HorizonProblem`, in
the condensed form (the states eliminated; :mod:`footforce.control.mpc` says why).

Variables U = the forces F_c [N] of the M stance cells c = (step k, foot i), step-major
(:func:`stance_cells`). With X = free + Gamma U (:func:`~.mpc_model.condense`; free =
Phi x_0, the motion without forces), the cost

    sum_k (x_k - x_ref,k)^T diag(Q) (x_k - x_ref,k)  +  alpha sum_c J(F_c)

over k = 1..N, J an :class:`~footforce.allocation.objectives.Objective`'s quadratic
(1/2 F^T H_c F + g_c^T F + const, per cell), is 1/2 U^T P U + q^T U + const with

    P = 2 Gamma_Q^T Gamma_Q + alpha blockdiag(H_c),   q = 2 Gamma_Q^T e + alpha g,

Gamma_Q = diag(Q)^(1/2) Gamma and e = diag(Q)^(1/2) (free - X_ref) over the weighted
rows. The rows are the allocators' contact model over the cells
(:mod:`footforce.allocation.constraints`, on one
:class:`~footforce.allocation.AllocationProblem` whose "feet" are the M cells): fz_min
<= F_c . n_c <= fz_max, the friction pyramid's four faces <= 0 (or the exact cone: the
second-order cones S_c F_c in SOC(3)), and with torque limits free - lim <= J^T R^T F_c
<= free + lim; no equalities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footforce.allocation.arrays import read_only
from footforce.allocation.constraints import (block_diagonal_index, cone_matrices, normal_rows,
                                             pyramid_rows, torque_bounds)
from footforce.allocation.objectives import Objective
from footforce.allocation.problem import AllocationProblem
from footforce.allocation.solvers import QP
from footforce.control.mpc_model import condense, input_blocks
from footforce.control.mpc_problem import HorizonProblem

_NO_WRENCH = read_only(np.zeros(6))


@dataclass(frozen=True, eq=False)
class HorizonQP:
    """The QP of one horizon (problem units: x = U [N]) and what maps its answer back."""

    #: None where no foot is on the ground over the whole horizon (no variables)
    qp: QP | None
    #: (M, 2) the stance cells (step, foot), step-major
    cells: np.ndarray
    #: (N, 13) and (N, 13, 3M): x_{k+1} = free_k + Gamma_k U (free = Phi x_0)
    free: np.ndarray
    Gamma: np.ndarray
    #: (M, 3, 3M) the exact cones S_c F in SOC(3), for a backend without cones to refine
    #: the pyramid's answer to (None: the QP holds the friction model itself)
    cones: np.ndarray | None = None

    def states(self, U: np.ndarray) -> np.ndarray:
        """The predicted states x_1 .. x_N (N, 12) of forces U (3M,) [N]."""
        return (self.free + self.Gamma @ U)[:, :12]


def stance_cells(stance: np.ndarray) -> np.ndarray:
    """(M, 2) indices (step, foot) of the True cells of ``stance`` (N, L), step-major."""
    return np.argwhere(stance)


def cells_problem(problem: HorizonProblem, cells: np.ndarray) -> AllocationProblem:
    """The contact model of ``problem``'s ``cells`` as one AllocationProblem over M "feet"
    (no wrench): what the allocators' rows and objectives read. Built from the horizon's
    validated arrays without a second validation."""
    at = (cells[:, 0], cells[:, 1])

    def pick(array):
        return None if array is None else read_only(array[at])

    def per_cell(value):  # mu, the fz bounds: a scalar (or None) as it is
        return read_only(value[at]) if isinstance(value, np.ndarray) else value

    limits = problem.torque_limits
    return AllocationProblem._trusted(
        feet=pick(problem.feet), wrench=_NO_WRENCH, jacobians=pick(problem.jacobians),
        rotations=pick(problem.rotations), joint_rates=pick(problem.joint_rates),
        free_torques=pick(problem.free_torques), mu=per_cell(problem.mu),
        fz_min=per_cell(problem.fz_min), fz_max=per_cell(problem.fz_max),
        joule_weights=pick(problem.joule_weights),
        torque_limits=None if limits is None else read_only(limits[cells[:, 1]]),
        normals=pick(problem.normals), cone=problem.cone)


def dynamics(problem: HorizonProblem, cells: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """(free, Gamma) of ``problem`` over its stance ``cells`` (M, 2)
    (:func:`~.mpc_model.condense`): x_{k+1} = free_k + Gamma_k U. Step k is linearised
    about the measured yaw (k = 0) or the reference's at its start (k >= 1)."""
    steps = cells[:, 0]
    yaw = np.concatenate(([problem.state[2]], problem.reference[:-1, 2]))
    B = input_blocks(yaw[steps], problem.feet[cells[:, 0], cells[:, 1]], problem.mass,
                     problem.inertia, problem.dt)
    x0 = np.append(problem.state, -problem.gravity)  # with the gravity state
    return condense(yaw, problem.dt, x0, B, steps)


def build(problem: HorizonProblem, objective: Objective, weights: np.ndarray,
          force_weight: float, cone: str, socp: bool) -> HorizonQP:
    """The condensed QP of ``problem`` for the state ``weights`` Q (12,) >= 0, the force
    term ``force_weight`` alpha > 0 times ``objective``, under the friction model
    ``cone`` (the problem's, else the controller's). The exact cone is the QP's
    second-order cones where the backend takes them (``socp``), else the pyramid's rows
    with the cones beside them (``HorizonQP.cones``), for the tangent planes of
    :class:`~footforce.allocation.solvers.refine.ConeRefinement`."""
    cells = stance_cells(problem.schedule)
    free, Gamma = dynamics(problem, cells)
    if not len(cells):  # a flight phase: no forces, the prediction is ballistic
        return HorizonQP(None, cells, free, Gamma)
    weighted = np.flatnonzero(weights)
    root = np.sqrt(weights[weighted])
    G = (Gamma[:, weighted] * root[:, None]).reshape(-1, Gamma.shape[-1])
    error = (free[:, weighted] - problem.reference[:, weighted]) * root
    P = 2.0 * (G.T @ G)
    q = 2.0 * (G.T @ error.ravel())
    contact = cells_problem(problem, cells)
    m = 3 * len(cells)
    hessian, linear, _ = objective.quadratic(contact)
    P[block_diagonal_index(len(cells))] += force_weight * hessian
    if linear is not None:
        q += force_weight * linear.ravel()
    blocks, lower, upper = [normal_rows(contact)], [contact.fz_min], [contact.fz_max]
    exact = contact.mu is not None and cone == "cone"
    if contact.mu is not None and not (exact and socp):
        blocks.append(pyramid_rows(contact, "pyramid" if exact else cone))
        lower.append(-np.inf)
        upper.append(0.0)
    if contact.torque_limits is not None:
        B_rows = np.zeros((m, m))
        B_rows[block_diagonal_index(len(cells))] = contact.contact_map()
        blocks.append(B_rows)
        bounds = torque_bounds(contact)
        lower.append(bounds[0])
        upper.append(bounds[1])
    rows = np.vstack(blocks)
    counts = [len(block) for block in blocks]
    l = np.concatenate([np.broadcast_to(b, (c,)) for b, c in zip(lower, counts)])
    u = np.concatenate([np.broadcast_to(b, (c,)) for b, c in zip(upper, counts)])
    cones = cone_matrices(contact) if exact else None
    qp = QP(P=P, q=q, A=rows, l=l, u=u, n_eq=0, soc=cones if socp else None)
    return HorizonQP(qp, cells, free, Gamma, None if socp else cones)
