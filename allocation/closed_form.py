"""The equilibrium-only closed forms: the paper's approaches 1-3 and the Joule minimum.

Each minimises an objective of :mod:`footforce.allocation.objectives`,
J(F) = sum_i 1/2 F_i^T H_i F_i + g_i^T F_i (+ c), subject to C F = W only: in
least-squares form J = 1/2 ||K F + h||^2 + const (K_i^T K_i = H_i), over the forces
computed with numpy by one function (:func:`min_norm`), on one instant's matrices or on
stacks of all instants of a batch with the same number of stance feet at once, by one of
two paths: where it is well conditioned (three or more feet, the Schur complement's pivots
estimating a condition number below ``SCHUR_COND``), the Schur-complement solve
F = H^-1 (C^T lambda - g) with the (6, 6) system C H^-1 C^T lambda = W + C H^-1 g; else
over the forces F = F_p + N a that meet the equilibrium (F_p the minimum-norm solution, N
a basis of C's null space, both from the SVD of C), so a is one small least-squares solve
(QR). ``min-force``,
``min-torque``, ``min-power`` are the paper's approaches 1-3 (F = C^T (C C^T)^-1 W for
the first); ``min-joule`` the motors' least copper loss for the full eq.-10 torque.

Where the wrench is not exactly reachable (two feet; collinear feet) the same formula
gives the least-squares forces -- F_p then the least-squares solution of C F = W of least
norm, so the residual is the least-squares minimum (Euclidean over the six components),
and among the forces that reach it the objective's best -- returned with status
OUT_OF_REACH and their residual. Near-singular legs keep the accuracy: on the SVD path
K (J^T R^T scaled by the weights) is never inverted and nothing is squared. An instant
with a singular leg (the project's test, :func:`footforce.jacobians.singular_jacobians`)
takes the SVD path, and where its minimiser is not unique (forces that move neither the
objective nor the wrench) gets the least-force one among the minimisers, the rule of
:mod:`~footforce.allocation.objectives`: the minimum-norm a, as ||F||^2 = ||F_p||^2 +
||a||^2.
These allocators ignore friction, normal-force bounds and torque limits (the
QPs honour them); their forces are graded against them afterwards
(:mod:`footforce.allocation.admissible`, friction against the exact cone): OPTIMAL means
admissible, INADMISSIBLE names the worst violation.
"""

from __future__ import annotations

import time

import numpy as np

from footforce.allocation.admissible import violation, violations
from footforce.allocation.batch import BatchAllocation, BatchProblem
from footforce.allocation.legs import LegData
from footforce.allocation.objectives import Objective, check_eps, named_objective
from footforce.allocation.problem import (RANK_RTOL, AllocationProblem, equilibrium_matrices,
                                          require_batch, require_problem)
from footforce.allocation.result import Allocation, Status

#: ||C F - W||_inf above this times max(1, ||W||_inf) means OUT_OF_REACH
RESIDUAL_RTOL = 1e-6
#: the Schur complement's condition (estimated from its Cholesky pivots) below which its
#: solve is kept: its error is about this times the machine epsilon (1e-10 relative)
SCHUR_COND = 1e6
#: at an instant with a singular leg, singular values of K N below this times K's largest
#: entry count as zero: the directions that move neither the objective nor the wrench,
#: along which the least force is taken (a singular leg's rounding leaves about 1e-16; a
#: leg the singular test passes keeps about 1e-9 or more)
LEAST_FORCE_RTOL = 1e-12


