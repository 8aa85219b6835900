"""QP allocators against the same problems written in cvxpy, on every installed backend."""

import math

import cvxpy as cp
import numpy as np
import pytest

from footforce.allocation import AllocationProblem, Status, available_solvers, get_allocator
from footforce.allocation.solvers import BackendResult
from footforce.errors import NoSolution
from footforce_testing.statics import C_of

#: |F - F_cvxpy|_inf tolerance [N] per backend (problems of ~15 N)
FORCE_TOL = {"daqp": 1e-6, "quadprog": 1e-6, "proxqp": 1e-5, "clarabel": 1e-5, "qoco": 1e-6,
             "osqp": 1e-4, "highs": 1e-4, "scs": 5e-2}
#: constraint tolerance [N or N m] per backend
FEAS_TOL = {"daqp": 1e-5, "quadprog": 1e-7, "proxqp": 1e-5, "clarabel": 1e-5, "qoco": 1e-5,
            "osqp": 1e-4, "highs": 1e-4, "scs": 5e-2}
SOLVERS = available_solvers()
DIRECT = [s for s in ["daqp", "osqp", "proxqp", "quadprog", "clarabel"] if s in SOLVERS]


def reference(problem, objective, cone="pyramid", eps=1e-8):
    """The same QP/SOCP in cvxpy, solved by Clarabel: forces (n, 3)."""
    n = problem.n_feet
    F = cp.Variable((n, 3))
    C = C_of(problem.feet)
    cons = [C @ cp.reshape(F, 3 * n, order="C") == problem.wrench, F[:, 2] >= problem.fz_min]
    if math.isfinite(problem.fz_max):
        cons.append(F[:, 2] <= problem.fz_max)
    if problem.mu is not None:
        if cone == "cone":
            cons += [cp.norm(F[i, :2]) <= problem.mu * F[i, 2] for i in range(n)]
        else:
            mu = problem.mu / math.sqrt(2) if cone == "inner-pyramid" else problem.mu
            cons += [cp.abs(F[:, 0]) <= mu * F[:, 2], cp.abs(F[:, 1]) <= mu * F[:, 2]]
    tau_c = None
    if problem.jacobians is not None:
        tau_c = [problem.jacobians[i].T @ problem.rotations[i].T @ F[i] for i in range(n)]
    if problem.torque_limits is not None:
        cons += [cp.abs(problem.free_torques[i] - tau_c[i]) <= problem.torque_limits[i]
                 for i in range(n)]
    if objective == "force":
        cost = cp.sum_squares(F)
    elif objective == "torque":
        cost = sum(cp.sum_squares(t) for t in tau_c)
    else:
        w = np.sqrt(problem.joint_rates**2 + eps)
        cost = sum(cp.sum_squares(cp.multiply(w[i], tau_c[i])) for i in range(n))
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    assert prob.status == "optimal", prob.status
    return F.value


def active_problem(make_instant, seed, objective):
    """A 4-foot problem where friction (mu = 0.2) and a torque limit bind."""
    rng = np.random.default_rng(seed)
    arrays = make_instant(rng, 4)
    arrays["wrench"][:2] = [1.0, -0.5]  # half the inner pyramid's capacity 0.14 * 14.6 N
    free = get_allocator(f"min-{objective}").allocate(AllocationProblem(**arrays))
    limit = 0.9 * np.abs(free.joint_torques()).max()
    return AllocationProblem(**arrays, mu=0.2, fz_min=0.5, torque_limits=limit)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("objective", ["force", "torque", "power"])
