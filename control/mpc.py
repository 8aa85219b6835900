"""Convex model-predictive control of the trunk (Di Carlo et al., "Dynamic Locomotion in
the MIT Cheetah 3 Through Convex Model-Predictive Control", IROS 2018): the allocators'
friction-pyramid force QP stacked over a horizon of N steps, with the single rigid body's
dynamics between the steps.

:class:`ConvexMPC` takes plain arrays -- the measured trunk state, the reference over the
horizon, the stance schedule, the feet relative to the centre of mass (world axes) -- and
returns an :class:`MPCResult`: the first step's forces (L, 3) [N, world axes] for the
controller to apply (``tau = free - J^T F`` per leg), the plan, the predicted states, a
:class:`~footforce.allocation.Status` with a reason, the solve time. It knows nothing of
MuJoCo or of the gait engine.

The model (:mod:`~footforce.control.mpc_model`): Di Carlo's eqs. 13-16, linearised about
the reference yaw of each step (small roll and pitch, no gyroscopic term), discretised
exactly per step (zero-order hold: the model's matrix exponential is a finite series).
The cost (:mod:`~footforce.control.mpc_qp`): the state error over steps 1..N with one
weight per axis, plus ``force_weight`` times an objective of
:mod:`footforce.allocation.objectives` summed over the stance cells (``Force``: MIT's
alpha ||F||^2; ``Joule``: the motors' copper loss, which needs each cell's Jacobian and
rotation, as an AllocationProblem does). The constraints: every stance cell's fz bounds
and friction model (the pyramid by default; the exact cone as for the allocators: a
second-order cone on clarabel and qoco, tangent planes on the others), in the
allocators' contact model (per-foot mu and unit normals,
:mod:`footforce.allocation.constraints`), and torque limits where the horizon has them.

**The QP is condensed**: the states are eliminated (X = Phi x_0 + Gamma U), so the
variables are the stance cells' forces only (3 per foot on the ground per step: 60 for a
10-step trot, 120 standing) and the rows are the cells' own (block diagonal, no
equalities). The sparse form would add the 13 N states as variables and 13 N equality
rows; it pays where the horizon is long or the solver exploits sparsity (OSQP, Clarabel),
but the default backend, DAQP, is a dense active-set method whose work grows with the
variables and the active rows (the equalities among them), and the dense P of 60-120
variables costs one product of Gamma with itself (MIT's own controller condenses too, for
qpOASES). So condensed: docs/mpc.md has the sizes and the time per solve.

Every solve goes through the allocators' backends (``solver=``: daqp by default, osqp,
clarabel, proxqp, qoco, quadprog, highs, scs) normalised and certified
(:func:`~footforce.allocation.solvers.base.solve_certified`): OPTIMAL means certified
optimal and the forces inside every cell's constraints; a failure is a status with a
reason (INFEASIBLE, MAX_ITER, SOLVER_ERROR, INACCURATE) and zero forces, or with
``fallback="previous"`` the previous plan's next step (FALLBACK_PREVIOUS; each further
failure one step further along it), or with
``fallback="raise"`` a :class:`~footforce.errors.NoSolution`. Each solve starts from the
previous plan shifted by one step (:mod:`~footforce.control.mpc_warm`). A failed
horizon's reason ends with how to save it (``result.problem.save('failed.npz')``) and
replay it (``HorizonProblem.load``, then :meth:`ConvexMPC.solve_problem`).
:meth:`ConvexMPC.build_qp` gives the QP as a ``qpsolvers.Problem``.
"""

from __future__ import annotations

from dataclasses import dataclass
from time import perf_counter

import numpy as np

from footforce.allocation.arrays import as_array, as_scalar
from footforce.allocation.constraints import POLYHEDRAL, check_cone
from footforce.allocation.objectives import Objective, check_eps, named_objective
from footforce.allocation.result import Status
from footforce.allocation.solvers import exact_cone_solver, make_backend, one_sided
from footforce.allocation.solvers.base import normalise, normalised_cones
from footforce.allocation.solvers.refine import ConeRefinement
from footforce.control import mpc_qp
from footforce.control.mpc_problem import HorizonProblem, check_inertia
from footforce.control.mpc_warm import WarmStart
from footforce.errors import NoSolution, ProblemError

__all__ = ["DEFAULT_FORCE_WEIGHT", "DEFAULT_STEPS", "DEFAULT_WEIGHTS", "FALLBACKS",
           "ConvexMPC", "HorizonProblem", "MPCResult", "default_dt", "predict"]

