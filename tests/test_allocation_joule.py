"""``min-joule`` and ``qp-joule`` against the motors' copper loss written out in cvxpy.

The reference builds tau = free - J^T R^T F itself and minimises sum_j k_j tau_j^2 (k_j =
R_j / (k_t,j G_j)^2, or 1), subject to C F = W and, for the QP, the problem's
constraints: nothing of footforce's objectives or forms is reused.
"""

import math

import cvxpy as cp
import numpy as np
import pytest

from footforce.allocation import AllocationProblem, BatchProblem, Status, get_allocator
from footforce.allocation.objectives import Joule
from footforce.errors import ProblemError
from footforce_testing.statics import C_of

#: R / (k_t G)^2 [W/(N m)^2] of the benchmarks' default motor (2 ohm, 0.02 N m/A, G = 100)
PAPER_MOTOR_WEIGHT = 2.0 / (0.02 * 100.0) ** 2


def joule_instant(make_instant, seed, n=4):
    """A plausible instant whose free torques are comparable to the contact torques
    (+-0.5 N m), so the Joule loss's linear term moves the answer."""
    rng = np.random.default_rng(seed)
    arrays = make_instant(rng, n)
    arrays["free_torques"] = rng.uniform(-0.5, 0.5, (n, 3))
    return arrays, rng


def reference(problem, weights, constrained=False):
    """Forces (n, 3) minimising sum_j k_j tau_j^2, tau = free - J^T R^T F, in cvxpy."""
    n = problem.n_feet
    F = cp.Variable((n, 3))
    tau = [problem.free_torques[i] - problem.jacobians[i].T @ problem.rotations[i].T @ F[i]
           for i in range(n)]
    k = np.ones((n, 3)) if weights is None else np.broadcast_to(weights, (n, 3))
    cost = sum(cp.sum(cp.multiply(k[i], cp.square(tau[i]))) for i in range(n))
    cons = [C_of(problem.feet) @ cp.reshape(F, 3 * n, order="C") == problem.wrench]
    if constrained:
        cons += [F[:, 2] >= problem.fz_min,
                 cp.abs(F[:, 0]) <= problem.mu * F[:, 2], cp.abs(F[:, 1]) <= problem.mu * F[:, 2]]
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert prob.status == "optimal", prob.status
    return F.value, prob.value


def weights_cases(rng, n):
    return {"unweighted": None, "one motor": PAPER_MOTOR_WEIGHT,
            "per joint": rng.uniform(0.2, 2.0, (n, 3))}


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("case", ["unweighted", "one motor", "per joint"])
def test_min_joule_is_the_least_copper_loss_of_the_full_torque(make_instant, n, seed, case):
    arrays, rng = joule_instant(make_instant, seed, n)
    weights = weights_cases(rng, n)[case]
    problem = AllocationProblem(**arrays, joule_weights=weights)
    allocation = get_allocator("min-joule").allocate(problem)
    assert allocation.status.solved and allocation.wrench_residual() < 1e-9
    expected, loss = reference(problem, weights)
    np.testing.assert_allclose(allocation.forces, expected, atol=1e-6)
    k = 1.0 if weights is None else weights
    tau = allocation.joint_torques()
    assert (k * tau**2).sum() == pytest.approx(loss, rel=1e-7)
    assert Joule().value(problem, allocation.forces) == pytest.approx((k * tau**2).sum())
    # the free torques matter: min-torque (contact torques only) loses more
    torque = get_allocator("min-torque").allocate(problem)
    assert (k * torque.joint_torques() ** 2).sum() > loss * (1 + 1e-6)


def test_min_joule_without_free_torques_or_weights_is_min_torque(make_instant):
    arrays, _ = joule_instant(make_instant, 7)
    arrays["free_torques"] = np.zeros((4, 3))
    problem = AllocationProblem(**arrays)
    np.testing.assert_allclose(get_allocator("min-joule").allocate(problem).forces,
                               get_allocator("min-torque").allocate(problem).forces, atol=1e-10)


@pytest.mark.parametrize("solver", ["daqp", "clarabel", "quadprog"])
@pytest.mark.parametrize("case", ["unweighted", "per joint"])
@pytest.mark.parametrize("seed", range(2))
def test_qp_joule_with_friction_binding_matches_cvxpy(make_instant, solver, case, seed):
    arrays, rng = joule_instant(make_instant, seed)
    arrays["wrench"][:2] = [1.2, -0.8]  # sideways: the equilibrium-only answer slips at mu = 0.2
    weights = weights_cases(rng, 4)[case]
    problem = AllocationProblem(**arrays, mu=0.2, joule_weights=weights)
    free = get_allocator("min-joule").allocate(problem)
    assert free.status is Status.INADMISSIBLE and free.friction_violation(cone="pyramid") > 1e-3
    allocation = get_allocator("qp-joule", solver=solver).allocate(problem)
    assert allocation.status is Status.OPTIMAL, allocation.reason
    expected, loss = reference(problem, weights, constrained=True)
    np.testing.assert_allclose(allocation.forces, expected, atol=1e-5)
    assert allocation.friction_violation(cone="pyramid") <= 1e-6
    edge = np.abs(allocation.forces[:, :2]).max(axis=1) - 0.2 * allocation.forces[:, 2]
    assert edge.max() == pytest.approx(0.0, abs=1e-6)  # friction binds on some foot
    assert Joule().value(problem, allocation.forces) == pytest.approx(loss, rel=1e-5)
    assert Joule().value(problem, allocation.forces) > Joule().value(problem, free.forces)


