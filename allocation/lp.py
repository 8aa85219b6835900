"""``min-abs-power``: the exact minimum of the paper's power metric, as a linear program.

    minimise    sum_j s_j                                   [W]
    subject to  s_j >= +qd_j tau_j,  s_j >= -qd_j tau_j,     tau = free - B F (eq. 10)
                C F = W,  fz_min,i <= F_i . n_i <= fz_max,i,
                |F_i . t1_i|, |F_i . t2_i| <= mu_e,i F_i . n_i   (if mu; the pyramids),
                -lim <= tau <= lim           (if torque limits)

over x = (F, s), solved by HiGHS' dual simplex through ``highspy``. At the optimum
s_j = |tau_j qd_j|, so the objective is the instant's power with the full joint torque;
it lower-bounds every other allocator's power under the same constraints. The minimiser
is typically not unique (an LP vertex is returned). With the default normals (+z) the
normal-force bounds are bounds on the fz columns, with others rows N F.

OPTIMAL means optimal, whatever the units: HiGHS solves the LP normalised
(:func:`normalise`: F in units of the problem's force scale, s and the objective in units
of its power scale, every row divided by its largest entry), so its absolute tolerances
(:data:`SOLVER_TOLERANCE`) are relative to the problem's own scale -- a 1e-8 N wrench or
joints at 1e-6 rad/s are solved as well as a 100 N wrench at 1 rad/s. Its answer is then
certified with its duals (:func:`certify`: primal feasibility, dual feasibility and the
duality gap, each to :data:`TOLERANCE` in the normalised units) before it is called
OPTIMAL; a violated row is SOLVER_ERROR, a failed optimality check INACCURATE, each with
its reason. OPTIMAL forces are thus admissible to 1e-7 of the force scale and their power
within 1e-7 of the power scale (|B| |F| |qd|) of the minimum.

Warm-started like the QP allocators: an allocator keeps one HiGHS instance and the
optimal basis of its last certified answer, and starts the next LP of the same size from
that basis (a trajectory's next instant is a few simplex pivots away: about 25 us of
HiGHS against 200 us from scratch). A warm solve that fails or is not certified is
retried once from scratch, so a warm start only saves time; where the minimiser is not
unique the vertex found may depend on the instants before (the power does not, to the
certificate's tolerance). :meth:`MinAbsPowerAllocator.reset` forgets the basis. Bounded
like the QP backends: at most ``MAX_ITER`` simplex iterations and
:data:`~footforce.allocation.solvers.base.TIME_LIMIT` seconds, past either MAX_ITER
naming the limit.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import highspy
import numpy as np

from footforce.allocation.batch import BatchAllocation, BatchProblem, allocate_sequentially
from footforce.allocation.constraints import (POLYHEDRAL, block_diagonal_index, check_cone,
                                              normal_rows, pyramid_rows, torque_bounds)
from footforce.allocation.problem import AllocationProblem, require_problem
from footforce.allocation.result import REPLAY_HINT, Allocation, Status
from footforce.allocation.solvers.base import TIME_LIMIT, reach, unit_of_x

#: the certificate's tolerance (:func:`certify`): primal and dual feasibility and the
#: duality gap of the normalised LP (relative to the force, power scales)
TOLERANCE = 1e-7
#: HiGHS' primal and dual feasibility tolerances on the normalised LP (below TOLERANCE,
#: so that an answer within HiGHS' own tolerances passes the certificate)
SOLVER_TOLERANCE = 1e-9
#: simplex iteration limit of one instant's LP (its 6n + 2 to 4 times 3n rows take tens)
MAX_ITER = 10000
_M = highspy.HighsModelStatus
_INF = highspy.kHighsInf
#: a row's largest entry below this counts as this (an all-zero row keeps its sides)
_TINY = 1e-300


class LP(NamedTuple):
    """min cost . x s.t. lower <= (A x, x) <= upper: the k rows' sides, then the
    columns' bounds (dense; sides may be infinite); ``unit``: x_problem = unit * x."""

    A: np.ndarray  # (k, c)
    lower: np.ndarray  # (k + c,)
    upper: np.ndarray  # (k + c,)
    cost: np.ndarray  # (c,)
    unit: np.ndarray  # (c,)


