"""MIT-style soft allocation: per-axis wrench weights S, force regularisation, smoothing,
per-foot weights and honest statuses, against cvxpy + Clarabel written out independently."""

import math

import cvxpy as cp
import numpy as np
import pytest

from footforce.allocation import AllocationProblem, Status, available_solvers, get_allocator
from footforce.errors import ProblemError
from footforce_testing.statics import C_of

S = np.array([1.0, 2.0, 5.0, 30.0, 20.0, 10.0])
#: backends whose soft answers match the reference within 1e-6 relative
EXACT = [s for s in ("daqp", "quadprog", "clarabel", "proxqp") if s in available_solvers()]


def instant(make_instant, seed=4, n=4, **extra):
    arrays = make_instant(np.random.default_rng(seed), n)
    rng = np.random.default_rng(seed + 100)
    arrays["wrench"] = arrays["wrench"] + [2.0, -1.0, 0.0, 0.3, -0.2, 0.1]
    return AllocationProblem(**arrays, mu=0.5, foot_weights=rng.uniform(0.5, 3.0, n),
                             previous_forces=rng.uniform(-2, 2, (n, 3)) + [0, 0, 4.0], **extra)


def mean_diagonal(problem, objective):
    """m: the mean diagonal of the foot-weighted objective's Hessian, written out."""
    k = np.ones(problem.n_feet) if problem.foot_weights is None else problem.foot_weights
    if objective == "force":
        return 2.0 * k.mean()
    B = [J.T @ R.T for J, R in zip(problem.jacobians, problem.rotations)]
    return sum(2.0 * ki * np.trace(b.T @ b) for ki, b in zip(k, B)) / (3 * problem.n_feet)


