"""The exact friction cone on QOCO against independent references: the same SOCP in
cvxpy (Clarabel at 1e-11 tolerances), DAQP's tangent planes (Newton-polished to the
cone's own KKT equations, tested against cvxpy in test_allocation_cone_refine) and
footforce's own Clarabel path; QOCO's multipliers against Clarabel's; infeasible
problems; QOCO's numerical failures; a reused allocator against fresh ones."""

import math

import cvxpy as cp
import numpy as np
import pytest

from footforce.allocation import AllocationProblem, Status, get_allocator
from footforce.allocation.objectives import named_objective
from footforce.allocation.qp_form import QPForm
from footforce.allocation.solvers import make_backend
from footforce.allocation.solvers.base import certify
from footforce.benchmarks import fuzz
from footforce_testing.statics import C_of
from test_allocation_cone_refine import slipping_problem

pytest.importorskip("qoco")  # not installed where it has no wheel (Linux on ARM)
from test_allocation_qp import reference

OBJECTIVES = ["force", "torque", "power", "joule"]
#: |F_qoco - F_ref|_inf / |F_ref|_inf against the cone's optimum (cvxpy's, the tangent
#: planes'): QOCO at abstol = reltol = 1e-11 is within 1e-6 on 97 of 100 random binding
#: problems and within 2.2e-6 on all (an interior point's floor; tighter tolerances
#: do not move it)
RELATIVE = 3e-6
#: the same against footforce's Clarabel path, itself up to 1.2e-5 off the optimum
#: (its answers are certified at 1e-6 in the QP's units)
CLARABEL_RELATIVE = 2e-5
FEET = np.array([[0.177, 0.203, -0.13], [0.177, -0.203, -0.13],
                 [-0.177, 0.203, -0.13], [-0.177, -0.203, -0.13]])


def joule_reference(problem):
    """qp-joule's SOCP in cvxpy: min sum (free - J^T R^T F)^2 (unit weights) subject to
    C F = W, fz >= fz_min, ||(fx, fy)|| <= mu fz, the torque limits; forces (n, 3)."""
    n = problem.n_feet
    F = cp.Variable((n, 3))
    tau_c = [problem.jacobians[i].T @ problem.rotations[i].T @ F[i] for i in range(n)]
    tau = [problem.free_torques[i] - tau_c[i] for i in range(n)]
    cons = [C_of(problem.feet) @ cp.reshape(F, 3 * n, order="C") == problem.wrench,
            F[:, 2] >= problem.fz_min]
    cons += [cp.norm(F[i, :2]) <= problem.mu * F[i, 2] for i in range(n)]
    if problem.torque_limits is not None:
        cons += [cp.abs(tau[i]) <= problem.torque_limits[i] for i in range(n)]
    prob = cp.Problem(cp.Minimize(sum(cp.sum_squares(t) for t in tau)), cons)
    # 1e-10: at 1e-11 Clarabel stops "almost solved" on some of these (forces 6e-7 off
    # the tangent planes' optimum at 1e-10, 2e-7 at 1e-11)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert prob.status == "optimal", prob.status
    return F.value


def socp_reference(problem, objective):
    return (joule_reference(problem) if objective == "joule"
            else reference(problem, objective, "cone"))


def assert_close(forces, expected, relative):
    np.testing.assert_allclose(forces, expected, rtol=0,
                               atol=relative * np.abs(expected).max())


@pytest.mark.parametrize("objective", OBJECTIVES)
@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("torque_limits", [False, True])
def test_binding_friction_gives_the_socp_forces(make_instant, objective, seed, torque_limits):
    problem = slipping_problem(make_instant, seed, objective, torque_limits)
    exact = get_allocator(f"qp-{objective}", solver="qoco", cone="cone").allocate(problem)
    assert exact.status is Status.OPTIMAL, exact.reason
    assert exact.solver == "qoco" and exact.friction_model == "cone"
    assert exact.friction_violation(cone="cone") <= 1e-6
    assert exact.wrench_residual() <= 1e-6 and exact.torque_violation() <= 1e-6
    assert_close(exact.forces, socp_reference(problem, objective), RELATIVE)
    planes = get_allocator(f"qp-{objective}", solver="daqp", cone="cone").allocate(problem)
    assert_close(exact.forces, planes.forces, RELATIVE)
    clarabel = get_allocator(f"qp-{objective}", solver="clarabel", cone="cone").allocate(problem)
    assert_close(exact.forces, clarabel.forces, CLARABEL_RELATIVE)


