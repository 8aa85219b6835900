"""The baselines ``footforce bench timing`` times beside the allocators, on the same
problems: what a user would otherwise write.

- ``raw-daqp``: ``qp-force``'s own QP -- its
  :meth:`~footforce.allocation.qp.QPAllocator.build_qp`: the equilibrium, the fz bounds,
  the friction pyramid and the torque limits -- solved by a bare ``daqp.solve``;
  :func:`raw_daqp` does the same for any allocator with a ``build_qp`` (the reference a
  QP row is timed against, alternately). The matrices are built before timing, only
  the vendor call is timed;
- ``cvxpy-clarabel``: the same QP written out apart from :mod:`footforce.allocation`, as
  a parametrised cvxpy Problem (C, W, the contact map and the free torques its
  parameters, compiled once per (n, mu, fz bounds, torque limits)) solved by Clarabel.

Each factory returns ``(call, prepare)``: ``prepare(problems)`` before timing, then
``call(problem) -> Allocation`` whose ``solve_time`` is the vendor call's alone.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.linalg import block_diag

from footforce.allocation import AllocationProblem, Status, get_allocator
from footforce.allocation.result import Allocation
from footforce.errors import ProblemError

#: DAQP's ``sense`` code of an equality row
_EQUALITY = 5


def daqp_form(qp) -> tuple:
    """A ``qpsolvers.Problem`` (min 1/2 x^T P x + q^T x s.t. G x <= h, A x = b) as the
    arguments (H, f, A, upper, lower, sense) of ``daqp.solve``: the equalities first."""
    m = qp.P.shape[0]
    G = np.zeros((0, m)) if qp.G is None else qp.G
    h = np.zeros(0) if qp.h is None else qp.h
    A = np.zeros((0, m)) if qp.A is None else qp.A
    b = np.zeros(0) if qp.b is None else qp.b
    sense = np.zeros(len(b) + len(h), dtype=np.int32)
    sense[:len(b)] = _EQUALITY
    return (qp.P, qp.q, np.vstack([A, G]), np.concatenate([b, h]),
            np.concatenate([b, np.full(len(h), -np.inf)]), sense)


def raw_daqp(builder):
    """``(call, prepare)`` of a bare ``daqp.solve`` on ``builder.build_qp(problem)`` (an
    allocator's own QP, its rows one-sided -- a two-sided bound as two -- where
    :meth:`allocate` solves them two-sided and row-scaled).
    A problem ``build_qp`` refuses (ProblemError) has that error raised by ``call``."""
    import daqp

    prepared: dict[int, tuple | ProblemError] = {}

    def call(problem: AllocationProblem) -> Allocation:
        data = prepared.get(id(problem))
        if data is None:  # matrices built outside the timed call, by prepare
            raise RuntimeError("problem not prepared")
        if isinstance(data, ProblemError):
            raise data
        start = time.perf_counter()
        x, _, exitflag, _ = daqp.solve(*data)
        elapsed = time.perf_counter() - start
        ok = exitflag >= 1
        forces = x.reshape(-1, 3) if ok else np.zeros((problem.n_feet, 3))
        return Allocation(problem, forces, Status.OPTIMAL if ok else Status.INFEASIBLE, "daqp", elapsed,
                          "" if ok else f"daqp exitflag {exitflag}")

    def prepare(problems):
        for p in problems:
            try:
                prepared[id(p)] = daqp_form(builder.build_qp(p))
            except ProblemError as exc:
                prepared[id(p)] = exc

    return call, prepare


def _raw_daqp_call():
    return raw_daqp(get_allocator("qp-force", solver="daqp"))


def _cvxpy_call():
    import cvxpy as cp

    models: dict[tuple, tuple] = {}

    def constants(problem: AllocationProblem) -> tuple:
        """What a model bakes in (C, W, the contact map and the free torques are its
        parameters)."""
        limits = problem.torque_limits
        return (problem.n_feet, problem.mu, problem.fz_min, problem.fz_max,
                None if limits is None else tuple(np.ravel(limits).tolist()))

    def model(problem: AllocationProblem):
        key = constants(problem)
        if key not in models:
            n = problem.n_feet
            x = cp.Variable(3 * n)
            C, W = cp.Parameter((6, 3 * n)), cp.Parameter(6)
            B, free = cp.Parameter((3 * n, 3 * n)), cp.Parameter(3 * n)
            fx, fy, fz = x[0::3], x[1::3], x[2::3]
            constraints = [C @ x == W, fz >= problem.fz_min]
            if math.isfinite(problem.fz_max):
                constraints.append(fz <= problem.fz_max)
            if problem.mu is not None:
                mu = problem.mu
                constraints += [fx <= mu * fz, -fx <= mu * fz, fy <= mu * fz, -fy <= mu * fz]
            if key[4] is not None:  # |free - J^T R^T F| <= limit on each joint with a finite one
                limits = np.array(key[4])
                bounded = np.flatnonzero(np.isfinite(limits))
                constraints.append(cp.abs((free - B @ x)[bounded]) <= limits[bounded])
            models[key] = (cp.Problem(cp.Minimize(0.5 * cp.sum_squares(x)), constraints), x, (C, W, B, free))
        return models[key]

    def call(problem: AllocationProblem) -> Allocation:
        qp, x, (C, W, B, free) = model(problem)
        C.value, W.value = problem.equilibrium_matrix(), problem.wrench
        if problem.torque_limits is not None:
            B.value, free.value = block_diag(*problem.contact_map()), np.ravel(problem.free_torques)
        start = time.perf_counter()
        try:
            qp.solve(solver=cp.CLARABEL)
            status = qp.status
        except cp.error.SolverError as exc:
            status = f"solver error: {exc}"
        elapsed = time.perf_counter() - start
        ok = status == cp.OPTIMAL and x.value is not None
        forces = x.value.reshape(-1, 3) if ok else np.zeros((problem.n_feet, 3))
        failure = Status.INFEASIBLE if status == cp.INFEASIBLE else Status.SOLVER_ERROR
        return Allocation(problem, forces, Status.OPTIMAL if ok else failure, "clarabel", elapsed,
                          "" if ok else f"cvxpy status {status}")

    def prepare(problems):  # compile each model once: the parametrised fast path
        for problem in {constants(p): p for p in problems}.values():
            call(problem)

    return call, prepare


#: the baselines of ``bench timing``: name -> (solver label, factory of (call, prepare))
BASELINES = {"raw-daqp": ("daqp", _raw_daqp_call), "cvxpy-clarabel": ("clarabel", _cvxpy_call)}
