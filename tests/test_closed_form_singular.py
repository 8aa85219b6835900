"""Closed forms near singularity: out-of-reach wrenches get the true least-squares minimum,
near-singular legs the optimum, and singular legs too (the rule for them, the least force among
the minimisers, is tested in tests/test_singular_legs.py).

References, each independent of the allocators: numpy's lstsq and a written-out
pseudo-inverse; exact rational arithmetic (tests/footforce_testing/exact.py, the true
answer of the float inputs); cvxpy + Clarabel on the equality-constrained problem.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from footforce_testing.exact import exact_forces
from hypothesis import given, settings
from hypothesis import strategies as st

from footforce.allocation import AllocationProblem, BatchProblem, Status, get_allocator
from footforce.jacobians import SINGULAR_JACOBIAN_RTOL, determinant_ratios

EPS = 1e-8  # min-power's default floor of the weights


def rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def near_singular(rng, n: int, ratio: float) -> np.ndarray:
    """n random leg Jacobians [m/rad] whose smallest singular value is ``ratio`` times the
    largest (det J over the column-norm product about ``ratio``)."""
    U, S, Vt = np.linalg.svd(rng.normal(scale=0.1, size=(n, 3, 3)))
    S[:, -1] = S[:, 0] * ratio
    return U @ (S[..., None] * Vt)


def collinear_feet(rng, n: int) -> np.ndarray:
    """n feet exactly on one line in floats: a base and integer steps of a direction with
    few bits, so C has rank 5 with no rounding."""
    base = np.round(rng.uniform(-0.3, 0.3, 3) * 64) / 64
    step = np.round(rng.uniform(-0.1, 0.1, 3) * 64) / 64
    return base + np.outer(np.arange(n), step)


def weights(name: str, problem: AllocationProblem):
    return problem.joint_rates ** 2 + EPS if name == "min-power" else 1.0


def reference(name: str, problem: AllocationProblem) -> np.ndarray:
    """The exact weighted minimum-norm least-squares forces of ``problem`` (n, 3) [N]."""
    C, W = problem.equilibrium_matrix(), problem.wrench
    if name == "min-force":
        return exact_forces(C, W)
    return exact_forces(C, W, problem.jacobians, problem.rotations, weights(name, problem),
                        problem.free_torques if name == "min-joule" else None)


def objective(name: str, problem: AllocationProblem, forces: np.ndarray) -> float:
    """The allocator's objective from the torques themselves [N^2 m^2 or W^2 ...]."""
    if name == "min-force":
        return float((forces ** 2).sum())
    tau = problem.contact_torques(forces)
    offset = problem.free_torques if name == "min-joule" else 0.0
    return float((weights(name, problem) * (offset - tau) ** 2).sum())


def instant(rng, n: int, feet: np.ndarray | None = None, ratio: float = 1e-2,
            zero_rates: bool = False) -> AllocationProblem:
    rates = rng.normal(size=(n, 3)) * (rng.random((n, 3)) < 0.6 if zero_rates else 1.0)
    return AllocationProblem(
        rng.uniform(-0.3, 0.3, (n, 3)) if feet is None else feet, rng.normal(size=6) * 20,
        jacobians=near_singular(rng, n, ratio),
        rotations=np.array([rotation(rng) for _ in range(n)]), joint_rates=rates,
        free_torques=rng.normal(size=(n, 3)))


# ---------------------------------------------------------------- out of reach: least squares
@pytest.mark.parametrize("geometry", ["two feet", "collinear 3", "collinear 4"])
@pytest.mark.parametrize("seed", range(4))
def test_min_force_out_of_reach_is_numpys_least_squares(geometry, seed):
    rng = np.random.default_rng(seed)
    n = int(geometry[-1]) if geometry.startswith("collinear") else 2
    feet = collinear_feet(rng, n) if n > 2 else rng.uniform(-0.3, 0.3, (2, 3))
    problem = AllocationProblem(feet, rng.normal(size=6) * 20)
    allocation = get_allocator("min-force").allocate(problem)
    C, W = problem.equilibrium_matrix(), problem.wrench
    lstsq = np.linalg.lstsq(C, W, rcond=None)[0]  # the minimum-norm least-squares solution
    assert allocation.status is Status.OUT_OF_REACH
    np.testing.assert_allclose(allocation.forces.ravel(), lstsq, rtol=1e-9, atol=1e-9 * np.abs(lstsq).max())
    assert np.linalg.norm(C @ allocation.forces.ravel() - W) == pytest.approx(
        np.linalg.norm(C @ lstsq - W), rel=1e-12)
    assert allocation.wrench_residual() == pytest.approx(np.abs(C @ lstsq - W).max(), rel=1e-9)


