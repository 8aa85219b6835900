"""The outcome of one allocation: a status, and forces that grade themselves.

:class:`Allocation` never trusts solver flags for its quality: its residual and
violations are recomputed from the :class:`~allocation.problem.AllocationProblem`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from footforce.allocation.constraints import check_cone, contact_components, edge_mu
from footforce.allocation.problem import AllocationProblem

#: what a failed allocation's reason ends with: how to keep its problem for a replay
REPLAY_HINT = ("replay it: result.problem.save('failed.npz'), then "
               "AllocationProblem.load('failed.npz')")
#: the wrench's axes and their units, for a shortfall's reason
AXES = (("Fx", "N"), ("Fy", "N"), ("Fz", "N"), ("Mx", "N m"), ("My", "N m"), ("Mz", "N m"))


def worst_axis(error: np.ndarray) -> str:
    """The worst axis of a wrench error C F - W (6,) [N, N m], in words:
    ``worst axis My: C F - W = -3.880e-02 N m``."""
    worst = int(np.abs(error).argmax())
    axis, unit = AXES[worst]
    return f"worst axis {axis}: C F - W = {error[worst]:+.3e} {unit}"


class Status(enum.Enum):
    """How an allocation ended. Only ``OPTIMAL`` is ``ok``: the allocator's problem
    solved -- its objective, and the equilibrium C F = W met (hard) or traded off against
    it by the soft term, certified optimal (soft: the residual is ``wrench_error``) --
    and the forces admissible (within the problem's fz bounds, friction model and torque
    limits). Every other status carries a reason."""

    OPTIMAL = "optimal"
    #: The allocator met its own objective and the equilibrium, but the forces break the
    #: problem's constraints: fz outside [fz_min, fz_max] (fz_min defaults to 0: no
    #: pulling), outside the friction model, or beyond torque limits; the forces are
    #: returned, with a reason naming the worst violation and the foot.
    INADMISSIBLE = "inadmissible"
    INFEASIBLE = "infeasible"
    MAX_ITER = "max_iter"
    SOLVER_ERROR = "solver_error"
    #: The backend stopped near a solution but short of its tolerances (Clarabel's
    #: AlmostSolved, OSQP's solved-inaccurate), or its answer failed the optimality
    #: check (stationarity, complementarity against the QP): not certified optimal.
    INACCURATE = "inaccurate"
    #: The wrench is out of the stance feet's reach: outside the range of the equilibrium
    #: matrix C (two feet, collinear feet; not a matter of the constraints, which is
    #: INFEASIBLE). The forces are returned and meet its reachable part -- least-squares
    #: forces (the closed forms), the least-squares projection met exactly (the QPs and
    #: the LP, in their wrench weights' metric), or a soft QP's optimum -- and the reason
    #: names the worst axis and its shortfall (``Allocation.wrench_error`` gives all
    #: six). Not ``ok``, not ``solved``. A soft equilibrium's trade-off of a wrench in
    #: reach is OPTIMAL (its residual is ``wrench_error``).
    OUT_OF_REACH = "out_of_reach"
    FALLBACK_SOFT = "fallback_soft"
    FALLBACK_PREVIOUS = "fallback_previous"
    FALLBACK_CLOSED_FORM = "fallback_closed_form"

    @property
    def ok(self) -> bool:
        """True only for OPTIMAL: solved, and the forces are admissible."""
        return self is Status.OPTIMAL

    @property
    def solved(self) -> bool:
        """True for OPTIMAL and INADMISSIBLE: the forces meet the allocator's objective
        and the equilibrium (INADMISSIBLE ones break a constraint; see ``ok``)."""
        return self is Status.OPTIMAL or self is Status.INADMISSIBLE

    @property
    def is_fallback(self) -> bool:
        """True when the forces come from a fallback after a failed solve."""
        return self.name.startswith("FALLBACK")


@dataclass(frozen=True, eq=False, slots=True)
class Allocation:
    """Foot forces for one :class:`AllocationProblem`, with their status.

    Attributes
    ----------
    problem : the problem solved.
    forces : (n, 3) ground reaction forces on the stance feet, body frame [N]. Always
        finite; zeros when a solve failed without fallback.
    status : :class:`Status`.
    solver : backend name, or None for closed forms.
    solve_time : wall time of ``allocate`` [s].
    reason : why the status is not OPTIMAL ("" when it is).
    fallback_from : the failed status a fallback replaced, else None.
    cone : the friction model the forces were allocated under and are graded against:
        the problem's ``cone``, or where it has none the allocator's (a ``qp-*``
        allocator's ``cone=`` option, ``min-abs-power``'s pyramid); None: the problem's,
        or the exact cone (the closed forms, which hold no friction model).
    """

    problem: AllocationProblem
    forces: np.ndarray
    status: Status
    solver: str | None
    solve_time: float
    reason: str = ""
    fallback_from: Status | None = None
    cone: str | None = None

    @classmethod
    def zeros(cls, problem: AllocationProblem, status: Status, solver: str | None,
              solve_time: float, reason: str = "", cone: str | None = None) -> Allocation:
        """Zero forces: a failed solve's, or 0 feet's answer."""
        return cls(problem, np.zeros((problem.n_feet, 3)), status, solver, solve_time, reason,
                   None, cone)

    @property
    def friction_model(self) -> str:
        """The friction model these forces are graded against: ``cone``, else the
        problem's, else the exact cone."""
        return self.cone or self.problem.cone or "cone"

    @property
    def contact_torques(self) -> np.ndarray | None:
        """tau_c = J^T R^T F (n, 3) [N m] of these forces, or None without jacobians
        (computed from the problem on access, so the hot path does not pay for it)."""
        if self.problem.jacobians is None:
            return None
        return self.problem.contact_torques(self.forces)

    def wrench_residual(self) -> float:
        """||C F - W||_inf [N or N m]."""
        return self.problem.wrench_residual(self.forces)

    @property
    def wrench_error(self) -> np.ndarray:
        """C F - W (6,) [N, N m]: per axis (Fx, Fy, Fz, Mx, My, Mz) how far the forces
        miss the wrench (computed on access)."""
        return self.problem.equilibrium_matrix() @ self.forces.ravel() - self.problem.wrench

    def friction_violation(self, mu: float | None = None, cone: str | None = None) -> float:
        """Largest friction violation over the feet [N]; 0.0 without friction.

        In each foot's contact frame (F . t1, F . t2, F . n) (the problem's normals,
        :mod:`~footforce.allocation.constraints`): ``cone="cone"``: max(0, ||(F . t1,
        F . t2)|| - mu F . n); ``"pyramid"``: max(0, |F . t1| - mu F . n, |F . t2| - mu
        F . n); ``"inner-pyramid"``: the pyramid with mu / sqrt(2). ``cone`` defaults to
        :attr:`friction_model`, ``mu`` (a scalar or per foot) to the problem's.
        """
        cone = check_cone(cone or self.friction_model)
        mu = self.problem.mu if mu is None else mu
        if mu is None or self.problem.n_feet == 0:
            return 0.0
        t1, t2, normal = contact_components(self.problem, self.forces).T
        if cone == "cone":
            excess = np.hypot(t1, t2) - mu * normal
        else:
            excess = np.maximum(np.abs(t1), np.abs(t2)) - edge_mu(mu, cone) * normal
        return float(max(0.0, excess.max()))

    def unilateral_violation(self) -> float:
        """max(0, fz_min - F . n, F . n - fz_max) over the feet [N], each foot against
        its own bounds where they are per foot (F . n = fz with the default normals)."""
        if self.problem.n_feet == 0:
            return 0.0
        normal = contact_components(self.problem, self.forces)[:, 2]
        p = self.problem
        return float(max(0.0, (p.fz_min - normal).max(), (normal - p.fz_max).max()))

    def torque_violation(self) -> float:
        """max(0, |tau| - limit) over stance joints, full torque tau [N m]; 0 without limits."""
        limits = self.problem.torque_limits
        if limits is None or self.problem.n_feet == 0:
            return 0.0
        return float(max(0.0, (np.abs(self.joint_torques()) - limits).max()))

    def joint_torques(self) -> np.ndarray:
        """Full stance joint torques tau = free - tau_c (n, 3) [N m] (eq. 10)."""
        return self.problem.joint_torques(self.forces)

    def stance_power(self) -> float:
        """Instantaneous mechanical power sum_j |tau_j qd_j| over the stance joints [W],
        tau the full torque (the problem holds the stance legs only: the paper's eq. (20)
        over all joints, swing legs included, is ``BatchAllocation.power()``)."""
        qd = self.problem.require_joint_rates()
        return float(np.abs(self.joint_torques() * qd).sum())

    def is_feasible(self, tol: float = 1e-6, cone: str | None = None) -> bool:
        """True if residual and every violation are <= ``tol`` x ``problem.scale``;
        friction graded against ``cone`` (default :attr:`friction_model`)."""
        worst = max(self.wrench_residual(), self.friction_violation(cone=cone),
                    self.unilateral_violation(), self.torque_violation())
        return worst <= tol * self.problem.scale