def reference(problem, objective, *, soft, w=1e6, weights=np.ones(6), alpha=0.0, beta=0.0,
              equal=None):
    """The soft (or, with ``equal`` = the wrench to meet exactly, hard) QP in cvxpy:
    sum_i k_i J_i + m/2 (w (C F - W)^T S (C F - W) + alpha ||F||^2 + beta ||F - F_prev||^2)
    subject to fz >= 0 and the pyramid."""
    n = problem.n_feet
    F = cp.Variable((n, 3))
    k = np.ones(n) if problem.foot_weights is None else problem.foot_weights
    C = C_of(problem.feet)
    f = cp.reshape(F, 3 * n, order="C")
    if objective == "force":
        J = sum(k[i] * cp.sum_squares(F[i]) for i in range(n))
    else:
        J = sum(k[i] * cp.sum_squares(problem.jacobians[i].T @ problem.rotations[i].T @ F[i])
                for i in range(n))
    m = mean_diagonal(problem, objective)
    cost = J + m / 2 * alpha * cp.sum_squares(f)
    if beta and problem.previous_forces is not None:
        cost += m / 2 * beta * cp.sum_squares(f - problem.previous_forces.ravel())
    cons = [F[:, 2] >= 0, cp.abs(F[:, 0]) <= problem.mu * F[:, 2],
            cp.abs(F[:, 1]) <= problem.mu * F[:, 2]]
    if soft:
        cost += m / 2 * w * cp.sum(cp.multiply(weights, cp.square(C @ f - problem.wrench)))
    else:
        cons.append(C @ f == equal)
    prob = cp.Problem(cp.Minimize(cost / m), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert prob.status == "optimal", prob.status
    return F.value


def assert_close(forces, expected, rtol=1e-6):
    np.testing.assert_allclose(forces, expected, atol=rtol * np.abs(expected).max())


# ------------------------------------------------------------ the soft QP against cvxpy


@pytest.mark.parametrize("solver", EXACT)
@pytest.mark.parametrize("objective", ["force", "torque"])
def test_soft_qp_with_weights_regularisation_smoothing_and_foot_weights(make_instant, solver,
                                                                         objective):
    problem = instant(make_instant)
    options = dict(equilibrium="soft", wrench_weight=20.0, wrench_weights=tuple(S),
                   force_weight=0.3, smoothing=0.7)
    allocation = get_allocator(f"qp-{objective}", solver=solver, **options).allocate(problem)
    expected = reference(problem, objective, soft=True, w=20.0, weights=S, alpha=0.3, beta=0.7)
    # the soft problem asked for, certified: OPTIMAL, though w = 20 trades the wrench off
    assert allocation.status is Status.OPTIMAL, allocation.reason
    assert_close(allocation.forces, expected)
    np.testing.assert_allclose(allocation.wrench_error,
                               C_of(problem.feet) @ expected.ravel() - problem.wrench,
                               atol=1e-5 * problem.scale)
    assert allocation.wrench_residual() > 1e-3 * problem.scale


@pytest.mark.parametrize("solver", EXACT)
def test_hard_equilibrium_with_regularisation_smoothing_and_foot_weights(make_instant, solver):
    problem = instant(make_instant, seed=5)
    allocation = get_allocator("qp-torque", solver=solver, force_weight=2.0,
                               smoothing=0.5).allocate(problem)
    assert allocation.status is Status.OPTIMAL, allocation.reason
    assert_close(allocation.forces, reference(problem, "torque", soft=False, alpha=2.0, beta=0.5,
                                              equal=problem.wrench))


def test_mit_balance_qp_is_qp_force_soft(make_instant):
    """MIT Cheetah's min ||C f - W||_S^2 + a ||f||^2 + b ||f - f_prev||^2 is qp-force with
    wrench_weight = 1/a, smoothing = b/a, wrench_weights = S (docs/allocation.md)."""
    problem = instant(make_instant, seed=6)
    problem = AllocationProblem(problem.feet, problem.wrench, mu=0.5,
                                previous_forces=problem.previous_forces)
    a, b = 1e-3, 2e-3
    n = problem.n_feet
    f = cp.Variable(3 * n)
    C = C_of(problem.feet)
    F = cp.reshape(f, (n, 3), order="C")
    cost = (cp.sum(cp.multiply(S, cp.square(C @ f - problem.wrench))) + a * cp.sum_squares(f)
            + b * cp.sum_squares(f - problem.previous_forces.ravel()))
    cons = [F[:, 2] >= 0, cp.abs(F[:, 0]) <= 0.5 * F[:, 2], cp.abs(F[:, 1]) <= 0.5 * F[:, 2]]
    cp.Problem(cp.Minimize(cost), cons).solve(solver=cp.CLARABEL, tol_gap_abs=1e-12,
                                              tol_gap_rel=1e-12, tol_feas=1e-12)
    spec = f"qp-force:equilibrium=soft,wrench_weight={1 / a},smoothing={b / a}," \
           f"wrench_weights={'/'.join(map(str, S))}"
    allocation = get_allocator(spec).allocate(problem)
    assert_close(allocation.forces, F.value)


def test_closed_forms_honour_foot_weights(make_instant):
    problem = instant(make_instant, seed=7)
    for objective in ("force", "torque"):
        allocation = get_allocator(f"min-{objective}").allocate(problem)
        n = problem.n_feet
        F = cp.Variable((n, 3))
        k = problem.foot_weights
        if objective == "force":
            J = sum(k[i] * cp.sum_squares(F[i]) for i in range(n))
        else:
            J = sum(k[i] * cp.sum_squares(problem.jacobians[i].T @ problem.rotations[i].T @ F[i])
                    for i in range(n))
        cp.Problem(cp.Minimize(J), [C_of(problem.feet) @ cp.reshape(F, 3 * n, order="C")
                                    == problem.wrench]).solve(solver=cp.CLARABEL,
                                                              tol_gap_abs=1e-12,
                                                              tol_gap_rel=1e-12, tol_feas=1e-12)
        assert_close(allocation.forces, F.value)
        plain = get_allocator(f"min-{objective}").allocate(
            AllocationProblem(**{**_fields(problem), "foot_weights": None}))
        assert np.abs(plain.forces - allocation.forces).max() > 1e-3  # the weights matter


def _fields(problem):
    names = ("feet", "wrench", "jacobians", "rotations", "joint_rates", "free_torques", "mu",
             "foot_weights", "previous_forces")
    return {name: getattr(problem, name) for name in names}


# ------------------------------------------------------------ hard mode, two feet


def two_feet(make_instant):
    arrays = make_instant(np.random.default_rng(3), 2)
    return AllocationProblem(**arrays, mu=0.6)


@pytest.mark.parametrize("solver", EXACT + ["osqp"])
@pytest.mark.parametrize("objective", ["force", "torque"])
def test_two_feet_meet_the_weighted_projection_of_the_wrench(make_instant, solver, objective):
    problem = two_feet(make_instant)
    allocation = get_allocator(f"qp-{objective}", solver=solver,
                               wrench_weights=tuple(S)).allocate(problem)
    assert allocation.status is Status.OUT_OF_REACH, allocation.reason
    assert not allocation.status.ok and not allocation.status.solved
    # the reachable wrench: C F_ls, F_ls a least-squares solution of S^1/2 C F = S^1/2 W
    C, root = C_of(problem.feet), np.sqrt(S)
    F_ls = np.linalg.lstsq(root[:, None] * C, root * problem.wrench, rcond=None)[0]
    reachable = C @ F_ls
    tol = 1e-5 if solver == "osqp" else 1e-7
    np.testing.assert_allclose(C @ allocation.forces.ravel(), reachable, atol=tol * problem.scale)
    np.testing.assert_allclose(allocation.wrench_error, reachable - problem.wrench,
                               atol=tol * problem.scale)
    worst = int(np.abs(allocation.wrench_error).argmax())
    assert f"worst axis {'Fx Fy Fz Mx My Mz'.split()[worst]}" in allocation.reason
    # constraints held
    assert allocation.friction_violation() <= tol * problem.scale
    assert allocation.unilateral_violation() <= tol * problem.scale
    # the objective's best among those forces (cvxpy)
    if solver != "osqp":
        assert_close(allocation.forces, reference(problem, objective, soft=False,
                                                  equal=reachable), rtol=1e-5)
    # another S, another projection
    other = get_allocator(f"qp-{objective}", solver=solver).allocate(problem)
    assert np.abs(other.wrench_error - allocation.wrench_error).max() > 1e-3


def test_two_feet_soft_mode_tracks_the_same_weights(make_instant):
    """As w grows the soft answer goes to the hard one: S means the same in both modes."""
    problem = two_feet(make_instant)
    hard = get_allocator("qp-force", wrench_weights=tuple(S)).allocate(problem)
    soft = get_allocator("qp-force", equilibrium="soft", wrench_weight=1e7,
                         wrench_weights=tuple(S)).allocate(problem)
    assert soft.status is Status.OUT_OF_REACH
    np.testing.assert_allclose(soft.wrench_error, hard.wrench_error, atol=1e-4)


# ------------------------------------------------------------ honest soft statuses


def test_soft_is_optimal_whatever_its_residual_where_the_wrench_is_in_reach(make_instant):
    """OPTIMAL is the certified optimum of the soft problem asked for: a tight and a loose
    wrench_weight both, the residual in wrench_error; OUT_OF_REACH only where the wrench
    is out of the feet's reach (two feet), with the worst axis named."""
    problem = instant(make_instant, seed=8)
    tight = get_allocator("qp-force", equilibrium="soft", wrench_weight=1e9).allocate(problem)
    assert tight.status is Status.OPTIMAL, tight.reason
    assert tight.wrench_residual() <= 1e-6 * problem.scale
    loose = get_allocator("qp-force", equilibrium="soft", wrench_weight=1e2).allocate(problem)
    assert loose.status is Status.OPTIMAL and loose.status.ok and loose.reason == ""
    assert loose.wrench_residual() > 1e-3 * problem.scale
    assert loose.friction_violation() <= 1e-6 and loose.unilateral_violation() <= 1e-6
    feet = AllocationProblem(problem.feet[:2], problem.wrench, mu=0.5)
    two = get_allocator("qp-force", equilibrium="soft", wrench_weight=1e2).allocate(feet)
    assert two.status is Status.OUT_OF_REACH and not two.status.ok
    error = two.wrench_error
    worst = int(np.abs(error).argmax())
    axis, unit = [("Fx", "N"), ("Fy", "N"), ("Fz", "N"), ("Mx", "N m"), ("My", "N m"),
                  ("Mz", "N m")][worst]
    assert f"worst axis {axis}: C F - W = {error[worst]:+.3e} {unit}" in two.reason
    assert "out of reach of 2 stance feet" in two.reason


def test_wrench_error_is_c_f_minus_w(make_instant):
    problem = instant(make_instant)
    allocation = get_allocator("min-force").allocate(problem)
    np.testing.assert_allclose(allocation.wrench_error,
                               C_of(problem.feet) @ allocation.forces.ravel() - problem.wrench,
                               atol=1e-12)
    assert allocation.wrench_error.shape == (6,)


# ------------------------------------------------------------ scale invariance, warm starts


@pytest.mark.parametrize("equilibrium", ["soft", "hard"])
def test_torque_weights_do_not_depend_on_the_jacobians_units(make_instant, equilibrium):
    problem = instant(make_instant, seed=9)
    scaled = AllocationProblem(**{**_fields(problem), "jacobians": problem.jacobians * 1e3})
    options = dict(equilibrium=equilibrium, wrench_weight=50.0, wrench_weights=tuple(S),
                   force_weight=0.2, smoothing=0.4)
    a = get_allocator("qp-torque", **options).allocate(problem)
    b = get_allocator("qp-torque", **options).allocate(scaled)
    assert a.status is b.status
    assert_close(b.forces, a.forces)


@pytest.mark.parametrize("spec", ["qp-force", "qp-force:cone=cone,solver=daqp",
                                  "qp-torque:equilibrium=soft,wrench_weight=100",
                                  "qp-force:smoothing=0.5,force_weight=0.1",
                                  "qp-power:smoothing=1,solver=quadprog"])
def test_warm_equals_fresh_across_weights_and_previous_forces(make_instant, spec):
    base = instant(make_instant, seed=10)
    rng = np.random.default_rng(11)
    warm = get_allocator(spec)
    for k in range(10):
        fields = _fields(base)
        fields["foot_weights"] = None if k % 3 == 0 else rng.uniform(0.5, 3.0, 4)
        fields["previous_forces"] = None if k % 4 == 1 else rng.uniform(-2, 6, (4, 3))
        fields["wrench"] = base.wrench + [0.2 * k, 0, 0, 0, 0.01 * k, 0]
        problem = AllocationProblem(**fields)
        fresh = get_allocator(spec).allocate(problem)
        hot = warm.allocate(problem)
        assert hot.status is fresh.status, (k, hot.reason, fresh.reason)
        assert_close(hot.forces, fresh.forces, rtol=1e-6)


def test_foot_weights_and_smoothing_change_the_answer(make_instant):
    problem = instant(make_instant, seed=12)
    plain = AllocationProblem(**{**_fields(problem), "foot_weights": None,
                                 "previous_forces": None})
    allocator = get_allocator("qp-force", smoothing=1.0)
    first = allocator.allocate(plain).forces
    weighted = allocator.allocate(problem).forces
    again = allocator.allocate(plain).forces  # the fixed template is rewritten, not stale
    assert np.abs(weighted - first).max() > 1e-2
    np.testing.assert_allclose(again, first, atol=1e-9)


# ------------------------------------------------------------ bad options and fields


@pytest.mark.parametrize("options, match", [
    (dict(wrench_weights=(1, 1, 1, 1, 1)), r"wrench_weights has shape \(5,\)"),
    (dict(wrench_weights=(1, 1, 1, 0, 1, 1)), r"wrench_weights must be > 0, got 0.0"),
    (dict(wrench_weights="1/1/a/1/1/1"), r"wrench_weights must be 6 numbers .*'1/1/a/1/1/1'"),
    (dict(wrench_weights=(1, 1, 1, 1, 1, math.nan)), r"wrench_weights is not finite"),
    (dict(force_weight=-1.0), r"force_weight must be a finite number >= 0, got -1.0"),
    (dict(smoothing=math.inf), r"smoothing must be a finite number >= 0, got inf"),
    (dict(smoothing="0.1"), r"smoothing must be .*got '0.1'"),
])
def test_bad_options_are_named(options, match):
    with pytest.raises(ProblemError, match=match):
        get_allocator("qp-force", **options)


def test_options_through_a_spec():
    allocator = get_allocator("qp-force:equilibrium=soft,force_weight=0.1,smoothing=2,"
                              "wrench_weights=1/1/1/10/10/10")
    assert allocator.force_weight == 0.1 and allocator.smoothing == 2.0
    assert allocator.wrench_weights == (1.0, 1.0, 1.0, 10.0, 10.0, 10.0)


@pytest.mark.parametrize("fields, match", [
    (dict(foot_weights=[1.0, 2.0]), r"foot_weights has shape \(2,\), expected \(4,\)"),
    (dict(foot_weights=[1.0, 2.0, 0.0, 1.0]), r"foot_weights must be > 0, got 0.0 at index \(2,\)"),
    (dict(foot_weights=[1.0, 2.0, math.nan, 1.0]), r"foot_weights is not finite"),
    (dict(previous_forces=np.zeros((4, 2))), r"previous_forces has shape \(4, 2\)"),
    (dict(previous_forces=np.full((4, 3), math.inf)), r"previous_forces is not finite"),
])
def test_bad_fields_are_named(make_instant, fields, match):
    arrays = make_instant(np.random.default_rng(1), 4)
    with pytest.raises(ProblemError, match=match):
        AllocationProblem(**arrays, **fields)


def test_an_allocator_that_cannot_weigh_feet_refuses_them(make_instant):
    problem = instant(make_instant)
    with pytest.raises(ProblemError, match=r"min-abs-power does not honour foot_weights"):
        get_allocator("min-abs-power").allocate(problem)


def test_new_fields_are_saved_and_loaded(make_instant, tmp_path):
    problem = instant(make_instant)
    problem.save(tmp_path / "p.npz")
    loaded = AllocationProblem.load(tmp_path / "p.npz")
    np.testing.assert_array_equal(loaded.foot_weights, problem.foot_weights)
    np.testing.assert_array_equal(loaded.previous_forces, problem.previous_forces)
    plain = AllocationProblem(problem.feet, problem.wrench)
    plain.save(tmp_path / "q.npz")
    again = AllocationProblem.load(tmp_path / "q.npz")
    assert again.foot_weights is None and again.previous_forces is None