def normalise(lp: LP, m: int) -> LP:
    """``lp`` over x = (F, s) (F its first ``m`` columns) in units where its data are
    about 1: F = f F' and s = p s', the cost divided by p, each row (with its sides)
    divided by its largest entry.

    f [N] is the force the rows ask for: the largest distance from F = 0 that the F
    part's row-normalised sides and the F columns' bounds impose (the wrench, fz_min,
    torque bands without 0, free torques over |B|), as
    :func:`~footforce.allocation.solvers.base.reach`; p [W] the power at forces of that
    size, max_j max(|qd_j B_j| f, |qd_j free_j|), read off the rows that hold s (its
    coefficient there is -1). Either is 1 where it is 0.
    """
    k = len(lp.A)
    magnitude = np.abs(lp.A)
    force_norms, power_norms = magnitude[:, :m].max(axis=1), magnitude[:, m:].max(axis=1)
    sides = np.array((lp.lower, lp.upper))
    reached = np.divide(sides[:, :k], force_norms, out=np.zeros((2, k)),
                        where=force_norms > 0.0)  # rows of s alone (qd_j = 0): none
    f = unit_of_x(max(reach(reached), reach(sides[:, k:k + m])))
    powered = power_norms > 0.0
    rates = np.abs(sides[:, :k][:, powered])
    rates[rates == np.inf] = 0.0
    p = unit_of_x(max(f * force_norms.max(initial=0.0, where=powered),
                      rates.max(initial=0.0)))
    unit = np.repeat([f, p], m)
    inverse = 1.0 / np.maximum(np.maximum(f * force_norms, p * power_norms), _TINY)
    divisor = np.concatenate((inverse, 1.0 / unit))
    return LP(lp.A * np.outer(inverse, unit), lp.lower * divisor, lp.upper * divisor,
              lp.cost * unit / p, unit * lp.unit)


def certify(lp: LP, x: np.ndarray, duals: np.ndarray) -> tuple[Status, str]:
    """(OPTIMAL, "") if x is optimal for ``lp`` (normalised: :func:`normalise`) with
    HiGHS' ``duals`` (rows' y, then columns' z) as the certificate, else the failure and
    its reason.

    Checked, each to :data:`TOLERANCE`: primal feasibility (the worst violation of a
    row or a column bound; past it SOLVER_ERROR), dual feasibility (the reduced costs'
    residual ``cost - A^T y - z`` and every multiplier on an infinite side: a dual > 0
    names its lower side, < 0 its upper one) and the duality gap |cost . x - (y, z) .
    (the sides they name)| relative to max(1, |cost . x|); past either, INACCURATE.
    """
    k = len(lp.A)
    activity = np.concatenate((lp.A @ x, x))
    primal = max((lp.lower - activity).max(), (activity - lp.upper).max())
    if not primal <= TOLERANCE:  # also catches NaN
        return Status.SOLVER_ERROR, (
            f"highs reported optimal, but its answer violates a constraint by {primal:.3e} "
            f"(tolerance {TOLERANCE:.0e}, relative to the LP's scale)")
    side = np.where(duals > 0.0, lp.lower, lp.upper)
    infinite = np.abs(side) == np.inf
    side[infinite] = 0.0
    residual = lp.cost - duals[:k] @ lp.A - duals[k:]
    dual = max(np.abs(residual).max(), np.abs(duals).max(initial=0.0, where=infinite))
    value = lp.cost @ x
    gap = abs(value - duals @ side) / max(1.0, abs(value))
    if not (dual <= TOLERANCE and gap <= TOLERANCE):
        return Status.INACCURATE, (
            f"highs reported optimal, but its answer fails the optimality check: dual "
            f"infeasibility {dual:.1e}, duality gap {gap:.1e} (tolerance {TOLERANCE:.0e}, "
            f"relative to the LP's scale)")
    return Status.OPTIMAL, ""