#: N, the default number of steps
DEFAULT_STEPS = 10
#: the step where no gait cycle is given [s]
DEFAULT_DT = 0.03
#: steps per gait cycle where one is given
STEPS_PER_CYCLE = 16
#: Q, the state error's weights (roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz): MIT
#: Cheetah's convex MPC's (ConvexMPCLocomotion.cpp)
DEFAULT_WEIGHTS = (0.25, 0.25, 10.0, 2.0, 2.0, 50.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1)
#: alpha, the force term's weight (MIT's 4e-5, on ||F||^2)
DEFAULT_FORCE_WEIGHT = 4e-5
FALLBACKS = (None, "raise", "previous")
#: what a failed horizon's reason ends with
REPLAY_HINT = ("replay it: result.problem.save('failed.npz'), then "
               "mpc.solve_problem(HorizonProblem.load('failed.npz'))")


def default_dt(cycle_time: float | None = None) -> float:
    """The step dt_mpc [s]: one 16th of ``cycle_time`` [s] where given, else 0.03 s."""
    if cycle_time is None:
        return DEFAULT_DT
    return as_scalar("cycle_time", cycle_time, above=0.0) / STEPS_PER_CYCLE


@dataclass(frozen=True, eq=False)
class MPCResult:
    """One convex-MPC solve.

    Attributes
    ----------
    problem : the :class:`HorizonProblem` solved (save it to replay a failure).
    forces : (L, 3) the forces on the feet during step 0, world axes [N]: what the
        controller applies now (zero on swing feet; zeros after a failure without
        fallback).
    plan : (N, L, 3) the forces of every step [N] (zero on swing cells).
    states : (N + 1, 12) x_0 (the measured state) and the states the model predicts
        under ``plan`` at the end of each step (the layout of
        :mod:`~footforce.control.mpc_problem`); after a failure without fallback, the
        prediction under zero forces.
    status : :class:`~footforce.allocation.Status`; ``status.ok`` only for OPTIMAL.
    reason : why the status is not OPTIMAL ("" when it is).
    solver : the backend's name.
    solve_time : wall time of the call [s]: validating the horizon (:meth:`ConvexMPC.solve`;
        not for a built one), building the QP, the solve, the prediction.
    fallback_from : the failed status a fallback replaced, else None.
    """

    problem: HorizonProblem
    forces: np.ndarray
    plan: np.ndarray
    states: np.ndarray
    status: Status
    reason: str
    solver: str
    solve_time: float
    fallback_from: Status | None = None


def predict(problem: HorizonProblem, plan) -> np.ndarray:
    """The states (N + 1, 12) the model predicts for ``problem`` under the forces ``plan``
    (N, L, 3) [N] (its swing cells are not read): x_0, then the end of each step."""
    plan = as_array("plan", plan, problem.feet.shape)
    cells = mpc_qp.stance_cells(problem.schedule)
    free, Gamma = mpc_qp.dynamics(problem, cells)
    U = plan[cells[:, 0], cells[:, 1]].ravel()
    return np.vstack((problem.state, (free + Gamma @ U)[:, :12]))