@pytest.mark.parametrize("name", ["min-torque", "min-power", "min-joule"])
@pytest.mark.parametrize("geometry", ["two feet", "collinear 3", "collinear 4"])
@pytest.mark.parametrize("seed", range(3))
def test_weighted_out_of_reach_is_the_weighted_minimum_norm_least_squares(name, geometry, seed):
    """The residual is the least-squares minimum and, among the forces that reach it, the
    objective's best: against the written-out pseudo-inverse F = K^-1 ((C K^-1)^+ (W + C
    K^-1 h) - h) of the objective 1/2 ||K F + h||^2 and the exact rational reference."""
    rng = np.random.default_rng(seed)
    n = int(geometry[-1]) if geometry.startswith("collinear") else 2
    problem = instant(rng, n, collinear_feet(rng, n) if n > 2 else None, ratio=0.3)
    allocation = get_allocator(name).allocate(problem)
    C, W = problem.equilibrium_matrix(), problem.wrench
    assert allocation.status is Status.OUT_OF_REACH

    w = np.broadcast_to(weights(name, problem), (n, 3))
    B = problem.contact_map()
    K = np.zeros((3 * n, 3 * n))
    for i in range(n):
        K[3 * i:3 * i + 3, 3 * i:3 * i + 3] = np.sqrt(2 * w[i])[:, None] * B[i]
    h = -np.sqrt(2 * w) * (problem.free_torques if name == "min-joule" else 0.0)
    K_inv = np.linalg.inv(K)
    z = np.linalg.pinv(C @ K_inv, rcond=1e-10) @ (W + C @ K_inv @ h.ravel())
    pseudo_inverse = K_inv @ (z - h.ravel())
    exact = reference(name, problem).ravel()

    np.testing.assert_allclose(pseudo_inverse, exact, rtol=1e-6, atol=1e-6 * np.abs(exact).max())
    np.testing.assert_allclose(allocation.forces.ravel(), exact, rtol=1e-9, atol=1e-9 * np.abs(exact).max())
    lstsq = np.linalg.lstsq(C, W, rcond=None)[0]
    assert np.linalg.norm(C @ allocation.forces.ravel() - W) == pytest.approx(
        np.linalg.norm(C @ lstsq - W), rel=1e-9)


def test_a_reachable_wrench_on_collinear_feet_is_optimal_not_out_of_reach():
    """The moment about the feet's line is zero: C F = W is solvable though C has rank 5."""
    rng = np.random.default_rng(5)
    feet = collinear_feet(rng, 3)
    forces = rng.normal(size=(3, 3)) + [0, 0, 10]
    problem = AllocationProblem(feet, AllocationProblem(feet, np.zeros(6)).equilibrium_matrix()
                                @ forces.ravel(), jacobians=near_singular(rng, 3, 0.3))
    for name in ("min-force", "min-torque"):
        allocation = get_allocator(name).allocate(problem)
        assert allocation.status.solved and allocation.wrench_residual() < 1e-12 * problem.scale
        np.testing.assert_allclose(allocation.forces, reference(name, problem), rtol=1e-9, atol=1e-9)


# ---------------------------------------------------------------- near-singular legs: optimum
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(2, 4),
       log_ratio=st.floats(-8.9, -2.0), name=st.sampled_from(["min-torque", "min-power", "min-joule"]),
       zero_rates=st.booleans())
def test_near_singular_legs_give_the_exact_optimum(seed, n, log_ratio, name, zero_rates):
    """Jacobians with det J down to 1.3e-9 of their column-norm product (just above the
    singular test), weights down to eps at still joints: the forces are the exact optimum
    of the float inputs to 1e-8 of their size, the residual the least-squares minimum (to
    1e-9 of the wrench: the Schur solve's accuracy where it is kept)."""
    rng = np.random.default_rng(seed)
    problem = instant(rng, n, ratio=10.0 ** log_ratio, zero_rates=zero_rates)
    assert (determinant_ratios(problem.jacobians) > SINGULAR_JACOBIAN_RTOL).all()
    allocation = get_allocator(name).allocate(problem)
    exact = reference(name, problem)
    np.testing.assert_allclose(allocation.forces, exact, rtol=0, atol=1e-8 * np.abs(exact).max())
    best = objective(name, problem, exact)
    assert objective(name, problem, allocation.forces) <= best * (1 + 1e-9) + 1e-300
    C, W = problem.equilibrium_matrix(), problem.wrench
    assert np.linalg.norm(C @ allocation.forces.ravel() - W) <= np.linalg.norm(
        C @ exact.ravel() - W) + 1e-9 * problem.scale