@pytest.mark.parametrize("cone", ["pyramid", "inner-pyramid"])
@pytest.mark.parametrize("seed", range(2))
def test_qp_matches_cvxpy_with_active_constraints(make_instant, solver, objective, cone,
                                                 seed):
    problem = active_problem(make_instant, seed, objective)
    unconstrained = get_allocator(f"min-{objective}").allocate(problem)
    assert not unconstrained.is_feasible(1e-6, cone=cone)  # the constraints do bind
    allocation = get_allocator(f"qp-{objective}", solver=solver, cone=cone).allocate(problem)
    assert allocation.status is Status.OPTIMAL, allocation.reason
    assert allocation.solver == solver
    np.testing.assert_allclose(allocation.forces, reference(problem, objective, cone),
                               atol=FORCE_TOL[solver])
    tol = FEAS_TOL[solver]
    assert allocation.wrench_residual() <= tol
    assert allocation.friction_violation(cone=cone) <= tol
    assert allocation.unilateral_violation() <= tol
    assert allocation.torque_violation() <= tol


@pytest.mark.parametrize("solver", ["daqp", "clarabel"])  # tangent planes; an SOCP
@pytest.mark.parametrize("objective", ["force", "torque", "power"])
def test_exact_cone_where_the_pyramid_slips(make_instant, objective, solver):
    arrays = make_instant(np.random.default_rng(5), 4)
    # diagonal, within the cone's capacity mu Fz = 2.9 N, so light feet reach the
    # pyramid's corners, where ||f_t|| = sqrt(2) mu fz exceeds the cone
    arrays["wrench"][:2] = [1.9, 1.9]
    problem = AllocationProblem(**arrays, mu=0.2)
    pyramid = get_allocator(f"qp-{objective}", cone="pyramid").allocate(problem)
    assert pyramid.status.ok and pyramid.is_feasible()  # graded against its own pyramid
    assert pyramid.friction_violation() == pyramid.friction_violation(cone="pyramid") <= 1e-6
    assert pyramid.friction_violation(cone="cone") > 1e-2  # ||f_t|| > mu fz somewhere
    exact = get_allocator(f"qp-{objective}", solver=solver, cone="cone").allocate(problem)
    assert exact.status is Status.OPTIMAL and exact.solver == solver
    assert exact.friction_violation(cone="cone") <= 1e-6
    assert exact.wrench_residual() <= 1e-6
    np.testing.assert_allclose(exact.forces, reference(problem, objective, "cone"),
                               atol=1e-5)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("objective", ["force", "torque", "power"])
def test_no_active_constraint_equals_closed_form(make_instant, solver, objective):
    problem = AllocationProblem(**make_instant(np.random.default_rng(9), 4), mu=2.0)
    closed = get_allocator(f"min-{objective}").allocate(problem)
    assert closed.is_feasible(1e-9, cone="pyramid")  # nothing binds
    qp = get_allocator(f"qp-{objective}", solver=solver).allocate(problem)
    assert qp.status is Status.OPTIMAL
    np.testing.assert_allclose(qp.forces, closed.forces, atol=FORCE_TOL[solver])


def infeasible_problems(make_instant):
    arrays = make_instant(np.random.default_rng(2), 4)
    down = dict(arrays, wrench=np.array([0, 0, -10.0, 0, 0, 0]))
    sideways = dict(arrays, wrench=arrays["wrench"] + [10.0, 0, 0, 0, 0, 0])
    tipping = dict(arrays, wrench=arrays["wrench"] + [0, 0, 0, 14.6 * 0.5, 0, 0])
    return {"pulling down": AllocationProblem(**down),
            "beyond friction": AllocationProblem(**sideways, mu=0.3),
            "moment outside support": AllocationProblem(**tipping)}


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("case", ["pulling down", "beyond friction", "moment outside support"])
def test_infeasible_wrench_is_a_status_with_reason(make_instant, solver, case):
    problem = infeasible_problems(make_instant)[case]
    allocation = get_allocator("qp-force", solver=solver).allocate(problem)
    expected = {Status.INFEASIBLE} if solver in DIRECT else {Status.INFEASIBLE,
                                                              Status.SOLVER_ERROR}
    assert allocation.status in expected, (allocation.status, allocation.reason)
    assert allocation.reason and solver in allocation.reason
    np.testing.assert_array_equal(allocation.forces, 0.0)


