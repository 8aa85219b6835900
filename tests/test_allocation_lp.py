"""min-abs-power: the exact minimum of sum |tau_j qd_j| (full torque), a lower bound;
optimal and admissible relative to the problem's own scale (tiny rates, tiny and huge
wrenches), certified by HiGHS' duals."""

import cvxpy as cp
import numpy as np
import pytest

from footforce.allocation import AllocationProblem, Status, get_allocator
from footforce.allocation.lp import MinAbsPowerAllocator, certify, normalise, one_of
from footforce_testing.statics import C_of

OTHERS = ["min-force", "min-torque", "min-power", "qp-force", "qp-torque", "qp-power"]


def reference_power(problem, cone="pyramid"):
    """The same minimum in cvxpy + Clarabel: min sum |qd * (free - J^T R^T F)| s.t. C F =
    W, ..., solved in units where it is about 1 (F = s G with s = |W|_inf, the cost over
    s |qd|_inf |J|_inf) so that Clarabel's tolerances are relative too [W]."""
    n = problem.n_feet
    s = np.abs(problem.wrench).max()
    rate = np.abs(problem.joint_rates).max()
    jac = np.abs(problem.jacobians).max()
    G = cp.Variable((n, 3))
    tau = [problem.free_torques[i] / (s * jac)
           - (problem.jacobians[i].T / jac) @ problem.rotations[i].T @ G[i] for i in range(n)]
    C = C_of(problem.feet)  # eq. 11 written out, not the library's C
    mu = None if problem.mu is None else problem.mu / (np.sqrt(2) if cone == "inner-pyramid" else 1)
    cons = [C @ cp.reshape(G, 3 * n, order="C") == problem.wrench / s,
            G[:, 2] >= problem.fz_min / s]
    if mu is not None:
        cons += [cp.abs(G[:, 0]) <= mu * G[:, 2], cp.abs(G[:, 1]) <= mu * G[:, 2]]
    if problem.torque_limits is not None:
        cons += [cp.abs(tau[i]) <= problem.torque_limits[i] / (s * jac) for i in range(n)]
    cost = sum(cp.sum(cp.abs(cp.multiply(problem.joint_rates[i] / rate, tau[i])))
               for i in range(n))
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    assert prob.status == "optimal"
    return prob.value * s * jac * rate


def relative_violation(allocation, cone):
    """The forces' worst violation (equilibrium, friction, fz >= 0) relative to their
    size or the wrench's, whichever is larger."""
    size = max(np.abs(allocation.forces).max(), np.abs(allocation.problem.wrench).max())
    return max(allocation.wrench_residual(), allocation.friction_violation(cone=cone),
               allocation.unilateral_violation()) / size


#: kind -> (joint rates' factor range, |W|_inf [N] or None: the instant's own)
KINDS = {"tiny rates": ((-6, -4), None), "tiny wrench": (None, 1e-6),
         "huge wrench": (None, 1e5), "tiny rates and wrench": ((-6, -4), 1e-3)}


def scaled_instant(arrays, rng, kind):
    """``arrays`` made hard for absolute tolerances (:data:`KINDS`): joint rates scaled
    by 1e-6 to 1e-4 (each joint its own factor), and/or the wrench and free torques
    scaled to a given |W|_inf (the same problem in other units)."""
    arrays = dict(arrays)
    rates, size = KINDS[kind]
    if rates is not None:
        arrays["joint_rates"] = arrays["joint_rates"] * 10.0 ** rng.uniform(
            *rates, arrays["joint_rates"].shape)
    if size is not None:
        factor = size / np.abs(arrays["wrench"]).max()
        arrays["wrench"] = arrays["wrench"] * factor
        arrays["free_torques"] = arrays["free_torques"] * factor
    return arrays


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("mu", [None, 0.4])
def test_min_abs_power_is_the_minimum(make_instant, seed, mu):
    arrays = make_instant(np.random.default_rng(seed), 3 + seed % 2,
                          zero_rate_joints=seed % 3)
    problem = AllocationProblem(**arrays, mu=mu)
    best = get_allocator("min-abs-power").allocate(problem)
    assert best.status is Status.OPTIMAL and best.reason == ""
    assert best.is_feasible(1e-7, cone="pyramid")
    assert best.stance_power() == pytest.approx(reference_power(problem), rel=1e-6, abs=1e-9)
    for name in OTHERS:
        other = get_allocator(name).allocate(problem)
        if other.is_feasible(1e-9, cone="pyramid"):  # same constraints -> never below
            assert best.stance_power() <= other.stance_power() + 1e-9, name