def min_norm(objective: Objective, legs: LegData, C: np.ndarray, wrench: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """Forces lead + (n, 3) [N] minimising ``objective`` among those closest to the
    equilibrium (the least-squares solutions of C F = W, all of its solutions where W is
    in reach), and their residuals ||C F - W||_inf (lead) [N or N m], for n >= 2 feet at
    one instant (lead ``()``) or at N instants (lead ``(N,)``).

    ``legs``: the legs' data, lead + (n,); ``C`` lead + (6, 3n) (eq. 11); ``wrench`` lead
    + (6,). With the objective as 1/2 ||K F + h||^2 (:meth:`Objective.root`):

    - where the (6, 6) Schur complement C K^-1 K^-T C^T is well conditioned (below
      ``SCHUR_COND``; n >= 3 feet not collinear, legs and weights not stiff), by it:
      F = K^-1 (z - h), z = (C K^-1)^T y, (C K^-1 K^-T C^T) y = W + C K^-1 h -- the
      common case, a Cholesky and a 6x6 solve;
    - elsewhere (:func:`_least_squares`) by the SVD C = U S V^T (rank r: the singular
      values above ``RANK_RTOL`` times the largest): the least-squares solutions are
      F = F_p + N a with F_p = V_r S_r^-1 U_r^T W the minimum-norm one and N = V_(r+1..3n)
      a basis of C's null space, and a the least-squares solution of (K N) a = -(K F_p +
      h) by QR. Nothing is squared and K is not inverted: the answer keeps its accuracy
      near singular legs and under stiff weights, and its residual is the least-squares
      minimum. Instants with a singular leg (:meth:`Objective.singular`) take this path,
      a the minimum-norm solution (K N's singular values below ``LEAST_FORCE_RTOL``
      times K's largest entry dropped): the least force among the minimisers.
    """
    lead, m = C.shape[:-2], C.shape[-1]
    n = m // 3
    K, h = objective.root(legs)  # lead + (n, 3, 3) or one (3, 3); lead + (n, 3) or None
    forces = np.empty(lead + (m,))
    singular = objective.singular(legs)
    singular = (np.zeros(lead, dtype=bool) if singular is None
                else np.asarray(singular).any(axis=-1))  # lead: an instant with one
    fast = np.zeros(lead, dtype=bool)
    if n > 2 and not singular.all():
        if singular.any():  # the Schur solve needs K^-1: the regular instants only
            part = np.empty((int((~singular).sum()), m))
            fast[~singular] = _schur(C[~singular], K if K.ndim == 2 else K[~singular],
                                     None if h is None else h[~singular],
                                     wrench[~singular], part)
            forces[~singular] = part
        else:
            fast = _schur(C, K, h, wrench, forces)
    if not fast.all():
        rest = () if not lead else ~fast
        U, S, Vt = np.linalg.svd(C[rest])  # (..., 6, 6), (..., 6), (..., m, m)
        rank = (S > RANK_RTOL * S[..., :1]).sum(axis=-1)
        Kr = None if objective.isotropic else K if K.ndim == 2 else K[rest]
        hr = None if h is None else h[rest]
        if not lead:
            forces[()] = _least_squares(U, S, Vt, wrench, Kr, hr, int(rank), bool(singular))
        else:
            part, least = forces[rest], singular[rest]
            for r in np.unique(rank).tolist():  # instants by the rank of C (few ranks)
                at = rank == r
                part[at] = _least_squares(U[at], S[at], Vt[at], wrench[rest][at],
                                          Kr if Kr is None or Kr.ndim == 2 else Kr[at],
                                          None if hr is None else hr[at], r, least[at])
            forces[rest] = part
    residual = np.abs((C @ forces[..., None])[..., 0] - wrench).max(axis=-1)
    return forces.reshape(lead + (n, 3)), residual


def _schur(C: np.ndarray, K: np.ndarray, h: np.ndarray | None, wrench: np.ndarray,
           forces: np.ndarray) -> np.ndarray:
    """The Schur-complement solve of :func:`min_norm` into ``forces`` (lead + (m,)) where
    it is well conditioned; returns where (lead-shaped bool)."""
    lead, m = C.shape[:-2], C.shape[-1]
    L = np.linalg.inv(K)  # K^-1 per leg (regular: min_norm sends singular legs elsewhere)
    *_, rows, _ = C.shape
    CL = (C.reshape(*lead, rows, m // 3, 3).swapaxes(-2, -3) @ L).swapaxes(-2, -3).reshape(C.shape)
    rhs = wrench if h is None else wrench + (CL @ h.reshape(*lead, m)[..., None])[..., 0]
    gram = CL @ CL.swapaxes(-1, -2)
    try:
        pivots = np.linalg.cholesky(gram).diagonal(0, -2, -1)
    except np.linalg.LinAlgError:  # one not positive definite (collinear feet): all robust
        return np.zeros(lead, dtype=bool)
    fast = (pivots * pivots).min(axis=-1) * SCHUR_COND > gram.diagonal(0, -2, -1).max(axis=-1)
    at = () if not lead else fast
    if lead and not fast.any() or not lead and not fast:
        return fast
    z = (CL[at].swapaxes(-1, -2) @ np.linalg.solve(gram[at], rhs[at][..., None]))[..., 0]
    if h is not None:
        z = z - h[at].reshape(z.shape)
    Lz = L if L.ndim == 2 else L[at]
    forces[at] = (Lz @ z.reshape(*z.shape[:-1], m // 3, 3)[..., None]).reshape(z.shape)
    return fast


def _least_squares(U: np.ndarray, S: np.ndarray, Vt: np.ndarray, wrench: np.ndarray,
                   K: np.ndarray, h: np.ndarray | None, r: int,
                   least: np.ndarray | bool = False) -> np.ndarray:
    """F = F_p + N a (stacked, lead + (m,)) of :func:`min_norm` for C's SVD (U, S, Vt) of
    rank r at every instant of the stack, the objective's root (K, h): K lead + (n, 3, 3)
    or one (3, 3), or None for an isotropic objective (whose minimiser is F_p); where
    ``least`` (lead bool: an instant with a singular leg), a of least norm."""
    m = Vt.shape[-1]
    projected = (U[..., :r].swapaxes(-1, -2) @ wrench[..., None]) / S[..., :r, None]
    F_p = (Vt[..., :r, :].swapaxes(-1, -2) @ projected)[..., 0]  # lead + (m,)
    if K is None:  # K = c I (min-force): K F_p is already orthogonal to K N
        return F_p
    null = Vt[..., r:, :].swapaxes(-1, -2)  # lead + (m, m - r), orthonormal columns
    lead = null.shape[:-2]
    KN = (K @ null.reshape(*lead, m // 3, 3, m - r)).reshape(null.shape)
    target = (K @ F_p.reshape(*lead, m // 3, 3)[..., None])[..., 0]
    if h is not None:
        target = target + h
    # one QR of [K N | K F_p + h] gives R and Q^T (K F_p + h): a = -R^-1 Q^T (K F_p + h)
    R = np.linalg.qr(np.concatenate([KN, target.reshape(*lead, m, 1)], axis=-1), mode="r")
    square, right = R[..., :m - r, :m - r], R[..., :m - r, m - r:]
    least = np.broadcast_to(least, lead)
    a = np.empty(right.shape)
    if least.any():  # K N = Q R: the least-norm a of R a = Q^T (K F_p + h) is K N's
        size = np.abs(K).max() if K.ndim == 2 else np.abs(K[least]).max(axis=(-3, -2, -1))
        a[least] = _least_norm(square[least], right[least], size)
    if not least.all():
        a[~least] = np.linalg.solve(square[~least], right[~least])
    return F_p - (null @ a)[..., 0]


def _least_norm(R: np.ndarray, b: np.ndarray, size) -> np.ndarray:
    """The least-norm least-squares solutions a (..., k, 1) of R a = b (R (..., k, k)),
    singular values of R below ``LEAST_FORCE_RTOL`` times ``size`` (K's largest entry,
    (...,) or a float: R = Q^T K N with N orthonormal) taken as zero."""
    U, S, Vt = np.linalg.svd(R)
    cutoff = LEAST_FORCE_RTOL * np.asarray(size)[..., None]
    inverse = np.divide(1.0, S, out=np.zeros_like(S), where=S > cutoff)
    return Vt.swapaxes(-1, -2) @ (inverse[..., None] * (U.swapaxes(-1, -2) @ b))


def _out_of_reach_reason(n: int, residual: float) -> str:
    return (f"wrench out of reach of {n} stance feet: least-squares forces with "
            f"residual {residual:.3e}")


class ClosedFormAllocator:
    """The equilibrium-only minimum of ``objective`` (an
    :class:`~footforce.allocation.objectives.Objective`, or its name "force", "torque",
    "power", "joule"; ``eps`` is the power weights' floor, read by "power").

    Stateless: closed forms need no warm start, so ``reset()`` does nothing. One instant
    and a whole batch go through the same solve (:func:`min_norm`): plain matrices for
    one, stacks for many.
    """

    #: option -> (unit, description), for :func:`footforce.allocation.allocator_options`
    OPTION_DOCS = {
        "eps": ("rad^2/s^2", "floor of the power weights qd^2 + eps, > 0 (min-power: "
                "finite forces at zero joint rates)"),
    }

    def __init__(self, objective: str | Objective, *, eps: float = 1e-8) -> None:
        self.eps = check_eps(eps)
        self.objective = (objective if isinstance(objective, Objective)
                          else named_objective(objective, eps=self.eps))
        self.name = f"min-{self.objective.name}"

    def __repr__(self) -> str:
        return f"ClosedFormAllocator({self.objective!r})"

    def reset(self) -> None:
        """Nothing to forget."""

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """The closed-form forces for ``problem`` (each foot's objective terms times its
        ``foot_weights``): OPTIMAL, INADMISSIBLE (the equilibrium met, a constraint
        broken), or OUT_OF_REACH with the least-squares residual."""
        start = time.perf_counter()
        require_problem(problem, self.name, foot_weights=True)
        self.objective.check(problem, self.name)
        n = problem.n_feet
        if n < 2:  # zero forces: the wrench of such a problem is validated zero
            F, residual = np.zeros((n, 3)), 0.0
        else:  # the problem is the legs' data of one instant (lead (n,)), its feet weighted
            F, residual = min_norm(self.objective.weighted(problem.foot_weights), problem,
                                   problem.equilibrium_matrix(), problem.wrench)
            residual = float(residual)
        if residual <= RESIDUAL_RTOL * problem.scale:
            reason = violation(problem, F)
            status = Status.INADMISSIBLE if reason else Status.OPTIMAL
        else:
            status, reason = Status.OUT_OF_REACH, _out_of_reach_reason(n, residual)
        return Allocation(problem, F, status, None, time.perf_counter() - start, reason)

    def allocate_batch(self, batch: BatchProblem) -> BatchAllocation:
        """All instants of ``batch``, solved together per number of stance feet (and rank
        of C); graded together, with the statuses of :meth:`allocate`. An empty batch (N = 0) gives an
        empty allocation."""
        start = time.perf_counter()
        require_batch(batch, self.name)
        self.objective.check(batch, self.name)
        N = len(batch)
        forces, residual = np.zeros(batch.feet.shape), np.zeros(N)
        scale = np.maximum(1.0, np.abs(batch.wrench).max(axis=1))
        for n, idx, legs in batch.stance_groups():
            if n < 2:  # zero forces (a zero wrench, validated)
                continue
            cells = (idx[:, None], legs)
            group, C = batch.take(cells), equilibrium_matrices(batch.feet[cells])
            forces[cells], residual[idx] = min_norm(self.objective, group, C, batch.wrench[idx])
        status = np.full(N, Status.OPTIMAL, dtype=object)
        reason = [""] * N
        n_feet = batch.stance.sum(axis=1)
        out_of_reach = ~(residual <= RESIDUAL_RTOL * scale)
        for k in np.flatnonzero(out_of_reach):
            status[k] = Status.OUT_OF_REACH
            reason[k] = _out_of_reach_reason(int(n_feet[k]), residual[k])
        for k, why in violations(batch, forces, scale=scale).items():
            if not out_of_reach[k]:
                status[k], reason[k] = Status.INADMISSIBLE, why
        elapsed = time.perf_counter() - start
        return BatchAllocation(batch, forces, status, np.full(N, elapsed / max(N, 1)), reason,
                               None)
