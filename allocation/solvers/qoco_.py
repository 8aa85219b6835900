"""QOCO (an interior-point solver for small SOCPs with a quadratic objective) called
directly: a backend with second-order cones, for the exact friction cone in a fraction of
Clarabel's time.

Each solve sets QOCO up afresh from its compiled module (``qoco.qoco_ext``: 20 us; the
Python wrapper's ``QOCO.setup`` costs 0.3 ms in scipy conversions), so an answer depends
on the QP alone: QOCO 0.3.2's ``update_matrix_data`` re-equilibrates the new data from
the old data's scaling, and a reused workspace answered up to 25% off a fresh one with
Ruiz equilibration on and 1e-7 off without. The sparse matrices (the exact nonzero
pattern of P's upper triangle, the equality rows and the inequality and cone rows) are
kept per pattern and their data rewritten in place. Multipliers: QOCO's ``y``
(equalities) and ``z`` (inequalities, then cones), with P x + q + A^T y + G^T z = 0,
G x + s = h, s and z in the cones, as :func:`~.base.two_sided` and
:class:`~.base.BackendResult` take them.

QOCO does not detect infeasibility: an infeasible problem runs to the iteration limit or
ends in a numerical error. So a solve that ends neither QOCO_SOLVED nor
QOCO_SOLVED_INACCURATE (within :data:`INACCURATE_TOLERANCE`; certified as any answer) is
handed to Clarabel (:class:`~.clarabel_.ClarabelBackend`), which does detect it:
INFEASIBLE where Clarabel finds the problem infeasible; else past QOCO's default iteration
limit Clarabel's certified answer (QOCO stalled there on 5 of 217,140 fuzzed soft exact-cone
allocations that were robustly feasible), past a limit the caller set MAX_ITER naming it, and after QOCO_NUMERICAL_ERROR (1 in 20 of the fuzzed exact-cone
problems: one foot, wrenches far from 1 N, tiny Jacobians) Clarabel's answer --
certified as any backend's -- or its failure, the reason naming QOCO's. The fallback
costs Clarabel's time on top of QOCO's, on those problems only.

Limits: ``max_iters`` = :attr:`QocoBackend.max_iter` interior-point iterations (QOCO's
default is 200; the fuzzed problems it solved took at most 18); QOCO has no wall-time
limit, so the iterations bound it; the fallback on Clarabel has Clarabel's limits (200
iterations, :data:`~.base.TIME_LIMIT`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from qoco import qoco_ext
from scipy import sparse

from footforce.allocation.result import Status
from footforce.allocation.solvers.base import (QP, BackendResult, one_sided, past_limit,
                                               two_sided)
from footforce.allocation.solvers.clarabel_ import ClarabelBackend

#: QOCO's absolute and relative tolerances (its defaults, 1e-7, left forces up to 5e-5
#: relative off the cone's optimum where friction binds; at 1e-11 97 of 100 such problems
#: are within 1e-6 and all within 2.2e-6, a floor 1e-12 and 1e-13 do not lower)
TOLERANCE = 1e-11
#: QOCO's tolerances for QOCO_SOLVED_INACCURATE (its defaults 1e-5): a solve that stalls
#: short of TOLERANCE but within these is an answer too (certified as QOCO_SOLVED's)
INACCURATE_TOLERANCE = 1e-9
#: QOCO's statuses that come with an answer
_ANSWERS = (int(qoco_ext.QOCO_SOLVED), int(qoco_ext.QOCO_SOLVED_INACCURATE))
#: Ruiz equilibration passes (QOCO's default 0; 5 halve the error at the same tolerance)
RUIZ = 5
#: sparse matrices kept (one set per pattern); past this many, all are dropped
_MAX_PATTERNS = 32


def _csc(matrix: sparse.csc_matrix) -> qoco_ext.CSC:
    """QOCO's copy of ``matrix`` (none for a matrix without rows)."""
    return qoco_ext.CSC(matrix if matrix.shape[0] else None)


@lru_cache(maxsize=8)
def _lower(m: int) -> np.ndarray:
    """The (m, m) boolean mask of the lower triangle (diagonal included), read-only."""
    mask = np.tri(m, dtype=bool)
    mask.flags.writeable = False
    return mask


