"""The convex MPC's warm start: the previous plan shifted by one step.

A controller re-solves its MPC once per step, so the plan of the last solve, moved one
step earlier (its last step repeated), is a near answer for the next horizon: each new
stance cell (k, i) starts from the old plan's force of cell (k + 1, i) (zero where that
foot was in the air). On DAQP, the default backend, the start is DAQP's own
``primal_start``: its first active set is the rows nearly active there. The solve time
hardly moves with it (building the QP and DAQP's setup dominate: ``python
tests/bench_mpc.py`` prints the warm and the cold medians). A warm solve that fails or
is not certified is solved again by the backend's own path
(:func:`~footforce.allocation.solvers.base.solve_certified`, which retries cold), so a
warm answer is a fresh one to the certificate's tolerance. The other backends start as
the allocators' do (their own previous iterate, or cold).
"""

from __future__ import annotations

import numpy as np

from footforce.allocation.result import Status
from footforce.allocation.solvers import QP, Backend, BackendResult, solve_certified
from footforce.allocation.solvers.base import certify


class WarmStart:
    """Solves a controller's horizon QPs with ``backend``, each from the last plan kept
    (:meth:`keep`) shifted by one step."""

    def __init__(self, backend: Backend) -> None:
        self.backend = backend
        self._plan: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the plan and the backend's state."""
        self.backend.reset()
        self._plan = None

    def keep(self, plan: np.ndarray) -> None:
        """Keep a copy of ``plan`` (N, L, 3) [N], an OPTIMAL solve's forces (or a
        fallback's), for the next solve."""
        self._plan = plan.copy()

    def shifted(self, stance: np.ndarray) -> np.ndarray | None:
        """The kept plan one step on (N, L, 3) [N] -- its last step repeated, zero on the
        cells of ``stance`` (N, L) in the air -- or None without a plan of that shape."""
        if self._plan is None or self._plan.shape[:2] != stance.shape:
            return None
        plan = np.concatenate((self._plan[1:], self._plan[-1:]))
        plan[~stance] = 0.0
        return plan

    def solve(self, qp: QP, cells: np.ndarray, stance: np.ndarray) -> BackendResult:
        """Solve ``qp`` (normalised; x = the forces of ``cells`` (M, 2) of ``stance``
        (N, L)), certified, x in the problem's units."""
        shifted = self.shifted(stance)
        if shifted is not None and self.backend.name == "daqp":
            start = shifted[cells[:, 0], cells[:, 1]].ravel() / qp.x_scale
            result = certify(qp, _daqp_from(self.backend, qp, start), self.backend.tolerance)
            if result.status is Status.OPTIMAL:
                return BackendResult(result.x * qp.x_scale, result.status, "", result.y)
        return solve_certified(self.backend, qp)


def _daqp_from(backend, qp: QP, start: np.ndarray) -> BackendResult:
    """``qp`` (inequality rows only) solved by DAQP from the primal start ``start``, in a
    workspace of its own with ``backend``'s (a DaqpBackend's) limits and exit statuses."""
    import daqp  # the backend's own module has imported it

    model = daqp.Model()
    model.settings = {"iter_limit": backend.max_iter, "time_limit": backend.time_limit}
    sense = np.zeros(len(qp.A), dtype=np.int32)
    exitflag, _ = model.setup(qp.P, qp.q, qp.A, qp.u, qp.l, sense, primal_start=start)
    if exitflag < 0:
        return backend._failure(exitflag, "setup")
    return backend._solve(model)