@pytest.mark.parametrize("objective", ["force", "torque", "power"])
def test_fz_bounds_that_bind_give_the_socp_forces(make_instant, objective):
    """fz_max just below the most loaded foot's normal force, fz_min > 0."""
    problem = slipping_problem(make_instant, 5, objective)
    fz = get_allocator(f"qp-{objective}", solver="qoco", cone="cone").allocate(problem).forces[:, 2]
    bounded = AllocationProblem(problem.feet, problem.wrench, jacobians=problem.jacobians,
                                rotations=problem.rotations, joint_rates=problem.joint_rates,
                                mu=problem.mu, fz_min=0.1, fz_max=fz.max() - 0.02)
    exact = get_allocator(f"qp-{objective}", solver="qoco", cone="cone").allocate(bounded)
    assert exact.status is Status.OPTIMAL, exact.reason
    assert exact.forces[:, 2].max() == pytest.approx(bounded.fz_max, rel=1e-6)  # binds
    assert_close(exact.forces, reference(bounded, objective, "cone"), RELATIVE)


#: the soft equilibrium's QP is conditioned like its wrench_weight w: at w = 100 QOCO is
#: 3e-6 to 1.2e-5 off the tangent planes' optimum, Clarabel 2e-5 (at w = 1e4, 3e-5 and
#: 2e-4; at 1e6 both 1e-3, the certificate's 1e-6 times w)
SOFT_RELATIVE = 5e-5


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_the_soft_equilibrium_matches_the_tangent_planes_and_clarabel(make_instant, objective):
    problem = slipping_problem(make_instant, 2, objective)
    options = dict(cone="cone", equilibrium="soft", wrench_weight=100.0)
    exact = get_allocator(f"qp-{objective}", solver="qoco", **options).allocate(problem)
    assert exact.status is Status.OPTIMAL, exact.reason  # the soft optimum, in reach
    assert exact.wrench_residual() > 1e-4 * problem.scale  # w = 100 trades the wrench off
    assert exact.friction_violation(cone="cone") <= 1e-6
    planes = get_allocator(f"qp-{objective}", solver="daqp", **options).allocate(problem)
    assert planes.status is exact.status
    assert_close(exact.forces, planes.forces, SOFT_RELATIVE)
    clarabel = get_allocator(f"qp-{objective}", solver="clarabel", **options).allocate(problem)
    assert_close(exact.forces, clarabel.forces, 2 * SOFT_RELATIVE)


@pytest.mark.parametrize("objective", ["force", "torque"])
def test_multipliers_are_clarabels(make_instant, objective):
    """y (rows) and z (cones) in the convention certify takes, against Clarabel's on the
    same normalised QP."""
    problem = slipping_problem(make_instant, 3, objective, torque_limits=True)
    qp = QPForm(named_objective(objective), "cone", False, 1e6).build(problem)
    mine = make_backend("qoco").solve(qp)
    theirs = make_backend("clarabel").solve(qp)
    assert mine.status is theirs.status is Status.OPTIMAL
    assert certify(qp, mine, 1e-6).status is Status.OPTIMAL
    assert (mine.z[:, 0] > 1e-3).any()  # a cone binds
    scale = max(np.abs(theirs.y).max(), np.abs(theirs.z).max())
    np.testing.assert_allclose(mine.y, theirs.y, rtol=0, atol=1e-4 * scale)
    np.testing.assert_allclose(mine.z, theirs.z, rtol=0, atol=1e-4 * scale)


def test_infeasible_problems_are_infeasible():
    """QOCO runs to its limit or a numerical error on these; Clarabel's verdict is
    returned, and the reason says so."""
    weight = [0.0, 0.0, 14.6, 0.0, 0.0, 0.0]
    push = np.array([9.5 / math.sqrt(2), 9.5 / math.sqrt(2), 14.6, 0.0, 0.0, 0.0])
    cases = {"beyond the cone, inside the pyramid": AllocationProblem(FEET, push, mu=0.6),
             "fz_max below the weight's share": AllocationProblem(FEET, weight, mu=0.6,
                                                                  fz_max=2.0)}
    pyramid = get_allocator("qp-force", solver="daqp", cone="pyramid")
    assert pyramid.allocate(cases["beyond the cone, inside the pyramid"]).status is Status.OPTIMAL
    for name, problem in cases.items():
        result = get_allocator("qp-force", solver="qoco", cone="cone").allocate(problem)
        assert result.status is Status.INFEASIBLE, (name, result.reason)
        assert "clarabel: PrimalInfeasible (qoco, which does not detect infeasibility" in result.reason
        assert not result.forces.any()