def test_min_abs_power_with_torque_limits_and_infeasible(make_instant):
    arrays = make_instant(np.random.default_rng(1), 4)
    free = get_allocator("min-force").allocate(AllocationProblem(**arrays))
    limit = 0.9 * np.abs(free.joint_torques()).max()
    problem = AllocationProblem(**arrays, mu=0.5, torque_limits=limit)
    best = get_allocator("min-abs-power").allocate(problem)
    assert best.status is Status.OPTIMAL
    assert best.torque_violation() <= 1e-7
    assert best.stance_power() == pytest.approx(reference_power(problem), rel=1e-6)
    down = AllocationProblem(**dict(arrays, wrench=np.array([0, 0, -5.0, 0, 0, 0])))
    failed = get_allocator("min-abs-power").allocate(down)
    assert failed.status is Status.INFEASIBLE and "highs" in failed.reason
    np.testing.assert_array_equal(failed.forces, 0.0)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("cone", ["pyramid", "inner-pyramid"])
@pytest.mark.parametrize("kind", list(KINDS))
def test_min_abs_power_is_optimal_at_any_scale(make_instant, seed, cone, kind):
    """Where absolute tolerances fail (the fuzzer's problems: power 1e-13 W to 1e5 W),
    the objective is the minimum to 1e-6 relative and the forces are admissible to 1e-7
    relative; the same problem in other units gives the same power in those units
    (its minimiser need not be unique: powers are compared, not forces)."""
    rng = np.random.default_rng(seed)
    arrays = make_instant(rng, 3 + seed % 2, zero_rate_joints=seed % 2)
    problem = AllocationProblem(**scaled_instant(arrays, rng, kind), mu=0.5)
    best = get_allocator("min-abs-power", cone=cone).allocate(problem)
    assert best.status is Status.OPTIMAL, best.reason
    assert relative_violation(best, cone) <= 1e-7
    assert best.stance_power() == pytest.approx(reference_power(problem, cone), rel=1e-6)
    if kind in ("tiny wrench", "huge wrench"):  # a scaled copy of the instant
        factor = np.abs(problem.wrench).max() / np.abs(arrays["wrench"]).max()
        unscaled = get_allocator("min-abs-power", cone=cone).allocate(
            AllocationProblem(**arrays, mu=0.5))
        assert best.stance_power() == pytest.approx(factor * unscaled.stance_power(), rel=1e-9)


def test_certificate_rejects_suboptimal_and_infeasible_answers(make_instant):
    """certify() passes HiGHS' own answer and duals, and catches what the primal check
    alone would let through: a feasible answer above the minimum (the duality gap), wrong
    duals, an answer off a row."""
    problem = AllocationProblem(**make_instant(np.random.default_rng(3), 4), mu=0.5)
    allocator = MinAbsPowerAllocator()
    m = 3 * problem.n_feet
    lp = one_of(normalise(allocator._programs([problem], "pyramid", [problem.wrench]), m), 0)
    assert allocator._solve(lp)[1] is Status.OPTIMAL
    solution = allocator._highs.getSolution()
    x = np.array(solution.col_value)
    duals = np.concatenate((solution.row_dual, solution.col_dual))
    assert certify(lp, x, duals) == (Status.OPTIMAL, "")
    slack = x.copy()
    slack[m:] += 1e-3  # still feasible (s >= |qd tau|), power above the minimum
    status, reason = certify(lp, slack, duals)
    assert status is Status.INACCURATE and "duality gap" in reason
    status, reason = certify(lp, x, np.zeros_like(duals))
    assert status is Status.INACCURATE and "dual infeasibility 1.0e+00" in reason
    off = x.copy()
    off[2] += 1e-3  # fz of foot 0: the equilibrium breaks
    status, reason = certify(lp, off, duals)
    assert status is Status.SOLVER_ERROR and "violates a constraint by 1." in reason


