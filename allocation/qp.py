"""QP allocators: the paper's objectives subject to the problem's constraints.

``qp-force``, ``qp-torque``, ``qp-power``, ``qp-joule`` minimise ||F||^2, ||tau_c||^2,
sum (qd^2 + eps) tau_c^2 and the motors' Joule loss (the objects of
:mod:`footforce.allocation.objectives`) under the problem's contact model (per-foot mu
and normals; its ``cone``, or the allocator's ``cone=`` option where the problem has
none), normal-force bounds and torque limits, with the equilibrium C F = W as an
equality ("hard") or as a weighted tracking term ("soft"), each foot's terms times the
problem's ``foot_weights``, plus the options' regularisation alpha/2 ||F||^2 and
smoothing beta/2 ||F - F_prev||^2 (docs/allocation.md, "Soft allocation"). The backend's answer is
checked against the QP's own rows before it is called OPTIMAL -- fz bounds, the friction
model and torque limits, at the backend's tolerance -- so OPTIMAL forces are admissible
(the grade of :mod:`footforce.allocation.admissible`, without paying for it twice); an
answer that fails is SOLVER_ERROR; one that is feasible but not certified optimal
(stationarity, complementarity: :func:`~footforce.allocation.solvers.base.certify`) is
INACCURATE. A certified answer is OPTIMAL -- with a soft equilibrium too, whatever its
residual (the trade-off asked for; ``Allocation.wrench_error``) -- unless the wrench is
out of the feet's reach (two feet, collinear feet): then it is OUT_OF_REACH with its
forces (hard: the reachable part met exactly; soft: the soft optimum), the reason
naming the worst axis.
A failure is a status with a reason and zero forces, or -- with ``fallback`` -- the
fallback's forces under a FALLBACK_* status (never ``ok``).
"""

from __future__ import annotations

from time import perf_counter

import numpy as np

from footforce.allocation.batch import BatchAllocation, BatchProblem, allocate_sequentially
from footforce.allocation.arrays import as_array, as_scalar
from footforce.allocation.closed_form import ClosedFormAllocator
from footforce.allocation.constraints import POLYHEDRAL, check_cone, cone_matrices
from footforce.allocation.objectives import Objective, check_eps, named_objective
from footforce.allocation.problem import (AllocationProblem, dependent_rows, reachable_part,
                                         require_problem)
from footforce.allocation.qp_form import QPForm
from footforce.allocation.result import REPLAY_HINT, Allocation, Status, worst_axis
from footforce.allocation.solvers import (QP, exact_cone_solver, make_backend, one_sided,
                                         solve_certified)
from footforce.allocation.solvers.base import normalised_cones
from footforce.allocation.solvers.refine import ConeRefinement
from footforce.errors import NoSolution, ProblemError

FALLBACKS = ("raise", "soft", "previous", "closed-form", None)
EQUILIBRIA = ("hard", "soft")


