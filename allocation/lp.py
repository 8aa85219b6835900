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
normal-force bounds are bounds on the fz columns, with others rows N F. A wrench out of
the feet's reach (two feet, collinear feet) is replaced by its reachable part, its
least-squares projection onto C's range (the QPs' with their default wrench weights:
:func:`reachable_wrench`), and the answer is OUT_OF_REACH with its forces, as the QPs'.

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
certificate's tolerance). :meth:`MinAbsPowerAllocator.reset` forgets the basis.
``allocate_batch`` builds and normalises the LPs of each stance group at once (the
instants' parts stacked, then one array operation per part) and solves them in instant order, handing each
to HiGHS as arrays: the allocations ``allocate`` gives one by one, bitwise. Bounded
like the QP backends: at most ``MAX_ITER`` simplex iterations and
:data:`~footforce.allocation.solvers.base.TIME_LIMIT` seconds, past either MAX_ITER
naming the limit.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import highspy
import numpy as np

from footforce.allocation.batch import BatchAllocation, BatchProblem
from footforce.allocation.constraints import (POLYHEDRAL, block_diagonal_index, check_cone,
                                              normal_rows, pyramid_rows, torque_bounds)
from footforce.allocation.problem import (AllocationProblem, dependent_rows, reachable_part,
                                         require_batch, require_problem)
from footforce.allocation.result import REPLAY_HINT, Allocation, Status, worst_axis
from footforce.allocation.solvers.base import TIME_LIMIT, TINY

#: the certificate's tolerance (:func:`certify`): primal and dual feasibility and the
#: duality gap of the normalised LP (relative to the force, power scales)
TOLERANCE = 1e-7
#: HiGHS' primal and dual feasibility tolerances on the normalised LP (below TOLERANCE,
#: so that an answer within HiGHS' own tolerances passes the certificate)
SOLVER_TOLERANCE = 1e-9
#: simplex iteration limit of one instant's LP (its 6n + 2 to 4 times 3n rows take tens)
MAX_ITER = 10000
_M = highspy.HighsModelStatus
_COLWISE, _MINIMISE = int(highspy.MatrixFormat.kColwise), int(highspy.ObjSense.kMinimize)
_INF = highspy.kHighsInf
#: the metric of the wrench's reachable part (:func:`reachable_wrench`): the QPs' default
#: wrench weights
_UNIT_WEIGHTS = np.ones(6)


class LP(NamedTuple):
    """min cost . x s.t. lower <= (A x, x) <= upper: the k rows' sides, then the
    columns' bounds (dense; sides may be infinite); ``unit``: x_problem = unit * x. A
    stack of G LPs of one size has a lead axis (G, ...) on every array
    (:meth:`MinAbsPowerAllocator._programs`); :func:`one_of` takes one of them."""

    A: np.ndarray  # (k, c)
    lower: np.ndarray  # (k + c,)
    upper: np.ndarray  # (k + c,)
    cost: np.ndarray  # (c,)
    unit: np.ndarray  # (c,)


def one_of(lps: LP, g: int) -> LP:
    """LP ``g`` of a stack of LPs (lead axis G)."""
    return LP(lps.A[g], lps.lower[g], lps.upper[g], lps.cost[g], lps.unit[g])


def normalise(lp: LP, m: int) -> LP:
    """``lp`` over x = (F, s) (F its first ``m`` columns) in units where its data are
    about 1: F = f F' and s = p s', the cost divided by p, each row (with its sides)
    divided by its largest entry. A stack of LPs (lead axis G) is normalised LP by LP,
    with the same numbers as one at a time.

    f [N] is the force the rows ask for: the largest distance from F = 0 that the F
    part's row-normalised sides and the F columns' bounds impose (the wrench, fz_min,
    torque bands without 0, free torques over |B|), as
    :func:`~footforce.allocation.solvers.base.reach`; p [W] the power at forces of that
    size, max_j max(|qd_j B_j| f, |qd_j free_j|), read off the rows that hold s (its
    coefficient there is -1). Either is 1 where it is 0.
    """
    k = lp.A.shape[-2]
    magnitude = np.abs(lp.A)
    force_norms, power_norms = magnitude[..., :m].max(axis=-1), magnitude[..., m:].max(axis=-1)
    sides = np.array((lp.lower, lp.upper))
    reached = np.divide(sides[..., :k], force_norms, out=np.zeros(sides[..., :k].shape),
                        where=force_norms > 0.0)  # rows of s alone (qd_j = 0): none
    f = _unit_of_x(np.maximum(_reach(reached), _reach(sides[..., k:k + m])))
    powered = power_norms > 0.0
    rates = np.abs(sides[..., :k])
    rates[(rates == np.inf) | ~powered] = 0.0
    p = _unit_of_x(np.maximum(f * force_norms.max(axis=-1, initial=0.0, where=powered),
                              rates.max(axis=(0, -1))))
    unit = np.concatenate((np.repeat(f[..., None], m, axis=-1),
                           np.repeat(p[..., None], m, axis=-1)), axis=-1)
    inverse = 1.0 / np.maximum(np.maximum(f[..., None] * force_norms,
                                          p[..., None] * power_norms), TINY)
    divisor = np.concatenate((inverse, 1.0 / unit), axis=-1)
    return LP(lp.A * (inverse[..., :, None] * unit[..., None, :]), lp.lower * divisor,
              lp.upper * divisor, lp.cost * unit / p[..., None], unit * lp.unit)


def _reach(sides: np.ndarray) -> np.ndarray:
    """:func:`~footforce.allocation.solvers.base.reach` of sides (2, ..., k), per LP."""
    return np.maximum(np.maximum(sides[0].max(axis=-1), (-sides[1]).max(axis=-1)), 0.0)


def _unit_of_x(s: np.ndarray) -> np.ndarray:
    """:func:`~footforce.allocation.solvers.base.unit_of_x` of each of ``s``."""
    return np.where((0.0 < s) & (s < np.inf), s, 1.0)


def reachable_wrench(problem: AllocationProblem, rows_tested: bool = False
                     ) -> tuple[np.ndarray, float]:
    """(the wrench the LP's equilibrium rows ask for, the part of W left out
    ||W - P W||_inf [N or N m]): P W, W's least-squares projection onto C's range (the
    QPs' with their default wrench weights,
    :func:`~footforce.allocation.problem.reachable_part`), for fewer than three feet or,
    with ``rows_tested``, collinear ones (C's rows dependent: checked only after an
    infeasible LP); else W itself and 0."""
    C, W = problem.equilibrium_matrix(), problem.wrench
    if problem.n_feet < 3 or rows_tested and dependent_rows(C):
        left_out = reachable_part(C, W, _UNIT_WEIGHTS)[1]
        return W - left_out, float(np.abs(left_out).max())
    return W, 0.0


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
        """Solve the instants in order, each warm-started from the previous one: the
        allocations of ``allocate(batch.instant(k))`` for k in order, with the LPs of
        each stance group (and torque-limit pattern) built and normalised at once."""
        start = time.perf_counter()
        require_batch(batch, self.name)
        batch.require_joint_rates()
        cone = self._cone(batch)
        problems = batch.instants()
        lps: list = [None] * len(problems)  # (the instant's LP, the share of build time)
        for n, instants, _ in batch.stance_groups():
            if n == 0:
                continue
            for group in self._torque_patterns(instants, problems):
                targets = [reachable_wrench(problems[k]) for k in group.tolist()]
                stack = normalise(self._programs([problems[k] for k in group], cone,
                                                 [target for target, _ in targets]), 3 * n)
                share = (time.perf_counter() - start) / len(group)
                for g, k in enumerate(group.tolist()):
                    lps[k] = (one_of(stack, g), share, targets[g][1])
                start = time.perf_counter()
        allocations = []
        for problem, built in zip(problems, lps):
            begin = time.perf_counter()
            if built is None:  # no stance feet
                allocations.append(Allocation.zeros(problem, Status.OPTIMAL, self.solver, 0.0))
            else:
                allocations.append(self._allocation(problem, built[0], cone, begin - built[1],
                                                    built[2]))
        return BatchAllocation.from_allocations(batch, allocations)

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """The power-minimal forces of ``problem``: OPTIMAL; OUT_OF_REACH where the wrench
        is out of the feet's reach (two feet, collinear feet), with the power-minimal
        forces that meet its least-squares projection P W exactly
        (:func:`reachable_wrench`); or a failure status and zero forces."""
        start = time.perf_counter()
        require_problem(problem, self.name)
        problem.require_joint_rates()
        cone = self._cone(problem)
        if problem.n_feet == 0:
            return Allocation.zeros(problem, Status.OPTIMAL, self.solver,
                                    time.perf_counter() - start)
        target, gap = reachable_wrench(problem)
        lp = one_of(normalise(self._programs([problem], cone, [target]), 3 * problem.n_feet), 0)
        return self._allocation(problem, lp, cone, start, gap)

    def _cone(self, legs) -> str:
        """The friction model of ``legs`` (a problem or batch): its own, else this
        allocator's; ProblemError for the exact cone where there is friction."""
        cone = legs.cone or self.cone  # the problem's wins
        if legs.mu is not None:  # the exact cone is not linear: refused
            check_cone(cone, POLYHEDRAL)
        return cone

    def _allocation(self, problem: AllocationProblem, lp: LP, cone: str, start: float,
                    gap: float) -> Allocation:
        """``problem``'s allocation from its normalised ``lp``, timed from ``start``;
        ``gap``: the part of the wrench its equilibrium rows leave out
        (:func:`reachable_wrench`).
        An infeasible LP of three or more feet is solved again over P W where C's rows
        are dependent (collinear feet)."""
        x, status, reason = self._solve(lp)
        m = 3 * problem.n_feet
        if status is Status.INFEASIBLE and not gap and problem.n_feet >= 3:
            target, gap = reachable_wrench(problem, rows_tested=True)
            if gap:
                lp = one_of(normalise(self._programs([problem], cone, [target]), m), 0)
                x, status, reason = self._solve(lp)
        if status is not Status.OPTIMAL:
            return Allocation.zeros(problem, status, self.solver, time.perf_counter() - start,
                                    f"{self.name}/{reason}; {REPLAY_HINT}")
        forces = (x[:m] * lp.unit[:m]).reshape(-1, 3)
        reason = ""
        if gap > TOLERANCE * float(np.abs(problem.wrench).max()):
            status = Status.OUT_OF_REACH
            error = problem.equilibrium_matrix() @ forces.ravel() - problem.wrench
            reason = (f"{self.name}/{self.solver}: wrench out of reach of {problem.n_feet} "
                      "stance feet (its reachable part met: the least-squares projection); "
                      f"{worst_axis(error)}")
        return Allocation(problem, forces, status, self.solver, time.perf_counter() - start,
                          reason, cone=cone)

    @staticmethod
    def _torque_patterns(instants: np.ndarray, problems: list) -> list[np.ndarray]:
        """``instants`` (of one stance count) split by which of their joints have a
        finite torque limit (the LP's torque rows), in order; all of them where the
        problems have no torque limits."""
        if problems[instants[0]].torque_limits is None:
            return [instants]
        finite = np.array([np.isfinite(problems[k].torque_limits).ravel() for k in instants])
        _, pattern = np.unique(finite, axis=0, return_inverse=True)
        return [instants[pattern.ravel() == p] for p in np.unique(pattern)]

    @staticmethod
    def _programs(problems: list[AllocationProblem], cone: str, wrenches: list) -> LP:
        """The LPs (lead axis G) over x = (F, s) in the problems' units, of G problems
        with the same number of feet (and the same joints with finite torque limits):
        the two sides of |qd tau| <= s, the equilibrium C F = ``wrenches`` (each
        problem's W, or its reachable part: :func:`reachable_wrench`), the friction
        pyramid ``cone`` (with mu), the normal-force bounds (scalars or per foot; columns
        with the default normals, else rows), the finite torque limits."""
        first = problems[0]
        G, n, m = len(problems), first.n_feet, 3 * first.n_feet

        def stacked(part):
            return np.array([part(problem) for problem in problems])

        qd = stacked(lambda p: p.joint_rates).reshape(G, m)
        free = stacked(lambda p: p.free_torques).reshape(G, m)
        wrench = np.array(wrenches)
        B = np.zeros((G, m, m))
        rows_, cols_ = block_diagonal_index(n)
        B[:, rows_, cols_] = stacked(AllocationProblem.contact_map)
        eye, zeros = np.broadcast_to(np.eye(m), (G, m, m)), np.zeros((G, m, m))
        qB = qd[:, :, None] * B
        rows = [np.concatenate([-qB, -eye], axis=2), np.concatenate([qB, -eye], axis=2),
                np.concatenate([stacked(AllocationProblem.equilibrium_matrix),
                                np.zeros((G, 6, m))], axis=2)]
        upper = [-qd * free, qd * free, wrench]
        lower = [np.full((G, 2 * m), -_INF), wrench]
        if first.mu is not None:
            rows.append(np.concatenate([stacked(lambda p: pyramid_rows(p, cone)),
                                        np.zeros((G, 4 * n, m))], axis=2))
            upper.append(np.zeros((G, 4 * n)))
            lower.append(np.full((G, 4 * n), -_INF))
        # scalars or one per foot, each problem's: (G, n) in one broadcast
        fz_min = np.broadcast_to(np.array([p.fz_min for p in problems]).reshape(G, -1), (G, n))
        fz_max = np.broadcast_to(np.array([p.fz_max for p in problems]).reshape(G, -1), (G, n))
        if first.normals is not None:  # fz_min <= F . n <= fz_max
            rows.append(np.concatenate([stacked(normal_rows), np.zeros((G, n, m))], axis=2))
            upper.append(fz_max)
            lower.append(fz_min)
        if first.torque_limits is not None:  # free - lim <= B F <= free + lim
            low, high = stacked(torque_bounds).transpose(1, 0, 2)
            finite = np.isfinite(high[0])  # the same joints in every problem
            rows.append(np.concatenate([B, zeros], axis=2)[:, finite])
            upper.append(high[:, finite])
            lower.append(low[:, finite])
        col_lower = np.full((G, 2 * m), -_INF)  # F free, s >= 0
        col_upper = np.full((G, 2 * m), _INF)
        col_lower[:, m:] = 0.0
        if first.normals is None:  # HiGHS' infinity is inf
            col_lower[:, 2:m:3], col_upper[:, 2:m:3] = fz_min, fz_max
        return LP(np.concatenate(rows, axis=1), np.concatenate(lower + [col_lower], axis=1),
                  np.concatenate(upper + [col_upper], axis=1),
                  np.broadcast_to(np.repeat([0.0, 1.0], m), (G, 2 * m)), np.ones((G, 2 * m)))

    def _solve(self, lp: LP) -> tuple[np.ndarray | None, Status, str]:
        """HiGHS on ``lp`` (normalised, one LP), its answer certified (:func:`certify`):
        (x, OPTIMAL, "") or (None, the failure, its reason). Warm-started from the last
        optimal basis of an LP of the same size; a warm solve that fails is retried from
        scratch."""
        k, columns = lp.A.shape
        col, row = np.nonzero(lp.A.T)  # column-wise nonzeros, rows ascending in each
        model = (columns, k, len(col), _COLWISE, _MINIMISE, 0.0, lp.cost, lp.lower[k:],
                 lp.upper[k:], lp.lower[:k], lp.upper[:k],
                 np.searchsorted(col, np.arange(columns + 1)).astype(np.int32),
                 row.astype(np.int32), lp.A.T[col, row], np.zeros(columns, np.int32))
        warm = self._basis[1] if self._basis is not None and self._basis[0] == lp.A.shape else None
        x, status, reason = self._run(model, lp, warm)
        if status is not Status.OPTIMAL and warm is not None:  # a basis led HiGHS astray
            x, status, reason = self._run(model, lp, None)
        self._basis = (lp.A.shape, self._highs.getBasis()) if status is Status.OPTIMAL else None
        return x, status, reason

    def _run(self, model: tuple, lp: LP, basis: highspy.HighsBasis | None
             ) -> tuple[np.ndarray | None, Status, str]:
        """One HiGHS solve of ``model`` (``lp`` as HiGHS' passModel takes it: sizes,
        column-wise matrix, all columns continuous) from ``basis`` (None: from scratch),
        certified."""
        highs = self._instance()
        highs.passModel(*model)  # drops the previous basis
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