def test_qp_joule_soft_and_without_active_constraints_is_min_joule(make_instant):
    arrays, rng = joule_instant(make_instant, 4)
    problem = AllocationProblem(**arrays, mu=3.0, joule_weights=rng.uniform(0.2, 2, (4, 3)))
    closed = get_allocator("min-joule").allocate(problem)
    assert closed.status is Status.OPTIMAL
    for spec in ["qp-joule", "qp-joule:solver=osqp", "qp-joule:equilibrium=soft,wrench_weight=1e8"]:
        qp = get_allocator(spec).allocate(problem)
        assert qp.status is Status.OPTIMAL, (spec, qp.reason)
        np.testing.assert_allclose(qp.forces, closed.forces, atol=1e-4, err_msg=spec)


def test_batched_min_joule_equals_per_instant_with_per_instant_weights(make_instant):
    rng = np.random.default_rng(3)
    N, L = 12, 4
    arrays = [joule_instant(make_instant, 100 + k)[0] for k in range(N)]
    stack = {key: np.stack([a[key] for a in arrays]) for key in arrays[0]}
    stance = np.ones((N, L), bool)
    stance[np.arange(N), rng.integers(0, L, N)] = False
    stance[::4] = True
    weights = rng.uniform(0.2, 2.0, (N, L, 3))
    batch = BatchProblem(stack["feet"], stance, stack["wrench"], jacobians=stack["jacobians"],
                         rotations=stack["rotations"], free_torques=stack["free_torques"],
                         joule_weights=weights)
    result = get_allocator("min-joule").allocate_batch(batch)
    for k in range(N):
        single = batch.instant(k)
        np.testing.assert_array_equal(single.joule_weights, weights[k, stance[k]])
        expected, _ = reference(single, single.joule_weights)
        np.testing.assert_allclose(result.forces[k][stance[k]], expected, atol=1e-6)
        assert result.status[k] is get_allocator("min-joule").allocate(single).status
    per_leg = BatchProblem(stack["feet"], stance, stack["wrench"], jacobians=stack["jacobians"],
                           rotations=stack["rotations"], joule_weights=[1.0, 2.0, 3.0])
    np.testing.assert_array_equal(per_leg.instant(0).joule_weights, [[1.0, 2.0, 3.0]] * 4)


@pytest.mark.parametrize("weights, match", [
    (0.0, r"joule_weights must be > 0, got 0.0"),
    ([1.0, -2.0, 1.0], r"joule_weights must be > 0, got -2.0 at index \(1,\)"),
    ([1.0, math.inf, 1.0], r"joule_weights is not finite at index \(1,\): inf"),
    (np.ones((2, 3)), r"joule_weights has shape \(2, 3\), expected \(\) or \(3,\) or \(3, 3\)"),
    ("heavy", r"joule_weights is not a numeric array: 'heavy'"),
])
def test_bad_joule_weights_are_named(weights, match):
    feet = np.array([[0.18, 0.2, -0.13], [0.18, -0.2, -0.13], [-0.18, 0.2, -0.13]])
    with pytest.raises(ProblemError, match=match):
        AllocationProblem(feet, [0, 0, 14.6, 0, 0, 0], jacobians=np.tile(np.eye(3) * 0.1, (3, 1, 1)),
                          joule_weights=weights)


def test_min_joule_needs_jacobians_and_answers_a_singular_leg():
    """A singular leg is answered (tests/test_singular_legs.py: the rule for them); here
    the minimiser is unique, and the closed form and the QP (no constraint active) agree."""
    feet = np.array([[0.18, 0.2, -0.13], [0.18, -0.2, -0.13], [-0.18, 0.2, -0.13]])
    with pytest.raises(ProblemError, match="min-joule needs jacobians"):
        get_allocator("min-joule").allocate(AllocationProblem(feet, [0, 0, 14.6, 0, 0, 0]))
    J = np.tile(np.eye(3) * 0.1, (3, 1, 1))
    J[2, 2] = 0.0
    problem = AllocationProblem(feet, [0, 0, 14.6, 0, 0, 0], jacobians=J)
    closed, qp = (get_allocator(name).allocate(problem) for name in ["min-joule", "qp-joule"])
    assert closed.status is Status.OPTIMAL and qp.status is Status.OPTIMAL
    np.testing.assert_allclose(qp.forces, closed.forces, atol=1e-6 * np.abs(closed.forces).max())
