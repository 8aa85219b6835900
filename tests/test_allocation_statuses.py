"""Statuses a controller can branch on, on the reproducers of a 1 kHz balance controller:
a soft trade-off is OPTIMAL, OUT_OF_REACH means the hard wrench is out of the feet's reach
(for min-abs-power too, with the reachable part), the recommended control-loop setting,
and eq. (20)'s power. Each against a reference written here (cvxpy, numpy)."""

import warnings

import cvxpy as cp
import numpy as np
import pytest

from footforce.allocation import (CONTROLLER_OPTIONS, AllocationProblem, Status,
                                  controller_allocator, get_allocator)
from footforce.errors import ProblemError
from footforce_testing.statics import C_of

#: a 12 kg robot's four feet [m] and its weight [N]
FEET = np.array([[0.19, 0.13, -0.30], [0.19, -0.13, -0.30], [-0.19, 0.13, -0.30],
                 [-0.19, -0.13, -0.30]])
WEIGHT = 12.0 * 9.81
MIT = "qp-force:equilibrium=soft,wrench_weight=1000,wrench_weights=1/1/1/20/20/5"
S = np.array([1.0, 1.0, 1.0, 20.0, 20.0, 5.0])


def stance_ticks(n=300, seed=0):
    """An easy stance at 1 kHz: the weight and a small sway of force and moment."""
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(seed)
    sway = rng.uniform(-1, 1, 6) * [2.0, 2.0, 5.0, 0.5, 0.5, 0.2]
    return [np.array([0, 0, WEIGHT, 0, 0, 0]) + sway * np.sin(2 * np.pi * 1.5 * tk) for tk in t]


