"""DAQP (dual active-set, dense) called directly: the hot-path backend.

One ``daqp.Model`` workspace per QP shape is kept, so consecutive solves reuse its
memory and start from the previous active set (DAQP's warm start). Multipliers: DAQP's
``lam``, already in :class:`~.base.BackendResult`'s convention.

Limits: ``iter_limit`` = 1000 active-set changes (DAQP's default is 10000; no fuzzed
problem took more than 20) and ``time_limit`` = :data:`~.base.TIME_LIMIT`; past either,
MAX_ITER.

The retry after a failed or uncertified solve (:meth:`DaqpBackend.solve_again`) runs
DAQP's proximal-point iterations (:data:`PROXIMAL`) in a workspace of its own: on about
0.5 % of the fuzzed feasible qp-torque/qp-power/qp-joule problems (ill-conditioned
Hessians: planar feet, zero or huge joint rates) DAQP's direct mode reports them
infeasible, or stops with a KKT residual just past the certificate's tolerance, and the
proximal mode solves every one of them (certified). It is only the retry: along
directions where the objective is nearly flat (a soft equilibrium with wrench_weight
1e8) it stops where the objective is optimal to its tolerance but the forces are not
the direct mode's.
"""

from __future__ import annotations

import daqp
import numpy as np

from footforce.allocation.result import Status
from footforce.allocation.solvers.base import TIME_LIMIT, QP, BackendResult, past_limit

_EXITFLAGS = {
    -1: (Status.INFEASIBLE, "primal infeasible"),
    -2: (Status.SOLVER_ERROR, "cycling detected"),
    -3: (Status.SOLVER_ERROR, "unbounded"),
    -5: (Status.SOLVER_ERROR, "nonconvex problem"),
    -6: (Status.SOLVER_ERROR, "initial working set overdetermined"),
}
_ITERLIMIT, _TIMELIMIT = -4, -7
#: DAQP's proximal-point settings for the retry: regularisation eps_prox (relative to the
#: normalised Hessian, whose largest diagonal entry is 1) and the outer iterations'
#: stopping tolerance eta_prox
PROXIMAL = {"eps_prox": 1e-6, "eta_prox": 1e-10}


class DaqpBackend:
    """DAQP through ``daqp.Model`` (setup once per shape, then update + solve)."""

    name = "daqp"
    tolerance = 1e-6  # DAQP's default primal_tol (absolute)
    supports_soc = False
    warm_starts = True
    max_iter = 1000
    time_limit = TIME_LIMIT

    def __init__(self) -> None:
        self._models: dict[tuple[int, int, int], daqp.Model] = {}

    def reset(self) -> None:
        self._models.clear()

    def solve(self, qp: QP) -> BackendResult:
        key = (qp.A.shape, qp.n_eq)
        model = self._models.get(key)
        if model is None:
            model, failure = self._setup(qp, {})
            if failure is not None:
                return failure
            self._models[key] = model
        elif qp.fixed_objective:  # no sense: the workspace keeps its active set (warm start)
            model.update(A=qp.A, bupper=qp.u, blower=qp.l)
        else:
            model.update(H=qp.P, f=qp.q, A=qp.A, bupper=qp.u, blower=qp.l)
        result = self._solve(model)
        if result.status is not Status.OPTIMAL:
            del self._models[key]  # a failed workspace is no start for the next instant
        return result

    def solve_again(self, qp: QP) -> BackendResult:
        """``qp`` by DAQP's proximal-point iterations (:data:`PROXIMAL`), cold, in a
        workspace used once (the direct mode's stay as they are)."""
        model, failure = self._setup(qp, PROXIMAL)
        return failure if failure is not None else self._solve(model)

    def _setup(self, qp: QP, settings: dict) -> tuple[daqp.Model, BackendResult | None]:
        """A workspace for ``qp`` with the limits and ``settings``; the failure of a
        setup that fails (e.g. dependent equality rows), else None."""
        sense = np.zeros(qp.A.shape[0], dtype=np.int32)
        sense[:qp.n_eq] = 5  # DAQP's code for an equality row
        model = daqp.Model()
        model.settings = {"iter_limit": self.max_iter, "time_limit": self.time_limit,
                          **settings}
        exitflag, _ = model.setup(qp.P, qp.q, qp.A, qp.u, qp.l, sense)
        return model, (self._failure(exitflag, "setup") if exitflag < 0 else None)

    def _solve(self, model: daqp.Model) -> BackendResult:
        x, _, exitflag, info = model.solve()
        if exitflag >= 1:
            return BackendResult(x, Status.OPTIMAL, "", info["lam"])
        return self._failure(exitflag, "solve")

    def _failure(self, exitflag: int, stage: str) -> BackendResult:
        if exitflag == _ITERLIMIT:
            return past_limit(self, "iterations")
        if exitflag == _TIMELIMIT:
            return past_limit(self, "time")
        status, text = _EXITFLAGS.get(exitflag, (Status.SOLVER_ERROR, "unknown failure"))
        return BackendResult(None, status, f"daqp {stage}: {text} (exitflag {exitflag})")
