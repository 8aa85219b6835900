"""The paper's approaches 1-3 as one weighted minimum-norm solution, vectorised.

Each approach minimises F^T Q^-1 F subject to C F = W, with Q = L L^T block-diagonal:

- ``min-force`` (A1):  L_i = I                                 -> F = C^T (C C^T)^-1 W
- ``min-torque`` (A2): L_i = R_i J_i^-T  (L = D)               -> tau_c = C_D^+ W
- ``min-power`` (A3):  L_i = R_i J_i^-T diag(qd_i^2 + eps)^-1/2, the well-posed form of
  the paper's V = diag(qd)^-1 (equal to it as eps -> 0 wherever all rates are nonzero,
  finite at zero rates).

The solution is F = L z with z = (C L)^+ W, the minimiser of ||z|| among the least-squares
solutions of C L z = W; with C L of full row rank it is F = Q C^T (C Q C^T)^-1 W, solved
for all instants of a stance pattern at once with ``np.linalg.solve`` on stacked (6, 6)
systems. Where the wrench is not exactly reachable (two feet; collinear feet) the
least-squares forces are returned with status OUT_OF_REACH and their residual. These
allocators ignore friction, normal-force bounds and torque limits (the QPs honour them).
"""

from __future__ import annotations

import math
import time

import numpy as np

from allocation.batch import BatchAllocation, BatchProblem
from allocation.problem import (
    AllocationProblem,
    cross,
    equilibrium_matrices,
    inverse_transpose,
)
from allocation.result import Allocation, Status
from footforce.errors import ProblemError

#: ||C F - W||_inf above this times max(1, ||W||_inf) means OUT_OF_REACH
RESIDUAL_RTOL = 1e-6
OBJECTIVES = ("force", "torque", "power")


def check_eps(eps) -> float:
    """The min-power regulariser eps > 0 [rad^2/s^2]; ProblemError naming it otherwise."""
    if not (isinstance(eps, (int, float)) and math.isfinite(eps) and eps > 0):
        raise ProblemError(f"eps must be a finite number > 0, got {eps!r}")
    return float(eps)


def weight_factors(objective: str, jacobians, rotations, joint_rates, eps: float):
    """Blocks L_i (..., n, 3, 3) of Q = L L^T for ``objective``; None for min-force.

    Raises ProblemError for missing jacobians / joint rates or a singular Jacobian.
    """
    if objective == "force":
        return None
    if jacobians is None:
        raise ProblemError(f"min-{objective} needs jacobians; the problem has none")
    label = "(instant, foot)" if jacobians.ndim > 3 else "foot"
    D = rotations @ inverse_transpose(jacobians, label)  # D_i = R_i J_i^-T
    if objective == "torque":
        return D
    if joint_rates is None:
        raise ProblemError("min-power needs joint_rates; the problem has none")
    return D / np.sqrt(joint_rates**2 + eps)[..., None, :]