def test_a_numerical_failure_gets_clarabels_answer():
    """A fuzzed one-foot problem (zero wrench, tiny Jacobians, torque limits) on which
    QOCO ends QOCO_NUMERICAL_ERROR: the answer is Clarabel's, to the last bit."""
    problem = AllocationProblem(**fuzz.draw(48).arrays)
    result = get_allocator("qp-force", solver="qoco", cone="cone").allocate(problem)
    clarabel = get_allocator("qp-force", solver="clarabel", cone="cone").allocate(problem)
    assert result.status is clarabel.status is Status.OPTIMAL
    np.testing.assert_array_equal(result.forces, clarabel.forces)


def sequence(make_instant):
    """Problems that change the QP's size (2-4 feet), its rows (fz_max finite, inf and
    back; torque limits on and off), mu, foot positions and rotations, and the
    objective's data (foot weights, joint rates); binding friction among them."""
    rng = np.random.default_rng(7)
    problems = []
    for k in range(14):
        n = (4, 3, 2, 4)[k % 4]
        arrays = make_instant(rng, n)
        arrays["wrench"][:2] = rng.uniform(-2.5, 2.5, 2)
        limits = 0.6 if k % 3 == 0 else None
        problems.append(AllocationProblem(
            **arrays, mu=(0.2, 0.35, 0.6)[k % 3], fz_max=(np.inf, 9.0)[k % 2],
            torque_limits=limits, foot_weights=rng.uniform(0.5, 2, n) if k % 5 == 1 else None))
    return problems + problems[::-1]


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_a_reused_allocator_equals_fresh_ones(make_instant, objective):
    problems = sequence(make_instant)
    warm = get_allocator(f"qp-{objective}", solver="qoco", cone="cone")
    statuses = set()
    for problem in problems:
        fresh = get_allocator(f"qp-{objective}", solver="qoco", cone="cone").allocate(problem)
        again = warm.allocate(problem)
        assert again.status is fresh.status, (again.reason, fresh.reason)
        np.testing.assert_allclose(again.forces, fresh.forces, rtol=0,
                                   atol=1e-9 * max(np.abs(fresh.forces).max(), 1.0))
        statuses.add(fresh.status)
    assert Status.OPTIMAL in statuses


def test_inside_the_cone_the_answer_is_the_pyramids(make_instant):
    problem = AllocationProblem(**make_instant(np.random.default_rng(3), 4), mu=2.0)
    exact = get_allocator("qp-force", solver="qoco", cone="cone").allocate(problem)
    pyramid = get_allocator("qp-force", solver="daqp", cone="pyramid").allocate(problem)
    assert exact.status is Status.OPTIMAL
    assert_close(exact.forces, pyramid.forces, 1e-9)


def test_the_polyhedral_models_on_qoco_match_daqp(make_instant):
    """QOCO serves the pyramids as plain QPs (no cones) too: the same status (the inner
    pyramid, mu / sqrt 2, cannot carry this push) and forces."""
    problem = slipping_problem(make_instant, 0, "torque", torque_limits=True)
    statuses = []
    for cone in ("pyramid", "inner-pyramid"):
        mine = get_allocator("qp-torque", solver="qoco", cone=cone).allocate(problem)
        daqp = get_allocator("qp-torque", solver="daqp", cone=cone).allocate(problem)
        assert mine.status is daqp.status, mine.reason
        assert_close(mine.forces, daqp.forces, 1e-6)
        statuses.append(mine.status)
    assert statuses == [Status.OPTIMAL, Status.INFEASIBLE]


@pytest.mark.parametrize("seed", [166955, 195316])
def test_a_stall_at_qoco_s_default_limit_takes_clarabel_s_answer(seed):
    """Two fuzzed soft exact-cone problems (robustly feasible) QOCO stops on at its default
    50 iterations: the allocation is Clarabel's certified answer (OPTIMAL), equal to
    clarabel's own allocation, not MAX_ITER (a limit the caller sets still gives MAX_ITER:
    tests/test_allocation_bounded.py)."""
    from footforce.benchmarks.fuzz import draw

    problem = AllocationProblem(**draw(seed).arrays)
    got = get_allocator("qp-force:equilibrium=soft,cone=cone,solver=qoco").allocate(problem)
    reference = get_allocator("qp-force:equilibrium=soft,cone=cone,solver=clarabel").allocate(problem)
    assert got.status is Status.OPTIMAL, got.reason
    np.testing.assert_allclose(got.forces, reference.forces, rtol=0, atol=1e-6 * max(1.0, np.abs(reference.forces).max()))