def test_fallbacks_are_marked(make_instant):
    problems = infeasible_problems(make_instant)
    bad = problems["beyond friction"]
    good = AllocationProblem(**dict(make_instant(np.random.default_rng(2), 4)), mu=0.3)

    with pytest.raises(NoSolution, match="infeasible") as info:
        get_allocator("qp-force", fallback="raise").allocate(bad)
    assert info.value.allocation.status is Status.INFEASIBLE

    soft = get_allocator("qp-force", fallback="soft").allocate(bad)
    assert soft.status is Status.FALLBACK_SOFT and soft.status.is_fallback
    assert soft.fallback_from is Status.INFEASIBLE and "residual" in soft.reason
    assert soft.friction_violation(cone="pyramid") <= 1e-6  # constraints kept
    assert soft.unilateral_violation() <= 1e-6
    assert soft.wrench_residual() > 1.0  # the unreachable part of Fx

    closed = get_allocator("qp-force", fallback="closed-form").allocate(bad)
    assert closed.status is Status.FALLBACK_CLOSED_FORM
    np.testing.assert_allclose(closed.forces, get_allocator("min-force").allocate(bad).forces)

    allocator = get_allocator("qp-force", fallback="previous")
    assert allocator.allocate(bad).status is Status.INFEASIBLE  # nothing to fall back on
    first = allocator.allocate(good)
    previous = allocator.allocate(bad)
    assert previous.status is Status.FALLBACK_PREVIOUS
    np.testing.assert_array_equal(previous.forces, first.forces)
    allocator.reset()
    assert allocator.allocate(bad).status is Status.INFEASIBLE

    plain = get_allocator("qp-force").allocate(bad)
    assert plain.status is Status.INFEASIBLE and plain.fallback_from is None


def test_soft_equilibrium_tracks_the_wrench(make_instant):
    problem = AllocationProblem(**make_instant(np.random.default_rng(4), 4), mu=0.5)
    hard = get_allocator("qp-torque").allocate(problem)
    soft = get_allocator("qp-torque", equilibrium="soft").allocate(problem)
    assert soft.status is Status.OPTIMAL
    assert 0 < soft.wrench_residual() < 1e-3
    np.testing.assert_allclose(soft.forces, hard.forces, atol=1e-3)


@pytest.mark.parametrize("solver", DIRECT)
def test_warm_started_sequence_equals_cold_solves(make_instant, solver):
    rng = np.random.default_rng(8)
    base = make_instant(rng, 4)
    warm = get_allocator("qp-power", solver=solver)
    for k in range(8):  # a slowly moving instant, like consecutive samples
        arrays = dict(base, wrench=base["wrench"] + [0.3 * k, 0, 0, 0, 0.01 * k, 0],
                      feet=base["feet"] + [0.002 * k, 0, 0])
        problem = AllocationProblem(**arrays, mu=0.2, fz_min=0.5)
        cold = get_allocator("qp-power", solver=solver).allocate(problem)
        hot = warm.allocate(problem)
        assert hot.status is cold.status
        np.testing.assert_allclose(hot.forces, cold.forces, atol=FORCE_TOL[solver])