@pytest.mark.parametrize("name", ["min-torque", "min-power"])
@pytest.mark.parametrize("ratio", [1e-3, 1e-5, 1e-6])
@pytest.mark.parametrize("seed", range(3))
def test_near_singular_legs_match_cvxpy_on_the_equality_constrained_problem(name, ratio, seed):
    """cvxpy + Clarabel on min sum w_j tau_j^2 s.t. C F = W (four feet, one near-singular
    leg per foot): the same objective to 1e-6, the same forces to 1e-4 of their size."""
    rng = np.random.default_rng(seed)
    problem = instant(rng, 4, ratio=ratio)
    allocation = get_allocator(name).allocate(problem)
    assert allocation.status.solved
    F = cp.Variable((4, 3))
    w = np.broadcast_to(weights(name, problem), (4, 3))
    B = problem.contact_map()
    tau = cp.hstack([B[i] @ F[i] for i in range(4)])
    total = cp.sum_squares(cp.multiply(np.sqrt(w).ravel(), tau))
    C = problem.equilibrium_matrix()
    cp.Problem(cp.Minimize(total), [C @ cp.vec(F, order="C") == problem.wrench]).solve(solver=cp.CLARABEL)
    assert objective(name, problem, allocation.forces) == pytest.approx(
        objective(name, problem, F.value), rel=1e-6)
    np.testing.assert_allclose(allocation.forces, F.value, atol=1e-4 * np.abs(F.value).max())


def test_a_near_singular_batch_equals_its_instants():
    rng = np.random.default_rng(11)
    problems = [instant(rng, 4, ratio=10.0 ** -rng.uniform(3, 8.9)) for _ in range(6)]
    problems[2] = instant(rng, 4, collinear_feet(rng, 4), ratio=1e-7)  # another rank of C
    batch = BatchProblem(np.array([p.feet for p in problems]), np.ones((6, 4), bool),
                         np.array([p.wrench for p in problems]),
                         jacobians=np.array([p.jacobians for p in problems]),
                         rotations=np.array([p.rotations for p in problems]),
                         joint_rates=np.array([p.joint_rates for p in problems]))
    for name in ("min-torque", "min-power"):
        together = get_allocator(name).allocate_batch(batch)
        for k, problem in enumerate(problems):
            alone = get_allocator(name).allocate(problem)
            assert together.status[k] is alone.status
            np.testing.assert_allclose(together.forces[k], alone.forces, rtol=1e-9, atol=1e-9)


# ---------------------------------------------------------------- singular legs: answered
@pytest.mark.parametrize("name", ["min-torque", "min-power", "min-joule"])
@pytest.mark.parametrize("ratio", [1e-10, 1e-13, 0.0])
def test_a_singular_leg_gets_the_optimum(name, ratio):
    """One leg at or past the singular test (det J down to 0): no longer refused; the
    minimiser is unique here (no force moves neither the torques nor the wrench), and the
    forces are cvxpy's on min sum w_j (a_j - tau_j)^2 s.t. C F = W."""
    rng = np.random.default_rng(2)
    J = near_singular(rng, 3, 0.3)
    J[1] = near_singular(rng, 1, ratio)[0]
    problem = AllocationProblem(rng.uniform(-0.3, 0.3, (3, 3)), [0, 0, 10, 0, 0, 0],
                                jacobians=J, joint_rates=rng.normal(size=(3, 3)),
                                free_torques=rng.normal(size=(3, 3)))
    assert problem.singular_legs().tolist() == [False, True, False]
    allocation = get_allocator(name).allocate(problem)
    assert allocation.status.solved
    F = cp.Variable((3, 3))
    w = np.broadcast_to(weights(name, problem), (3, 3))
    B = problem.contact_map()
    offset = problem.free_torques if name == "min-joule" else np.zeros((3, 3))
    total = sum(cp.sum_squares(cp.multiply(np.sqrt(w[i]), offset[i] - B[i] @ F[i]))
                for i in range(3))
    C = problem.equilibrium_matrix()
    cp.Problem(cp.Minimize(total), [C @ cp.vec(F, order="C") == problem.wrench]).solve(
        solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert objective(name, problem, allocation.forces) == pytest.approx(
        objective(name, problem, F.value), rel=1e-7)
    np.testing.assert_allclose(allocation.forces, F.value, atol=1e-6 * np.abs(F.value).max())