class MinAbsPowerAllocator:
    """Exact per-instant minimum of sum_j |tau_j qd_j| (needs jacobians, joint rates).

    Options: see ``OPTION_DOCS``. Not thread-safe (one HiGHS instance and its last
    basis per allocator).
    """

    name = "min-abs-power"
    solver = "highs"
    #: option -> (unit, description), for :func:`footforce.allocation.allocator_options`
    OPTION_DOCS = {
        "cone": ("", "friction model when the problem has mu and no cone of its own: "
                 "'pyramid' (|fx|, |fy| <= mu fz) or 'inner-pyramid' (mu / sqrt 2); the "
                 "exact cone is not linear"),
    }

    def __init__(self, *, cone: str = "pyramid") -> None:
        self.cone = check_cone(cone, POLYHEDRAL)
        self._highs: highspy.Highs | None = None
        #: ((rows, columns) of the LP, its optimal basis) of the last certified answer
        self._basis: tuple[tuple[int, int], highspy.HighsBasis] | None = None

    def __repr__(self) -> str:
        return f"MinAbsPowerAllocator(cone={self.cone!r})"

    def reset(self) -> None:
        """Forget the warm start (the last optimal basis)."""
        self._basis = None

    def allocate_batch(self, batch: BatchProblem) -> BatchAllocation:
        """Solve the instants in order, each warm-started from the previous one."""
        return allocate_sequentially(self, batch)

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """The power-minimal forces of ``problem`` (or a failure status, zero forces)."""
        start = time.perf_counter()
        require_problem(problem, self.name)
        n, m = problem.n_feet, 3 * problem.n_feet
        qd = problem.require_joint_rates().ravel()
        cone = problem.cone or self.cone  # the problem's wins
        if problem.mu is not None:  # the exact cone is not linear: refused
            check_cone(cone, POLYHEDRAL)
        if n == 0:
            return Allocation.zeros(problem, Status.OPTIMAL, self.solver,
                                    time.perf_counter() - start)
        lp = normalise(self._program(problem, qd, cone), m)
        x, status, reason = self._solve(lp)
        if status is not Status.OPTIMAL:
            return Allocation.zeros(problem, status, self.solver, time.perf_counter() - start,
                                    f"{self.name}/{reason}; {REPLAY_HINT}")
        return Allocation(problem, (x[:m] * lp.unit[:m]).reshape(n, 3), status, self.solver,
                          time.perf_counter() - start, cone=cone)

    @staticmethod
    def _program(problem: AllocationProblem, qd: np.ndarray, cone: str) -> LP:
        """The LP over x = (F, s) in the problem's units: the two sides of |qd tau| <= s,
        the equilibrium, the friction pyramid ``cone`` (with mu), the normal-force bounds
        (scalars or per foot; columns with the default normals, else rows), the finite
        torque limits."""
        n, m = problem.n_feet, 3 * problem.n_feet
        B = np.zeros((m, m))
        B[block_diagonal_index(n)] = problem.contact_map()
        free = problem.free_torques.ravel()
        eye, zeros = np.eye(m), np.zeros((m, m))
        qB = qd[:, None] * B
        rows = [np.hstack([-qB, -eye]), np.hstack([qB, -eye]),
                np.hstack([problem.equilibrium_matrix(), np.zeros((6, m))])]
        upper = [-qd * free, qd * free, problem.wrench]
        lower = [np.full(2 * m, -_INF), problem.wrench]
        if problem.mu is not None:
            rows.append(np.hstack([pyramid_rows(problem, cone), np.zeros((4 * n, m))]))
            upper.append(np.zeros(4 * n))
            lower.append(np.full(4 * n, -_INF))
        if problem.normals is not None:  # fz_min <= F . n <= fz_max
            rows.append(np.hstack([normal_rows(problem), np.zeros((n, m))]))
            upper.append(np.full(n, problem.fz_max))
            lower.append(np.full(n, problem.fz_min))
        if problem.torque_limits is not None:  # free - lim <= B F <= free + lim
            low, high = torque_bounds(problem)
            finite = np.isfinite(high)
            rows.append(np.hstack([B, zeros])[finite])
            upper.append(high[finite])
            lower.append(low[finite])
        col_lower, col_upper = np.full((2, 2 * m), [[-_INF], [_INF]])  # F free, s >= 0
        col_lower[m:] = 0.0
        if problem.normals is None:  # HiGHS' infinity is inf
            col_lower[2:m:3], col_upper[2:m:3] = problem.fz_min, problem.fz_max
        return LP(np.vstack(rows), np.concatenate(lower + [col_lower]),
                  np.concatenate(upper + [col_upper]), np.repeat([0.0, 1.0], m),
                  np.ones(2 * m))

    def _solve(self, lp: LP) -> tuple[np.ndarray | None, Status, str]:
        """HiGHS on ``lp`` (normalised), its answer certified (:func:`certify`):
        (x, OPTIMAL, "") or (None, the failure, its reason). Warm-started from the last
        optimal basis of an LP of the same size; a warm solve that fails is retried from
        scratch."""
        k, columns = lp.A.shape
        col, row = np.nonzero(lp.A.T)  # column-wise nonzeros, rows ascending in each
        model = highspy.HighsLp()
        model.num_col_, model.num_row_ = columns, k
        model.col_cost_ = lp.cost
        model.row_lower_, model.col_lower_ = lp.lower[:k], lp.lower[k:]
        model.row_upper_, model.col_upper_ = lp.upper[:k], lp.upper[k:]
        matrix = model.a_matrix_
        matrix.format_ = highspy.MatrixFormat.kColwise
        matrix.num_col_, matrix.num_row_ = columns, k
        matrix.start_ = np.searchsorted(col, np.arange(columns + 1))
        matrix.index_, matrix.value_ = row, lp.A.T[col, row]
        warm = self._basis[1] if self._basis is not None and self._basis[0] == lp.A.shape else None
        x, status, reason = self._run(model, lp, warm)
        if status is not Status.OPTIMAL and warm is not None:  # a basis led HiGHS astray
            x, status, reason = self._run(model, lp, None)
        self._basis = (lp.A.shape, self._highs.getBasis()) if status is Status.OPTIMAL else None
        return x, status, reason

    def _run(self, model: highspy.HighsLp, lp: LP, basis: highspy.HighsBasis | None
             ) -> tuple[np.ndarray | None, Status, str]:
        """One HiGHS solve of ``model`` (``lp`` as HiGHS holds it) from ``basis`` (None:
        from scratch), certified."""
        highs = self._instance()
        highs.passModel(model)  # drops the previous basis
        if basis is not None:
            highs.setBasis(basis)
        # HiGHS' clock runs on over an instance's solves: the limit is from now
        highs.setOptionValue("time_limit", highs.getRunTime() + TIME_LIMIT)
        highs.run()
        status = highs.getModelStatus()
        if status == _M.kOptimal:
            solution = highs.getSolution()
            if not solution.dual_valid:
                return None, Status.INACCURATE, "highs reported optimal without duals"
            x = np.array(solution.col_value)
            verdict, reason = certify(lp, x, np.concatenate((solution.row_dual,
                                                             solution.col_dual)))
            return (x if verdict is Status.OPTIMAL else None), verdict, reason
        if status == _M.kIterationLimit:
            return None, Status.MAX_ITER, (f"highs: stopped at its iteration limit "
                                           f"({MAX_ITER} iterations)")
        if status == _M.kTimeLimit:
            return None, Status.MAX_ITER, f"highs: stopped at its time limit ({TIME_LIMIT:g} s)"
        return None, (Status.INFEASIBLE if status == _M.kInfeasible else Status.SOLVER_ERROR), \
            f"highs: {highs.modelStatusToString(status)}"

    def _instance(self) -> highspy.Highs:
        """This allocator's HiGHS, quiet, dual simplex, at most ``MAX_ITER`` iterations,
        feasibility tolerances :data:`SOLVER_TOLERANCE` (made on first use)."""
        if self._highs is None:
            highs = highspy.Highs()
            for option, value in (("output_flag", False), ("simplex_strategy", 1),
                                  ("simplex_iteration_limit", MAX_ITER),
                                  ("primal_feasibility_tolerance", SOLVER_TOLERANCE),
                                  ("dual_feasibility_tolerance", SOLVER_TOLERANCE)):
                highs.setOptionValue(option, value)
            self._highs = highs
        return self._highs
