"""The paper's approaches 1-3 as one weighted minimum-norm solution, vectorised.

Each approach minimises F^T Q^-1 F subject to C F = W, with Q = L L^T block-diagonal:

- ``min-force`` (A1):  L_i = I                                 -> F = C^T (C C^T)^-1 W
- ``min-torque`` (A2): L_i = R_i J_i^-T  (L = D)               -> tau_c = C_D^+ W
- ``min-power`` (A3):  L_i = R_i J_i^-T diag(qd_i^2 + eps)^-1/2, the well-posed form of
  the paper's V = diag(qd)^-1 (equal to it as eps -> 0 wherever all rates are nonzero,
  finite at zero rates).

The solution is F = L z with z = (C L)^+ W, the minimiser of ||z|| among the least-squares
solutions of C L z = W; with C L of full row rank it is F = Q C^T (C Q C^T)^-1 W, solved
for all instants with the same number of stance feet at once with ``np.linalg.solve`` on stacked (6, 6)
systems. Where the wrench is not exactly reachable (two feet; collinear feet) the
least-squares forces are returned with status OUT_OF_REACH and their residual. These
allocators ignore friction, normal-force bounds and torque limits (the QPs honour them).
"""

from __future__ import annotations

import math
import time

import numpy as np

from allocation.batch import BatchAllocation, BatchProblem
from allocation.constraints import block_diagonal_index
from allocation.problem import (
    AllocationProblem,
    check_regular,
    cross,
    equilibrium_matrices,
    inverse_transpose,
    skew,
    sum_over_feet,
    wrench_residuals,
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
    D = rotations @ inverse_transpose(jacobians)  # D_i = R_i J_i^-T
    if objective == "torque":
        return D
    if joint_rates is None:
        raise ProblemError("min-power needs joint_rates; the problem has none")
    return D / np.sqrt(joint_rates**2 + eps)[..., None, :]


def weighted_min_norm(feet: np.ndarray, wrench: np.ndarray, L: np.ndarray | None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Forces (N, n, 3) [N] and residuals ||C F - W||_inf (N,) for N instants of n feet.

    ``feet`` (N, n, 3) [m], ``wrench`` (N, 6), ``L`` (N, n, 3, 3) or None (identity).
    With A_i = [I; [r_i]x] the blocks of C and Q_i = L_i L_i^T, the multipliers solve
    (sum_i A_i Q_i A_i^T) y = W and F_i = Q_i A_i^T y = Q_i (y_f + y_m x r_i): one stacked
    (6, 6) solve and 3x3 block products only. Instants whose solve leaves a residual
    (rank-deficient C L: two feet, collinear feet) are redone by pinv.
    """
    N, n, _ = feet.shape
    F, residual = np.zeros((N, n, 3)), np.full(N, np.inf)
    if n >= 3:  # two feet never span the six wrench directions
        # L L^T; numpy's stacked matmul is twice as fast on a contiguous right operand
        Q = None if L is None else L @ np.ascontiguousarray(L.swapaxes(-1, -2))
        try:
            y = np.linalg.solve(_gram(feet, Q), wrench[..., None])[..., 0]
            F, residual = _forces(feet, Q, y, wrench)
        except np.linalg.LinAlgError:  # an exactly singular instant: all by pinv below
            pass
    bad = ~(residual <= RESIDUAL_RTOL * np.maximum(1.0, np.abs(wrench).max(axis=1)))
    if bad.any():
        CL = equilibrium_matrices(feet[bad])
        if L is not None:  # C blockdiag(L_i): block i of C times L_i
            blocks = CL.reshape(-1, 6, n, 3).transpose(0, 2, 1, 3) @ L[bad]
            CL = blocks.transpose(0, 2, 1, 3).reshape(-1, 6, 3 * n)
        z = (np.linalg.pinv(CL, rcond=1e-12) @ wrench[bad][..., None]).reshape(-1, n, 3)
        F[bad] = z if L is None else (L[bad] @ z[..., None])[..., 0]
        residual[bad] = wrench_residuals(feet[bad], F[bad], wrench[bad])
    return F, residual


def _single_min_norm(problem: AllocationProblem, L: np.ndarray | None) -> tuple[np.ndarray, float]:
    """One instant with dense matrices: F = Q C^T (C Q C^T)^-1 W, Q = blockdiag(L_i L_i^T)
    (the per-call fast path; inf residual where the Gram matrix is singular)."""
    C, W, n = problem.equilibrium_matrix(), problem.wrench, problem.n_feet
    CQ = C
    if L is not None:
        Q = np.zeros((3 * n, 3 * n))
        Q[block_diagonal_index(n)] = L @ L.swapaxes(-1, -2)
        CQ = C @ Q
    try:
        F = CQ.T @ np.linalg.solve(CQ @ C.T, W)
    except np.linalg.LinAlgError:
        return np.zeros((n, 3)), math.inf
    return F.reshape(n, 3), float(np.abs(C @ F - W).max())


def _gram(feet: np.ndarray, Q: np.ndarray | None) -> np.ndarray:
    """C Q C^T = sum_i [Q_i, Q_i S_i^T; S_i Q_i, S_i Q_i S_i^T], S_i = [r_i]x, (N, 6, 6).

    With Q = I (min-force) the sums are closed: sum_i S_i = [sum_i r_i]x and
    sum_i S_i S_i^T = sum_i (|r_i|^2 I - r_i r_i^T)."""
    N, n, _ = feet.shape
    G = np.empty((N, 6, 6))
    if Q is None:
        G[:, :3, :3] = n * np.eye(3)
        G[:, 3:, :3] = skew(sum_over_feet(feet))
        G[:, 3:, 3:] = np.einsum("nij,nij->n", feet, feet)[:, None, None] * np.eye(3) - feet.swapaxes(1, 2) @ feet
    else:
        S = skew(feet)
        SQ = S @ Q
        G[:, :3, :3] = sum_over_feet(Q)
        G[:, 3:, :3] = sum_over_feet(SQ)
        G[:, 3:, 3:] = -sum_over_feet(SQ @ S)  # S^T = -S
    G[:, :3, 3:] = G[:, 3:, :3].swapaxes(1, 2)
    return G


def _forces(feet, Q, y, wrench):
    """F_i = Q_i (y_f + y_m x r_i) (N, n, 3) and the residual ||C F - W||_inf (N,)."""
    v = y[:, None, :3] + cross(y[:, None, 3:], feet)
    F = v if Q is None else (Q @ v[..., None])[..., 0]
    return F, wrench_residuals(feet, F, wrench)


def _out_of_reach_reason(n: int, residual: float) -> str:
    return (f"wrench out of reach of {n} stance feet: least-squares forces with "
            f"residual {residual:.3e}")


class ClosedFormAllocator:
    """One of the paper's approaches (``objective`` "force", "torque" or "power").

    Stateless: closed forms need no warm start, so ``reset()`` does nothing. The batched
    path is vectorised per stance count.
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
        F, residual = (np.zeros((0, 3)), 0.0) if n == 0 else _single_min_norm(problem, L)
        if not residual <= RESIDUAL_RTOL * problem.scale:
            # rank-deficient C Q C^T: the batched path's pinv gives the least-squares forces
            Fs, residuals = weighted_min_norm(problem.feet[None], problem.wrench[None],
                                              None if L is None else L[None])
            F, residual = Fs[0], float(residuals[0])
        ok = residual <= RESIDUAL_RTOL * problem.scale
        return Allocation(
            problem, F, Status.OPTIMAL if ok else Status.OUT_OF_REACH, None,
            time.perf_counter() - start, "" if ok else _out_of_reach_reason(n, residual))

    def allocate_batch(self, batch: BatchProblem) -> BatchAllocation:
        """All instants of ``batch``, vectorised over the instants with the same number of
        stance feet."""
        start = time.perf_counter()
        N, L_legs = batch.stance.shape
        forces = np.zeros((N, L_legs, 3))
        residual = np.zeros(N)
        for n, idx, legs in batch.stance_groups():
            if n == 0:
                continue  # no stance feet: the wrench is zero (validated), forces too
            cells = (idx[:, None], legs)

            def pick(array):
                return None if array is None else array[cells]

            try:
                L = weight_factors(self.objective, pick(batch.jacobians), pick(batch.rotations),
                                   pick(batch.joint_rates), self.eps)
            except ProblemError:  # name the singular leg by (instant, leg index), not its place in the group
                check_regular(batch.jacobians, "(instant, foot)", mask=batch.stance)
                raise
            forces[cells], residual[idx] = weighted_min_norm(pick(batch.feet),
                                                             batch.wrench[idx], L)
        scale = np.maximum(1.0, np.abs(batch.wrench).max(axis=1))
        status = np.full(N, Status.OPTIMAL, dtype=object)
        reason = [""] * N
        n_feet = batch.stance.sum(axis=1)
        for k in np.flatnonzero(~(residual <= RESIDUAL_RTOL * scale)):
            status[k] = Status.OUT_OF_REACH
            reason[k] = _out_of_reach_reason(int(n_feet[k]), residual[k])
        elapsed = time.perf_counter() - start
        return BatchAllocation(batch, forces, status, np.full(N, elapsed / N),
                               reason, None)