def soft_reference(problem, w, weights):
    """min ||F||^2 + w (C F - W)^T diag(S) (C F - W) s.t. fz >= 0 and the pyramid (qp-force's
    soft problem, m/2 = 1), in cvxpy + Clarabel."""
    n = problem.n_feet
    F = cp.Variable((n, 3))
    f = cp.reshape(F, 3 * n, order="C")
    residual = C_of(problem.feet) @ f - problem.wrench
    cost = cp.sum_squares(f) + w * cp.sum(cp.multiply(weights, cp.square(residual)))
    constraints = [F[:, 2] >= 0, cp.abs(F[:, 0]) <= problem.mu * F[:, 2],
                   cp.abs(F[:, 1]) <= problem.mu * F[:, 2]]
    if problem.fz_max is not None and np.isfinite(problem.fz_max).all():
        constraints += [F[:, 2] <= problem.fz_max, F[:, 2] >= problem.fz_min]
    cp.Problem(cp.Minimize(cost), constraints).solve(
        solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return F.value


def test_the_mit_soft_setting_on_an_easy_stance_is_optimal_on_every_tick():
    """The reproducer: 300 ticks of an easy stance under the MIT-style soft allocation were
    OUT_OF_REACH on every tick; they are the certified optimum of the soft problem asked
    for (cvxpy), OPTIMAL, the trade-off in wrench_error."""
    allocator = get_allocator(MIT)
    residuals = []
    for k, wrench in enumerate(stance_ticks()):
        problem = AllocationProblem(FEET, wrench, mu=0.6)
        result = allocator.allocate(problem)
        assert result.status is Status.OPTIMAL and result.reason == "", (k, result.reason)
        residuals.append(result.wrench_residual())
        if k % 60 == 0:
            expected = soft_reference(problem, 1000.0, S)
            np.testing.assert_allclose(result.forces, expected, atol=1e-6 * WEIGHT)
            np.testing.assert_allclose(result.wrench_error,
                                       C_of(FEET) @ expected.ravel() - wrench, atol=1e-6 * WEIGHT)
    assert 1e-3 < max(residuals) < 1.0  # traded off, by little (the 1/w regularisation)


@pytest.mark.parametrize("spec", ["qp-force", MIT, "qp-torque:equilibrium=soft,wrench_weight=100"])
def test_out_of_reach_is_the_hard_wrench_out_of_the_feet_reach(make_instant, spec):
    """Two feet and a moment about the line through them: OUT_OF_REACH, hard or soft, with
    forces; the same wrench on four feet is OPTIMAL in both modes."""
    arrays = make_instant(np.random.default_rng(3), 4)
    four = AllocationProblem(**arrays, mu=0.6)
    two = AllocationProblem(**{key: value[[0, 3]] if key != "wrench" else value
                               for key, value in arrays.items()}, mu=0.6)
    assert get_allocator(spec).allocate(four).status is Status.OPTIMAL
    result = get_allocator(spec).allocate(two)
    assert result.status is Status.OUT_OF_REACH, result.reason
    assert "out of reach of 2 stance feet" in result.reason and np.abs(result.forces).max() > 1.0
    # the wrench's part outside C's range, by numpy: the reason is about it, not the trade-off
    C = C_of(two.feet)
    left_out = two.wrench - C @ np.linalg.lstsq(C, two.wrench, rcond=None)[0]
    assert np.abs(left_out).max() > 1e-3


def min_abs_power_reference(problem, wrench):
    """min sum_j |qd_j tau_j|, tau = free - J^T R^T F, s.t. C F = ``wrench``, fz >= 0 and
    the pyramid, in cvxpy: the minimum power."""
    n = problem.n_feet
    F = cp.Variable((n, 3))
    tau = [problem.free_torques[i] - problem.jacobians[i].T @ problem.rotations[i].T @ F[i]
           for i in range(n)]
    power = sum(cp.sum(cp.abs(cp.multiply(problem.joint_rates[i], tau[i]))) for i in range(n))
    constraints = [C_of(problem.feet) @ cp.reshape(F, 3 * n, order="C") == wrench,
                   F[:, 2] >= 0, cp.abs(F[:, 0]) <= problem.mu * F[:, 2],
                   cp.abs(F[:, 1]) <= problem.mu * F[:, 2]]
    cp.Problem(cp.Minimize(power), constraints).solve(solver=cp.CLARABEL, tol_gap_abs=1e-12,
                                                      tol_gap_rel=1e-12, tol_feas=1e-12)
    return power.value


@pytest.mark.parametrize("feet", ["two", "collinear"])
def test_min_abs_power_meets_the_reachable_part_like_the_qps(make_instant, feet):
    """min-abs-power on two feet (and three collinear ones) answered INFEASIBLE with zero
    forces; it is OUT_OF_REACH with the power-minimal forces meeting the least-squares
    projection of W, the wrench qp-force meets (numpy's lstsq, cvxpy's minimum power)."""
    arrays = make_instant(np.random.default_rng(5), 3)
    if feet == "two":
        arrays = {key: value[:2] if key != "wrench" else value for key, value in arrays.items()}
    else:
        arrays["feet"] = np.array([[0.18, 0.1, -0.13], [0.0, 0.0, -0.13], [-0.18, -0.1, -0.13]])
    problem = AllocationProblem(**arrays, mu=0.6)
    C = C_of(problem.feet)
    reachable = C @ np.linalg.lstsq(C, problem.wrench, rcond=None)[0]
    assert np.abs(reachable - problem.wrench).max() > 1e-3  # out of reach
    result = get_allocator("min-abs-power").allocate(problem)
    assert result.status is Status.OUT_OF_REACH, result.reason
    assert "worst axis" in result.reason
    np.testing.assert_allclose(C @ result.forces.ravel(), reachable, atol=1e-7 * problem.scale)
    qp = get_allocator("qp-force").allocate(problem)
    assert qp.status is Status.OUT_OF_REACH
    np.testing.assert_allclose(result.wrench_error, qp.wrench_error, atol=1e-7 * problem.scale)
    assert result.stance_power() == pytest.approx(min_abs_power_reference(problem, reachable),
                                                  rel=1e-6, abs=1e-9)
    assert result.stance_power() <= qp.stance_power() + 1e-9


def test_controller_allocator_gives_admissible_forces_on_an_infeasible_tick():
    """The recommended control-loop setting: on a tick the friction cannot hold (Fx = 0.8
    of the weight, mu = 0.6) the soft-equilibrium QP's forces (cvxpy), admissible, under
    FALLBACK_SOFT -- where the default hands over zero forces -- in one warning-free call."""
    problem = AllocationProblem(FEET, [0.8 * WEIGHT, 0, WEIGHT, 0, 0, 0], mu=0.6, fz_min=1.0,
                                fz_max=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        allocator = controller_allocator()
        result = allocator.allocate(problem)
    assert allocator.fallback == CONTROLLER_OPTIONS["fallback"] == "soft"
    assert result.status is Status.FALLBACK_SOFT and result.fallback_from is Status.INFEASIBLE
    expected = soft_reference(problem, 1e6, np.ones(6))
    np.testing.assert_allclose(result.forces, expected, rtol=0, atol=1e-5 * WEIGHT)
    assert result.friction_violation() <= 1e-6 * WEIGHT
    assert result.unilateral_violation() <= 1e-6 * WEIGHT
    default = get_allocator("qp-force").allocate(problem)
    assert default.status is Status.INFEASIBLE and not default.forces.any()
    # a feasible tick is the plain QP's answer
    easy = AllocationProblem(FEET, [1.0, 0, WEIGHT, 0, 0, 0], mu=0.6, fz_min=1.0, fz_max=100.0)
    np.testing.assert_array_equal(allocator.allocate(easy).forces,
                                  get_allocator("qp-force").allocate(easy).forces)


def test_controller_allocator_takes_specs_and_refuses_allocators_without_a_fallback():
    assert controller_allocator("qp-torque:cone=cone", solver="daqp").fallback == "soft"
    assert controller_allocator("qp-force:fallback=previous").fallback == "previous"
    assert controller_allocator("qp-force", fallback="closed-form").fallback == "closed-form"
    for name in ("min-force", "min-abs-power"):
        with pytest.raises(ProblemError, match=f"'{name}' has no option 'fallback'"):
            controller_allocator(name)


def test_batch_power_is_eq_20_over_every_joint():
    """BatchAllocation.power() summed the stance joints (3.32 W on Go1's min-force walk)
    while eq. (20) and the reports' power_W sum all twelve: its cycle mean is power_W of
    the same forces, and the swing legs count."""
    from footforce import dynamics
    from footforce.benchmarks.energy import energy_report
    from footforce.benchmarks.problems import batch_problem

    trajectory = dynamics.walk(dynamics.load_config("go1"))
    result = get_allocator("min-force").allocate_batch(batch_problem(trajectory))
    report = energy_report(trajectory, result.forces)
    assert result.power().mean() == pytest.approx(report.power_W, rel=1e-12)
    by_hand = np.abs((trajectory.free_torques - np.einsum(
        "nlji,nlj->nli", trajectory.jacobians, result.forces)) * trajectory.qd).sum(axis=(1, 2))
    np.testing.assert_allclose(result.power(), by_hand, rtol=1e-12)
    stance_only = (np.abs(result.joint_torques() * trajectory.qd)
                   * trajectory.stance[..., None]).sum(axis=(1, 2)).mean()
    assert report.power_W > 1.1 * stance_only