class QocoBackend:
    """QOCO with abstol = reltol = :data:`TOLERANCE` and :data:`RUIZ` equilibration passes;
    rows A_eq x = b_eq, G x + s = h with s in R_+^l x SOC(3)^n_cones."""

    name = "qoco"
    tolerance = 1e-6
    supports_soc = True
    warm_starts = False
    max_iter = 50
    time_limit = None  # QOCO has none (see the module)

    def __init__(self) -> None:
        self._patterns: dict[tuple, tuple] = {}
        self._settings = qoco_ext.QOCOSettings()
        qoco_ext.set_default_settings(self._settings)
        for setting, value in (("verbose", 0), ("abstol", TOLERANCE), ("reltol", TOLERANCE),
                               ("abstol_inacc", INACCURATE_TOLERANCE),
                               ("reltol_inacc", INACCURATE_TOLERANCE), ("ruiz_iters", RUIZ)):
            setattr(self._settings, setting, value)
        self._clarabel: ClarabelBackend | None = None  # made on QOCO's first failure

    def reset(self) -> None:
        """Drop the sparse matrices kept per pattern (QOCO itself keeps no state)."""
        self._patterns.clear()

    def solve(self, qp: QP) -> BackendResult:
        A_eq, b_eq, G, h = one_sided(qp)
        m, n_lin, n_cones = qp.q.size, len(h), 0
        if qp.soc is not None:  # s = S_k x in SOC  <=>  (-S_k) x + s = 0
            n_cones = len(qp.soc)
            G = np.vstack((G, -qp.soc.reshape(-1, m)))
            h = np.concatenate((h, np.zeros(3 * n_cones)))
        # a matrix's CSC order is its transpose's row-major order (P: the upper triangle,
        # the lower one of P^T)
        dense = (qp.P.T, A_eq.T, G.T)
        masks = [np.not_equal(M, 0.0) for M in dense]
        masks[0] &= _lower(m)
        key = (m, len(b_eq), n_lin, n_cones, *(mask.tobytes() for mask in masks))
        matrices = self._patterns.get(key)
        if matrices is None:
            if len(self._patterns) >= _MAX_PATTERNS:
                self._patterns.clear()
            matrices = self._patterns[key] = tuple(
                sparse.csc_matrix(M) for M in (np.triu(qp.P), A_eq, G))
        else:
            for matrix, M, mask in zip(matrices, dense, masks):
                matrix.data[:] = M[mask]
        self._settings.max_iters = self.max_iter
        solver = qoco_ext.QOCOSolver(
            m, len(h), len(b_eq), _csc(matrices[0]), qp.q, _csc(matrices[1]), b_eq,
            _csc(matrices[2]), h, n_lin, n_cones, np.full(n_cones, 3, dtype=np.int32),
            self._settings)
        solver.solve()
        solution = solver.solution
        if solution.status not in _ANSWERS:
            return self._failure(qp, solution)
        z = solution.z
        cones = None if qp.soc is None else z[n_lin:].reshape(-1, 3)
        return BackendResult(solution.x, Status.OPTIMAL,
                             y=two_sided(qp, solution.y, z[:n_lin]), z=cones)

    def _failure(self, qp: QP, solution) -> BackendResult:
        """What ``qp`` gets where QOCO ended without an answer (``solution``):
        INFEASIBLE if Clarabel finds it so; else, past QOCO's default iteration limit,
        Clarabel's certified answer, past a limit the caller set MAX_ITER naming it; else (QOCO_NUMERICAL_ERROR) Clarabel's answer, or its failure with
        the reason naming QOCO's."""
        if self._clarabel is None:
            self._clarabel = ClarabelBackend()
        verdict = self._clarabel.solve(qp)
        if (solution.status == int(qoco_ext.QOCO_MAX_ITER)
                and verdict.status is not Status.INFEASIBLE):
            if verdict.status is Status.OPTIMAL and self.max_iter == QocoBackend.max_iter:
                return verdict  # QOCO stalled at its default limit: Clarabel's certified answer
            return past_limit(self, "iterations")  # a limit of the caller's, or no answer at all
        if verdict.status is Status.OPTIMAL:
            return verdict
        return verdict._replace(reason=(
            f"{verdict.reason} (qoco, which does not detect infeasibility: "
            f"{qoco_ext.qoco_solve_status(solution.status).name} after {solution.iters} "
            "iterations)"))