def line_of_feet_problem(make_instant, reachable: bool, n: int = 2):
    """n feet on one line (two feet, or three collinear ones); a reachable wrench has its
    line of action through that line."""
    arrays = make_instant(np.random.default_rng(7), n)
    r0, r1 = arrays["feet"][:2]
    arrays["feet"][2:] = r0 + np.linspace(0.3, 0.7, n - 2)[:, None] * (r1 - r0)
    force = np.array([0.3, -0.2, 14.6])
    point = 0.4 * r0 + 0.6 * r1 + (0.0 if reachable else np.array([0.0, 0.02, 0.0]))
    return AllocationProblem(**dict(arrays, wrench=np.concatenate([force, np.cross(point, force)])), mu=0.6)


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("objective", ["force", "torque", "power"])
def test_feet_on_a_line_with_a_reachable_wrench_solve_like_cvxpy(make_instant, solver, objective, n):
    # C has rank 5 for feet on a line: active-set backends need the independent rows only
    problem = line_of_feet_problem(make_instant, reachable=True, n=n)
    allocation = get_allocator(f"qp-{objective}", solver=solver).allocate(problem)
    assert allocation.status is Status.OPTIMAL, allocation.reason
    np.testing.assert_allclose(allocation.forces, reference(problem, objective), atol=FORCE_TOL[solver])
    assert allocation.wrench_residual() <= FEAS_TOL[solver] * problem.scale


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("solver", DIRECT)
def test_feet_on_a_line_with_an_unreachable_wrench_say_so(make_instant, solver, n):
    # the reachable part is met and the forces returned: OUT_OF_REACH, not ok, no fallback
    problem = line_of_feet_problem(make_instant, reachable=False, n=n)
    allocation = get_allocator("qp-force", solver=solver).allocate(problem)
    assert allocation.status is Status.OUT_OF_REACH, allocation.reason
    assert not allocation.status.ok and not allocation.status.solved
    assert f"out of reach of {n} stance feet" in allocation.reason
    assert "worst axis" in allocation.reason
    assert 0.0 < allocation.wrench_residual() < 1.0  # the least-squares compromise, reported
    assert allocation.friction_violation() <= FEAS_TOL[solver] * problem.scale
    fallback = get_allocator("qp-force", solver=solver, fallback="soft").allocate(problem)
    assert fallback.status is Status.OUT_OF_REACH and fallback.fallback_from is None


def test_a_backend_answer_that_breaks_a_row_is_a_solver_error(make_instant, monkeypatch):
    # the status never rests on a vendor's flag: a wrong "optimal" answer is caught
    problem = AllocationProblem(**make_instant(np.random.default_rng(4), 4), mu=0.6)
    allocator = get_allocator("qp-force", solver="daqp")
    good = allocator.allocate(problem)
    assert good.status is Status.OPTIMAL
    backend = allocator._backend
    def wrong(qp):
        return BackendResult(good.forces.ravel() * 1.01, Status.OPTIMAL)

    monkeypatch.setattr(backend, "solve", wrong)  # the retry (solve_again) still right
    recovered = allocator.allocate(problem)
    assert recovered.status is Status.OPTIMAL
    np.testing.assert_allclose(recovered.forces, good.forces, atol=1e-9)
    monkeypatch.setattr(backend, "solve_again", wrong)  # wrong both times
    bad = allocator.allocate(problem)
    assert bad.status is Status.SOLVER_ERROR and "violates a constraint" in bad.reason
    assert not bad.forces.any()  # zeros, never the wrong vector


@pytest.mark.parametrize("cone", ["pyramid", "inner-pyramid", "cone"])
def test_one_allocator_over_changing_mu_and_bounds_equals_fresh_ones(make_instant, cone):
    # the QP buffers are shared by problems of one shape: mu and fz rows must follow each call
    arrays = make_instant(np.random.default_rng(11), 4)
    arrays["wrench"][:2] = np.array([3.2, -0.6]) / (math.sqrt(2) if cone == "inner-pyramid" else 1)
    fz = get_allocator("min-force").allocate(AllocationProblem(**arrays)).forces[:, 2]
    settings = [dict(mu=0.6), dict(mu=0.23), dict(mu=0.6, fz_max=fz.max() - 0.005),
                dict(mu=0.6, fz_min=fz.min() + 0.005), dict(mu=None), dict(mu=0.6)]
    shared = get_allocator("qp-force", cone=cone)
    for options in settings:
        problem = AllocationProblem(**arrays, **options)
        fresh = get_allocator("qp-force", cone=cone).allocate(problem)
        again = shared.allocate(problem)
        assert again.status is fresh.status is Status.OPTIMAL, (options, again.reason)
        np.testing.assert_allclose(again.forces, fresh.forces, atol=1e-6, err_msg=str(options))
        unconstrained = get_allocator("min-force").allocate(problem)
        if options.get("mu") == 0.23 or len(options) > 1:  # these constraints bind
            assert max(unconstrained.friction_violation(cone=cone),
                       unconstrained.unilateral_violation()) > 4e-3, options
            assert max(again.friction_violation(cone=cone), again.unilateral_violation()) < 1e-6