def test_warm_starts_give_the_answers_of_fresh_allocators(make_instant):
    """One allocator over a sequence (each LP warm-started from the previous optimal basis
    of its size, a failed warm solve retried from scratch) answers as a fresh allocator
    per problem: the same statuses and reasons, the same power and forces; reset()
    forgets the basis."""
    rng = np.random.default_rng(12)
    problems = [AllocationProblem(**make_instant(rng, 3 + k // 4 % 2, zero_rate_joints=k % 3),
                                  mu=0.5) for k in range(16)]
    down = make_instant(rng, 4)
    problems.insert(5, AllocationProblem(**dict(down, wrench=np.array([0, 0, -5.0, 0, 0, 0]))))
    allocator = MinAbsPowerAllocator()
    for problem in problems:
        warm = allocator.allocate(problem)
        fresh = MinAbsPowerAllocator().allocate(problem)
        assert (warm.status, warm.reason) == (fresh.status, fresh.reason)
        if fresh.status is Status.OPTIMAL:
            assert warm.stance_power() == pytest.approx(fresh.stance_power(), rel=1e-9, abs=1e-12)
            np.testing.assert_allclose(warm.forces, fresh.forces, rtol=0,
                                       atol=1e-7 * problem.scale)
    assert allocator._basis is not None
    allocator.reset()
    assert allocator._basis is None


def test_a_batch_is_its_instants_one_by_one():
    """allocate_batch (the LPs of each stance group and torque-limit pattern built at
    once) gives what allocate() gives instant by instant, bitwise, statuses and reasons
    too: the paper's walk with tilted normals, mu per leg and torque limits on three legs
    only (leg 1's inf), tight enough that some instants are infeasible."""
    from footforce import dynamics
    from footforce.allocation import BatchProblem

    walk = dynamics.walk(dynamics.load_config("paper", warn_unphysical=False))
    picked = slice(0, None, 7)
    free = get_allocator("min-force").allocate_batch(BatchProblem(
        walk.feet, walk.stance, walk.wrench, jacobians=walk.jacobians,
        rotations=walk.rotations, joint_rates=walk.qd, free_torques=walk.free_torques))
    limits = np.full((4, 3), 0.65 * np.abs(free.joint_torques()).max())
    limits[1] = np.inf
    tilt = np.array([[0.1, 0.0, 1.0], [0.0, -0.1, 1.0], [0.0, 0.0, 1.0], [-0.05, 0.05, 1.0]])
    batch = BatchProblem(
        walk.feet[picked], walk.stance[picked], walk.wrench[picked],
        jacobians=walk.jacobians[picked], rotations=walk.rotations,
        joint_rates=walk.qd[picked], free_torques=walk.free_torques[picked],
        mu=[0.6, 0.5, 0.7, 0.6], torque_limits=limits,
        normals=tilt / np.linalg.norm(tilt, axis=1, keepdims=True))
    result = MinAbsPowerAllocator().allocate_batch(batch)
    single = MinAbsPowerAllocator()
    allocations = [single.allocate(batch.instant(k)) for k in range(len(batch))]
    assert list(result.status) == [a.status for a in allocations]
    assert result.reason == [a.reason for a in allocations]
    for k, allocation in enumerate(allocations):
        np.testing.assert_array_equal(result.forces[k, batch.stance[k]], allocation.forces)
    assert {Status.OPTIMAL, Status.INFEASIBLE} <= set(result.status)
    for k in np.flatnonzero(result.ok_mask)[::10]:  # the minimum, as a fresh allocator's
        fresh = MinAbsPowerAllocator().allocate(batch.instant(k))
        assert allocations[k].stance_power() == pytest.approx(fresh.stance_power(), rel=1e-9)