def weighted_min_norm(feet: np.ndarray, wrench: np.ndarray, L: np.ndarray | None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Forces (N, n, 3) [N] and residuals ||C F - W||_inf (N,) for N instants of n feet.

    ``feet`` (N, n, 3) [m], ``wrench`` (N, 6), ``L`` (N, n, 3, 3) or None (identity).
    Instants whose solve leaves a residual (rank-deficient C L) are redone by pinv.
    """
    N, n, _ = feet.shape
    C = equilibrium_matrices(feet)
    CL = C if L is None else _times_blocks(feet, L)
    rhs = wrench[..., None]
    F, residual = np.zeros((N, n, 3)), np.full(N, np.inf)
    if n >= 3:  # two feet never span the six wrench directions
        try:
            z = CL.swapaxes(1, 2) @ np.linalg.solve(CL @ CL.swapaxes(1, 2), rhs)
            F, residual = _forces(C, L, z, rhs)
        except np.linalg.LinAlgError:  # an exactly singular instant: all by pinv below
            pass
    bad = ~(residual <= RESIDUAL_RTOL * np.maximum(1.0, np.abs(wrench).max(axis=1)))
    if bad.any():
        z = np.linalg.pinv(CL[bad], rcond=1e-12) @ rhs[bad]
        F[bad], residual[bad] = _forces(C[bad], None if L is None else L[bad], z, rhs[bad])
    return F, residual


def _times_blocks(feet: np.ndarray, L: np.ndarray) -> np.ndarray:
    """C blockdiag(L_i) (N, 6, 3n): block i is [L_i; r_i x (columns of L_i)]."""
    N, n, _ = feet.shape
    moments = cross(feet[:, :, None, :], L.swapaxes(-1, -2)).swapaxes(-1, -2)
    return np.concatenate([L, moments], axis=2).transpose(0, 2, 1, 3).reshape(N, 6, 3 * n)


def _forces(C, L, z, rhs):
    """F = L z (N, n, 3) and its residual ||C F - W||_inf (N,)."""
    N, m, _ = z.shape
    F = z.reshape(N, m // 3, 3) if L is None else (L @ z.reshape(N, m // 3, 3, 1))[..., 0]
    return F, np.abs(C @ F.reshape(N, m, 1) - rhs)[..., 0].max(axis=1)


def _out_of_reach_reason(n: int, residual: float) -> str:
    return (f"wrench out of reach of {n} stance feet: least-squares forces with "
            f"residual {residual:.3e}")


class ClosedFormAllocator:
    """One of the paper's approaches (``objective`` "force", "torque" or "power").

    Stateless: closed forms need no warm start, so ``reset()`` does nothing. The batched
    path is vectorised per stance pattern.
    """

    def __init__(self, objective: str, *, eps: float = 1e-8) -> None:
        if objective not in OBJECTIVES:
            raise ProblemError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        self.objective = objective
        self.eps = check_eps(eps)
        self.name = f"min-{objective}"

    def __repr__(self) -> str:
        eps = f", eps={self.eps}" if self.objective == "power" else ""
        return f"ClosedFormAllocator({self.objective!r}{eps})"

    def reset(self) -> None:
        """Nothing to forget."""

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """The closed-form forces for ``problem`` (OPTIMAL, or OUT_OF_REACH with the
        least-squares residual)."""
        start = time.perf_counter()
        n = problem.n_feet
        L = weight_factors(self.objective, problem.jacobians, problem.rotations,
                           problem.joint_rates, self.eps)
        if n == 0:
            F, residual = np.zeros((0, 3)), 0.0
        else:
            Fs, residuals = weighted_min_norm(problem.feet[None], problem.wrench[None],
                                              None if L is None else L[None])
            F, residual = Fs[0], float(residuals[0])
        ok = residual <= RESIDUAL_RTOL * problem.scale
        tau_c = None if problem.jacobians is None else (problem.contact_map()
                                                         @ F[..., None])[..., 0]
        return Allocation(
            problem, F, tau_c, Status.OPTIMAL if ok else Status.OUT_OF_REACH, None,
            time.perf_counter() - start, "" if ok else _out_of_reach_reason(n, residual))

    def allocate_batch(self, batch: BatchProblem) -> BatchAllocation:
        """All instants of ``batch``, vectorised over the instants of each stance pattern."""
        start = time.perf_counter()
        N, L_legs = batch.stance.shape
        forces = np.zeros((N, L_legs, 3))
        residual = np.zeros(N)
        for mask, idx in batch.stance_groups():
            if not mask.any():
                continue  # no stance feet: the wrench is zero (validated), forces too
            cells = np.ix_(idx, np.flatnonzero(mask))

            def pick(array):
                return None if array is None else array[cells]

            L = weight_factors(self.objective, pick(batch.jacobians),
                               pick(batch.rotations), pick(batch.joint_rates), self.eps)
            forces[cells], residual[idx] = weighted_min_norm(pick(batch.feet),
                                                             batch.wrench[idx], L)
        torques = None
        if batch.jacobians is not None:  # tau_c,i = J_i^T R_i^T F_i (zero where F is)
            RtF = np.einsum("nlkj,nlk->nlj", batch.rotations, forces)
            torques = np.einsum("nlji,nlj->nli", batch.jacobians, RtF)
        scale = np.maximum(1.0, np.abs(batch.wrench).max(axis=1))
        status = np.full(N, Status.OPTIMAL, dtype=object)
        reason = [""] * N
        n_feet = batch.stance.sum(axis=1)
        for k in np.flatnonzero(~(residual <= RESIDUAL_RTOL * scale)):
            status[k] = Status.OUT_OF_REACH
            reason[k] = _out_of_reach_reason(int(n_feet[k]), residual[k])
        elapsed = time.perf_counter() - start
        return BatchAllocation(batch, forces, torques, status, np.full(N, elapsed / N),
                               reason, None)
