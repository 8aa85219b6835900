"""OSQP (ADMM, sparse) called directly, warm-started from the previous primal/dual.
Multipliers: OSQP's ``y``, in :class:`~.base.BackendResult`'s convention; its
solved-inaccurate status is INACCURATE.

Limits: ``max_iter`` = 20000 ADMM iterations (OSQP's default is 4000; the tight
tolerances need up to about 19000 on the fuzzed problems) and ``time_limit`` =
:data:`~.base.TIME_LIMIT`; past either, MAX_ITER.
"""

from __future__ import annotations

import numpy as np
import osqp
from scipy import sparse

from footforce.allocation.result import Status
from footforce.allocation.solvers.base import TIME_LIMIT, QP, BackendResult, past_limit

_INF = osqp.constant("OSQP_INFTY")
_S = osqp.SolverStatus
_STATUSES = {
    _S.OSQP_SOLVED: Status.OPTIMAL,
    _S.OSQP_SOLVED_INACCURATE: Status.INACCURATE,
    _S.OSQP_PRIMAL_INFEASIBLE: Status.INFEASIBLE,
    _S.OSQP_PRIMAL_INFEASIBLE_INACCURATE: Status.INFEASIBLE,
}


class OsqpBackend:
    """OSQP, tight tolerances and solution polishing; a fresh setup per call (the
    sparsity of C changes with the feet), warm-started from the last solution."""

    name = "osqp"
    tolerance = 1e-5
    supports_soc = False
    warm_starts = True
    max_iter = 20000
    time_limit = TIME_LIMIT
    settings = dict(eps_abs=1e-9, eps_rel=1e-9, polishing=True, verbose=False)

    def __init__(self) -> None:
        self._start: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self) -> None:
        self._start = None

    def solve(self, qp: QP) -> BackendResult:
        solver = osqp.OSQP()
        solver.setup(sparse.csc_matrix(np.triu(qp.P)), qp.q, sparse.csc_matrix(qp.A),
                     np.maximum(qp.l, -_INF), np.minimum(qp.u, _INF), max_iter=self.max_iter,
                     time_limit=self.time_limit, **self.settings)
        if self._start is not None and self._start[0].shape == qp.q.shape \
                and self._start[1].shape == qp.l.shape:
            solver.warm_start(x=self._start[0], y=self._start[1])
        result = solver.solve(raise_error=False)
        if result.info.status_val == _S.OSQP_SIGINT:  # OSQP catches Ctrl-C itself: pass it on
            raise KeyboardInterrupt("osqp: interrupted")
        status = _STATUSES.get(result.info.status_val, Status.SOLVER_ERROR)
        if status is not Status.OPTIMAL:
            self._start = None
            if result.info.status_val == _S.OSQP_MAX_ITER_REACHED:
                return past_limit(self, "iterations")
            if result.info.status_val == _S.OSQP_TIME_LIMIT_REACHED:
                return past_limit(self, "time")
            return BackendResult(None, status, f"osqp: {result.info.status}")
        self._start = (result.x, result.y)
        return BackendResult(result.x, status, y=result.y)