def check_choice(name: str, value, choices: tuple) -> None:
    """ProblemError naming the option unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ProblemError(f"{name} must be one of {choices}, got {value!r}")


class QPAllocator:
    """A constrained allocator for ``objective``: an
    :class:`~footforce.allocation.objectives.Objective`, or its name "force", "torque",
    "power" (``eps``: the power weights' floor) or "joule".

    Options (keyword-only, defaults in the signature): see ``OPTION_DOCS``. OPTIMAL
    means the QP asked for solved and certified: with ``equilibrium="hard"`` C F = W met,
    with ``"soft"`` the soft objective's optimum, whatever its residual
    (``Allocation.wrench_error``). A wrench out of the feet's reach (two feet, collinear
    feet) is OUT_OF_REACH in both modes, with forces meeting its reachable part exactly
    (hard: its projection in the metric diag(wrench_weights)) or the soft optimum.

    The friction model is the problem's ``cone`` where it has one (it wins over the
    ``cone=`` option, which is the default for problems without one). The exact cone is
    a second-order cone on a backend with cones (clarabel, qoco) and, on the others, the
    pyramid refined by the cone's tangent planes until the answer is inside the cone
    (:mod:`~footforce.allocation.solvers.refine`). :meth:`build_qp` returns the QP
    itself, for a replay with any qpsolvers backend.

    State: an instance warm-starts each solve from the previous one (the backend's
    active set / iterate) and remembers its last OPTIMAL allocation for
    ``fallback="previous"``; ``reset()`` forgets both. Not thread-safe.
    """

    #: option -> (unit, description), for :func:`footforce.allocation.allocator_options`
    OPTION_DOCS = {
        "solver": ("", "QP backend (footforce.allocation.available_solvers()); None: daqp, "
                   "or for cone='cone' qoco (clarabel where qoco is not installed)"),
        "cone": ("", "friction model of the problems whose own cone is None (a problem's "
                 "cone wins): 'pyramid' (|fx|, |fy| <= mu fz), 'inner-pyramid' (mu / "
                 "sqrt 2) or 'cone' (exact ||(fx, fy)|| <= mu fz: an SOCP on clarabel and "
                 "qoco, tangent planes added to the pyramid on the other backends)"),
        "equilibrium": ("", "'hard' (C F = W as equalities; out of reach, its projection "
                        "in the metric diag(wrench_weights)) or 'soft' (w/2 (C F - W)^T "
                        "diag(S) (C F - W) added to the objective)"),
        "eps": ("rad^2/s^2", "floor of the power weights qd^2 + eps, > 0 (read by qp-power "
                "only)"),
        "wrench_weight": ("1", "w of the soft wrench term over the objective's mean Hessian "
                          "diagonal, > 0 (equilibrium='soft' and fallback='soft')"),
        "wrench_weights": ("1 (forces), 1/m^2 (moments)", "S, the wrench's per-axis weights (Fx, Fy, "
                           "Fz, Mx, My, Mz), 6 numbers > 0 (a spec: separated by '/'): the "
                           "soft term's metric, and the hard equilibrium's where the wrench "
                           "is out of reach"),
        "force_weight": ("1", "alpha/2 ||F||^2 added, alpha = force_weight x the objective's "
                         "mean Hessian diagonal, >= 0 (hard and soft)"),
        "smoothing": ("1", "beta/2 ||F - F_prev||^2 added, beta = smoothing x the "
                      "objective's mean Hessian diagonal, >= 0, F_prev the problem's "
                      "previous_forces (none: no term; hard and soft)"),
        "fallback": ("", "what a failed solve returns: None (zero forces, the failure "
                     "status), 'raise' (NoSolution), 'soft' (the soft-equilibrium QP, "
                     "constraints kept), 'previous' (the last OPTIMAL forces over as many "
                     "feet), 'closed-form' (the objective's closed form, constraints "
                     "ignored)"),
    }

    def __init__(self, objective: str | Objective, *, solver: str | None = None,
                 cone: str = "pyramid", equilibrium: str = "hard", eps: float = 1e-8,
                 wrench_weight: float = 1e6,
                 wrench_weights: tuple | str = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0),
                 force_weight: float = 0.0, smoothing: float = 0.0,
                 fallback: str | None = None) -> None:
        check_cone(cone)
        check_choice("equilibrium", equilibrium, EQUILIBRIA)
        check_choice("fallback", fallback, FALLBACKS)
        wrench_weight = as_scalar("wrench_weight", wrench_weight, above=0.0)
        weights = check_wrench_weights(wrench_weights)
        self.wrench_weights = tuple(weights.tolist())
        self._root_weights = np.sqrt(weights)
        self.force_weight = as_scalar("force_weight", force_weight, at_least=0.0)
        self.smoothing = as_scalar("smoothing", smoothing, at_least=0.0)
        self.eps = check_eps(eps)
        if not isinstance(objective, Objective):
            objective = named_objective(objective, eps=self.eps)
        self.objective, self.cone, self.fallback = objective, cone, fallback
        self.equilibrium, self.wrench_weight = equilibrium, wrench_weight
        self.name = f"qp-{objective.name}"
        solver = (exact_cone_solver() if cone == "cone" else "daqp") if solver is None else solver
        self._backend = make_backend(solver)
        self._refinement = (None if self._backend.supports_soc
                            else ConeRefinement(self._backend))
        self.solver = self._backend.name
        self._tolerance = self._backend.tolerance
        terms = (wrench_weight, weights, self.force_weight, self.smoothing)
        self._form = QPForm(objective, cone, equilibrium == "soft", *terms)
        self._soft_form = self._form if equilibrium == "soft" else QPForm(
            objective, cone, True, *terms)
        self._closed_form = ClosedFormAllocator(objective)
        self._previous: Allocation | None = None

    def __repr__(self) -> str:
        return (f"QPAllocator({self.objective!r}, solver={self.solver!r}, "
                f"cone={self.cone!r}, fallback={self.fallback!r})")

    def reset(self) -> None:
        """Forget the warm start and the last good allocation."""
        self._backend.reset()
        self._previous = None

    def allocate_batch(self, batch: BatchProblem) -> BatchAllocation:
        """Solve the instants in order, each warm-started from the previous one: the
        allocations :meth:`allocate` gives instant by instant, with ``smoothing`` the
        term towards the previous instant's forces (on its stance legs; zero on a leg
        that was in swing, none at instant 0: :func:`~.batch.allocate_sequentially`)."""
        return allocate_sequentially(self, batch, chain_previous=self.smoothing > 0)

    def friction_model(self, problem: AllocationProblem) -> str:
        """The friction model ``problem`` is solved under: its ``cone``, else this
        allocator's."""
        return problem.cone or self.cone

    def build_qp(self, problem: AllocationProblem) -> qpsolvers.Problem:
        """The QP :meth:`allocate` hands its backend for ``problem``, as a
        ``qpsolvers.Problem`` (minimise 1/2 x^T P x + q^T x s.t. G x <= h, A x = b over x =
        F [N]) holding copies, for a polyhedral friction model ("pyramid",
        "inner-pyramid"; or a problem without mu). The hard equilibrium is ``A x = b``:
        C F = W, or for fewer than three feet its independent combinations in the metric
        diag(wrench_weights) (:class:`~footforce.allocation.qp_form.QPForm`); the soft one
        has no ``A``.
        ``qpsolvers.solve_problem(qp, solver)`` then solves it with any qpsolvers backend.

        Raises :class:`ProblemError` for the exact cone (a second-order cone program is
        not a qpsolvers.Problem), no stance feet, or what :meth:`allocate` refuses.
        """
        import qpsolvers  # here only: importing it takes a third of a second

        require_problem(problem, self.name, foot_weights=True)
        self.objective.check(problem, self.name)
        cone = self.friction_model(problem)
        if problem.mu is not None and cone not in POLYHEDRAL:
            raise ProblemError(f"build_qp covers the polyhedral friction models {POLYHEDRAL}; "
                               f"cone={cone!r} is a second-order cone program")
        if problem.n_feet == 0:
            raise ProblemError("a problem without stance feet has no QP (its forces are none)")
        qp = self._form.unscaled(problem)
        A, b, G, h = one_sided(qp)
        return qpsolvers.Problem(qp.P, qp.q, G, h, A if qp.n_eq else None,
                                 b if qp.n_eq else None)  # new arrays (unscaled)

    def allocate(self, problem: AllocationProblem) -> Allocation:
        """Forces for ``problem``; see the class docstring for statuses and fallbacks."""
        start = perf_counter()
        require_problem(problem, self.name, foot_weights=True)
        self.objective.check(problem, self.name)
        cone = self.friction_model(problem)
        if problem.n_feet == 0:
            return Allocation.zeros(problem, Status.OPTIMAL, self.solver,
                                    perf_counter() - start, cone=cone)
        refined = self._refines(problem, cone)
        qp, x, status, reason = self._solve(self._form, problem, refined)
        if status is not Status.OPTIMAL and qp.n_eq == 6 and dependent_rows(
                problem.equilibrium_matrix()):
            # dependent rows of C (collinear feet) stall active-set solvers: retry over
            # the independent ones
            qp, x, status, reason = self._solve(self._form, problem, refined,
                                                independent_rows=True)
        if status is Status.OPTIMAL:
            shortfall = self._shortfall(problem, qp, x)
            if shortfall:
                return self._allocation(problem, x, Status.OUT_OF_REACH,
                                        f"{self.name}/{self.solver}: {shortfall}", start, cone)
            allocation = self._allocation(problem, x, status, "", start, cone)
            self._previous = allocation
            return allocation
        return self._fail(problem, status, f"{self.name}/{self.solver}: {reason}", start, cone)

    def _shortfall(self, problem: AllocationProblem, qp: QP, x: np.ndarray) -> str:
        """Why the certified answer ``x`` of ``qp`` is OUT_OF_REACH ("" if it is not): a
        part of the wrench outside the feet's reach beyond the tolerance x ||W||_inf --
        hard, the part the independent rows leave out (``qp.wrench_gap``); soft, the same
        part, looked for only where the residual is beyond the tolerance x
        ``problem.scale`` and C's rows are dependent (fewer than three or collinear
        feet). The reason names the worst axis of C F - W."""
        if self._form.soft:
            C = problem.equilibrium_matrix()
            error = C @ x - problem.wrench
            if not np.abs(error).max() > self._tolerance * problem.scale or not dependent_rows(C):
                return ""
            gap = np.abs(reachable_part(C, problem.wrench, self._root_weights)[1]).max()
            what = "the soft equilibrium's optimum returned"
        else:  # wrench_gap is 0.0 for three or more feet (the hot path: no numpy here)
            if not qp.wrench_gap:
                return ""
            gap, what = qp.wrench_gap, ("its reachable part met: the projection in the "
                                        "metric diag(wrench_weights)")
            error = None
        if not gap > self._tolerance * float(np.abs(problem.wrench).max()):
            return ""
        if error is None:
            error = problem.equilibrium_matrix() @ x - problem.wrench
        return (f"wrench out of reach of {problem.n_feet} stance feet ({what}); "
                f"{worst_axis(error)}")

    def _refines(self, problem: AllocationProblem, cone: str) -> bool:
        """True if ``problem``'s exact cone is held by tangent planes (no cones in the
        backend)."""
        return self._refinement is not None and cone == "cone" and problem.mu is not None

    def _solve(self, form: QPForm, problem: AllocationProblem, refined: bool,
               independent_rows: bool = False
               ) -> tuple[QP, np.ndarray | None, Status, str]:
        """Build ``form``'s QP of ``problem`` and solve it, the answer certified optimal
        (:func:`~.solvers.solve_certified`); ``refined``: the exact cone by tangent
        planes on the pyramid (:class:`~.solvers.refine.ConeRefinement`). A soft QP is
        solved from a cold start, as by a fresh allocator: its objective is nearly flat
        but along the wrench (w = 1e6 times it), and a reused DAQP workspace's active set
        led to forces 2-20 % from a fresh one's, both within the certificate's tolerance."""
        if form.soft:
            self._backend.reset()
        qp = form.build(problem, independent_rows, "pyramid" if refined else None)
        if refined:
            cones = normalised_cones(cone_matrices(problem))
            x, status, reason = self._refinement.solve(qp, cones)[:3]
        else:
            x, status, reason = solve_certified(self._backend, qp)[:3]
        return qp, (x if status is Status.OPTIMAL else None), status, reason

    def _allocation(self, problem, x, status, reason, start, cone, fallback_from=None):
        return Allocation(problem, x.reshape(-1, 3), status, self.solver,
                          perf_counter() - start, reason, fallback_from, cone)

    def _fail(self, problem: AllocationProblem, status: Status, reason: str,
              start: float, cone: str) -> Allocation:
        """The failed allocation (zero forces), or the fallback's; either reason ends
        with how to save the problem for a replay."""
        n = problem.n_feet
        replay = f"; {REPLAY_HINT}"
        if self.fallback == "soft":
            _, x, soft_status, soft_reason = self._solve(
                self._soft_form, problem, self._refines(problem, cone))
            if soft_status is Status.OPTIMAL:
                return self._allocation(
                    problem, x, Status.FALLBACK_SOFT, f"{reason}; soft equilibrium used, "
                    f"residual {problem.wrench_residual(x):.3e}{replay}", start, cone, status)
            reason += f"; soft fallback failed too: {soft_reason}"
        elif self.fallback == "previous":
            if self._previous is not None and self._previous.problem.n_feet == n:
                return self._allocation(problem, self._previous.forces.ravel(),
                                        Status.FALLBACK_PREVIOUS,
                                        f"{reason}; previous forces used{replay}", start,
                                        cone, status)
            reason += f"; no previous allocation over {n} feet to fall back on"
        elif self.fallback == "closed-form":
            closed = self._closed_form.allocate(problem)
            return self._allocation(
                problem, closed.forces.ravel(), Status.FALLBACK_CLOSED_FORM,
                f"{reason}; {self._closed_form.name} forces used "
                "(constraints ignored)" + (f"; {closed.reason}" if closed.reason else "")
                + replay, start, cone, status)
        reason += replay
        failed = Allocation.zeros(problem, status, self.solver, perf_counter() - start,
                                  reason, cone)
        if self.fallback == "raise":
            raise NoSolution(reason, allocation=failed)
        return failed


def check_wrench_weights(value) -> np.ndarray:
    """The wrench weights S: 6 numbers > 0 (Fx, Fy, Fz, Mx, My, Mz) as a read-only array,
    from a sequence or a spec's text "1/1/1/10/10/10"; ProblemError naming the value."""
    if isinstance(value, str):
        try:
            value = [float(part) for part in value.split("/")]
        except ValueError:
            raise ProblemError(f"wrench_weights must be 6 numbers > 0 (in a spec separated "
                               f"by '/', e.g. 1/1/1/10/10/10), got {value!r}") from None
    return as_array("wrench_weights", value, (6,), above=0.0)