class ConvexMPC:
    """Convex MPC of a trunk of ``mass`` [kg] and body-axes ``inertia`` (3, 3) about its
    centre of mass [kg m^2] (the robot model's composite values).

    Options (keyword-only):

    - ``steps``: N (default 10); every horizon passed must have N steps.
    - ``dt``: the step [s]; default :func:`default_dt` of ``cycle_time`` [s] (one 16th of
      the gait cycle, else 0.03 s).
    - ``weights``: Q (12,) >= 0, the state error's weight per axis (:data:`DEFAULT_WEIGHTS`,
      MIT Cheetah's); ``force_weight``: alpha > 0 of the force term (4e-5).
    - ``objective``: the force term, an :class:`~footforce.allocation.objectives.Objective`
      or its name, "force" (||F||^2 [N^2], default), "torque", "power" (``eps``) or
      "joule" (the Joule loss [W]: give the horizon Jacobians, rotations and free torques
      per cell in :meth:`solve`).
    - ``mu``, ``fz_min``, ``fz_max``, ``normals``: the contact model's defaults, as an
      AllocationProblem takes them (per-foot values allowed; :meth:`solve` may override
      any per call); ``cone``: "pyramid" (default), "inner-pyramid" or "cone" (the exact
      cone: second-order cones on clarabel and qoco, the pyramid refined by tangent
      planes on the other backends, as for the allocators).
    - ``gravity``: g [m/s^2] (9.81).
    - ``solver``: the backend (default daqp; for ``cone="cone"`` qoco, or clarabel where
      qoco is not installed); ``fallback``: None (zero forces with the
      failure's status), "raise" (:class:`~footforce.errors.NoSolution`) or "previous"
      (the last plan's next step, FALLBACK_PREVIOUS).

    State: the last OPTIMAL plan, the next solve's warm start and the "previous"
    fallback; ``reset()`` forgets it. Not thread-safe.
    """

    def __init__(self, mass: float, inertia, *, steps: int = DEFAULT_STEPS,
                 dt: float | None = None, cycle_time: float | None = None,
                 weights=DEFAULT_WEIGHTS, force_weight: float = DEFAULT_FORCE_WEIGHT,
                 objective: str | Objective = "force", eps: float = 1e-8,
                 mu=0.6, fz_min=0.0, fz_max=np.inf, normals=None, cone: str = "pyramid",
                 gravity: float = 9.81, solver: str | None = None,
                 fallback: str | None = None) -> None:
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise ProblemError(f"steps must be an integer >= 1, got {steps!r}")
        check_cone(cone)
        if fallback not in FALLBACKS:
            raise ProblemError(f"fallback must be one of {FALLBACKS}, got {fallback!r}")
        self.steps = int(steps)
        self.dt = default_dt(cycle_time) if dt is None else as_scalar("dt", dt, above=0.0)
        self.weights = as_array("weights", weights, (12,), at_least=0.0)
        self.force_weight = as_scalar("force_weight", force_weight, above=0.0)
        if not isinstance(objective, Objective):
            objective = named_objective(objective, eps=check_eps(eps))
        self.objective, self.cone, self.fallback = objective, cone, fallback
        # the robot, validated here; the contact model by every horizon
        self._defaults = dict(mass=as_scalar("mass", mass, above=0.0),
                              inertia=check_inertia(inertia),
                              gravity=as_scalar("gravity", gravity, at_least=0.0), mu=mu,
                              fz_min=fz_min, fz_max=fz_max, normals=normals)
        if solver is None:
            solver = exact_cone_solver() if cone == "cone" else "daqp"
        self._backend = make_backend(solver)
        self.solver = self._backend.name
        self._warm = WarmStart(self._backend)
        self._refinement = (None if self._backend.supports_soc
                            else ConeRefinement(self._backend))
        self.name = f"mpc-{objective.name}"

    def __repr__(self) -> str:
        return (f"ConvexMPC(steps={self.steps}, dt={self.dt:g}, objective={self.objective!r}, "
                f"solver={self.solver!r}, fallback={self.fallback!r})")

    def reset(self) -> None:
        """Forget the last plan (the warm start and the "previous" fallback)."""
        self._warm.reset()

    def horizon(self, state, reference, schedule, feet, **contact) -> HorizonProblem:
        """The :class:`HorizonProblem` :meth:`solve` solves: ``state`` (12,), ``reference``
        (N, 12), ``schedule`` (N, L) bool, ``feet`` (N, L, 3) [m] and this controller's
        mass, inertia, step, gravity and contact model, with ``contact`` (any
        :class:`HorizonProblem` keyword: mu, fz_min, fz_max, normals, cone, jacobians,
        rotations, joint_rates, free_torques, torque_limits, joule_weights) given per
        call. Raises :class:`ProblemError` naming a bad value, or a horizon of other than
        ``steps`` steps."""
        problem = HorizonProblem(state, reference, schedule, feet, dt=self.dt,
                                 **{**self._defaults, **contact})
        if problem.horizon != self.steps:
            raise ProblemError(f"schedule has {problem.horizon} steps; this controller's "
                               f"horizon is steps = {self.steps}")
        return problem

    def solve(self, state, reference, schedule, feet, **contact) -> MPCResult:
        """Plan the forces over the horizon and return the first step's.

        Parameters
        ----------
        state : (12,) the measured x_0: roll, pitch, yaw [rad]; the centre of mass
            [m]; its angular velocity omega [rad/s] and velocity [m/s], world axes.
        reference : (N, 12) the wanted states at the ends of steps 1..N (same layout);
            its yaw is the linearisation's.
        schedule : (N, L) bool, the feet on the ground during each step.
        feet : (N, L, 3) each foot relative to the centre of mass during each step,
            world axes [m] (a stance foot stays put in the world, so its relative
            position moves against the planned trunk's).
        contact : per-call contact model and leg data (see :meth:`horizon`).

        Bad input raises :class:`ProblemError`; a failed solve is a status (see the
        module)."""
        start = perf_counter()
        problem = self.horizon(state, reference, schedule, feet, **contact)
        return self._solve(problem, start)

    def solve_problem(self, problem: HorizonProblem) -> MPCResult:
        """:meth:`solve` for a built (or loaded) :class:`HorizonProblem`."""
        return self._solve(problem, perf_counter())

    def _solve(self, problem: HorizonProblem, start: float) -> MPCResult:
        horizon = self._horizon_qp(problem)
        if horizon.qp is None:  # nothing on the ground: the ballistic prediction
            return self._result(problem, horizon, np.zeros(0), Status.OPTIMAL, "", start)
        qp = normalise(horizon.qp)
        if horizon.cones is None:
            x, status, reason = self._warm.solve(qp, horizon.cells, problem.schedule)[:3]
        else:  # the exact cone on a backend without cones: tangent planes
            x, status, reason = self._refinement.solve(qp, normalised_cones(horizon.cones))[:3]
        if status is Status.OPTIMAL:
            result = self._result(problem, horizon, x, status, "", start)
            self._warm.keep(result.plan)
            return result
        return self._fail(problem, horizon, status, f"{self.name}/{self.solver}: {reason}",
                          start)

    def build_qp(self, problem: HorizonProblem) -> qpsolvers.Problem:
        """The QP :meth:`solve_problem` hands its backend, in the problem's units, as a
        ``qpsolvers.Problem`` (minimise 1/2 x^T P x + q^T x s.t. G x <= h over x = the
        stance cells' forces U [N], step-major; no equalities), holding copies.
        ``qpsolvers.solve_problem(qp, solver)`` solves it with any qpsolvers backend; its
        x reshaped (M, 3) are the forces of ``np.argwhere(problem.schedule)``'s cells.
        Raises :class:`ProblemError` for the exact cone (a second-order cone program is
        not a qpsolvers.Problem) or a horizon without stance cells (no QP)."""
        import qpsolvers  # here only: importing it takes a third of a second

        horizon = self._horizon_qp(problem)
        qp = horizon.qp
        if qp is None:
            raise ProblemError("a horizon without stance cells has no QP (its forces are none)")
        if qp.soc is not None or horizon.cones is not None:
            raise ProblemError(f"build_qp covers the polyhedral friction models {POLYHEDRAL}; "
                               "cone='cone' is a second-order cone program")
        _, _, G, h = one_sided(qp)
        return qpsolvers.Problem(qp.P.copy(), qp.q.copy(), G, h)

    def _horizon_qp(self, problem: HorizonProblem) -> mpc_qp.HorizonQP:
        if not isinstance(problem, HorizonProblem):
            raise ProblemError(f"{self.name} solves a HorizonProblem, got "
                               f"{type(problem).__name__}")
        self.objective.check(problem, self.name)
        return mpc_qp.build(problem, self.objective, self.weights, self.force_weight,
                            problem.cone or self.cone, self._backend.supports_soc)

    def _result(self, problem, horizon, x, status, reason, start, fallback_from=None):
        plan = np.zeros((problem.horizon, problem.n_legs, 3))
        plan[horizon.cells[:, 0], horizon.cells[:, 1]] = x.reshape(-1, 3)
        states = np.vstack((problem.state, horizon.states(x)))
        return MPCResult(problem, plan[0].copy(), plan, states, status, reason, self.solver,
                         perf_counter() - start, fallback_from)

    def _fail(self, problem, horizon, status, reason, start) -> MPCResult:
        """The failed solve's result (zero forces), or the fallback's; either reason ends
        with how to replay the horizon."""
        if self.fallback == "previous":
            shifted = self._warm.shifted(problem.schedule)
            if shifted is not None:  # kept: a further failure goes one step further on
                self._warm.keep(shifted)
                x = shifted[horizon.cells[:, 0], horizon.cells[:, 1]].ravel()
                return self._result(problem, horizon, x, Status.FALLBACK_PREVIOUS,
                                    f"{reason}; the previous plan's next step used; "
                                    f"{REPLAY_HINT}", start, status)
            reason += "; no previous plan to fall back on"
        reason += f"; {REPLAY_HINT}"
        failed = self._result(problem, horizon, np.zeros(3 * len(horizon.cells)), status,
                              reason, start)
        if self.fallback == "raise":
            raise NoSolution(reason, allocation=failed)
        return failed

