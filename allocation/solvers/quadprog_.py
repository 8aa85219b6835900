"""quadprog (Goldfarb-Idnani dual active set) called directly. It has no warm start.
Multipliers: its Lagrangian (>= 0 on C^T x >= b), mapped to the two-sided rows.

Limits: quadprog has no setting for either, and needs none: the dual method terminates
finitely, each step raising the dual objective strictly, so no working set repeats (the
fuzzed problems took at most 23 steps, on 50 rows).

quadprog factors P itself and refuses a P its Cholesky finds not positive definite
(qp-power at still joints: weights down to eps = 1e-8; legs near the singular test):
7 % of the fuzzed feasible qp-power problems (seeds 30000-30149). The retry
(:meth:`QuadprogBackend.solve_again`) adds the equality rows' own penalty
(:func:`~.base.add_equality_penalty`: the same minimiser), which makes P positive
definite wherever the minimiser is unique.
"""

from __future__ import annotations

import numpy as np
import quadprog

from footforce.allocation.result import Status
from footforce.allocation.solvers.base import (QP, BackendResult, add_equality_penalty,
                                               one_sided, two_sided)


class QuadprogBackend:
    """quadprog.solve_qp: min 1/2 x'Gx - a'x s.t. C'x >= b, the first meq equalities."""

    name = "quadprog"
    tolerance = 1e-8
    supports_soc = False
    warm_starts = False
    max_iter = None  # none in quadprog: finite termination (see the module)
    time_limit = None

    def reset(self) -> None:
        """Nothing to forget: quadprog always starts cold."""

    def solve(self, qp: QP) -> BackendResult:
        A_eq, b_eq, G, h = one_sided(qp)
        C = np.vstack([A_eq, -G]).T
        b = np.concatenate([b_eq, -h])
        try:
            x, _, _, _, multipliers, _ = quadprog.solve_qp(qp.P, -qp.q, C, b, qp.n_eq)
        except ValueError as exc:  # quadprog reports failures as ValueError text
            text = str(exc)
            status = Status.INFEASIBLE if "inconsistent" in text else Status.SOLVER_ERROR
            return BackendResult(None, status, f"quadprog: {text}")
        # P x + q - C lambda = 0, C = [A_eq; -G]^T
        return BackendResult(x, Status.OPTIMAL, y=two_sided(
            qp, -multipliers[:qp.n_eq], multipliers[qp.n_eq:]))

    def solve_again(self, qp: QP) -> BackendResult:
        """The retry of a failed or uncertified solve: ``qp`` with the equality rows'
        penalty added (see the module); as :meth:`solve` without equality rows."""
        if not qp.n_eq:
            return self.solve(qp)
        P, q = qp.P.copy(), qp.q.copy()
        add_equality_penalty(P, q, qp)
        return self.solve(QP(P=P, q=q, A=qp.A, l=qp.l, u=qp.u, n_eq=qp.n_eq))
