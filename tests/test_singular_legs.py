"""Singular legs (a stretched knee) are answered, not refused: the rule of
footforce.allocation.objectives -- the objective's minimum, then the least force
||F||^2 among the minimisers -- for every torque objective, closed form and QP.

References: cvxpy + Clarabel solving the rule written out here (stage 1 the objective's
minimum J* under the allocator's constraints, stage 2 the least ||F||^2 with J <= J*
plus a sliver), independent of the allocators; and continuity as a knee straightens.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from footforce.allocation import AllocationProblem, BatchProblem, Status, get_allocator
from footforce.jacobians import determinant_ratios, singular_jacobians

EPS = 1e-8  # qp-power's / min-power's default floor
FEET = np.array([[0.2, 0.15, -0.3], [0.2, -0.15, -0.3], [-0.2, 0.15, -0.3], [-0.2, -0.15, -0.3]])
TORQUE_OBJECTIVES = ("torque", "power", "joule")


def leg_jacobian(q: np.ndarray, l1: float = 0.21, l2: float = 0.21, offset: float = 0.08
                 ) -> np.ndarray:
    """The foot Jacobian [m/rad] of an abduction (about x), hip-pitch and knee (about y)
    leg at joint angles q (3,) [rad]: thigh l1, shank l2, hip offset along y; at q[2] = 0
    the knee is straight and the pitch and knee columns are parallel."""
    q1, q2, q3 = q
    x = -l1 * np.sin(q2) - l2 * np.sin(q2 + q3)
    z = -l1 * np.cos(q2) - l2 * np.cos(q2 + q3)
    planar = np.array([[0.0, -l1 * np.cos(q2) - l2 * np.cos(q2 + q3), -l2 * np.cos(q2 + q3)],
                       [0.0, 0.0, 0.0],
                       [0.0, l1 * np.sin(q2) + l2 * np.sin(q2 + q3), l2 * np.sin(q2 + q3)]])
    c, s = np.cos(q1), np.sin(q1)
    R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    dR = np.array([[0.0, 0.0, 0.0], [0.0, -s, -c], [0.0, c, -s]])
    J = R @ planar
    J[:, 0] = dR @ np.array([x, offset, z])
    return J


def problem_with_knee(knee: float, seed: int = 0, legs=(1,), mu: float | None = 0.8,
                      **extra) -> AllocationProblem:
    """Four feet carrying a trunk; the legs in ``legs`` have knee angle ``knee`` [rad]
    (0: stretched), the others a bent knee."""
    rng = np.random.default_rng(seed)
    J = np.array([leg_jacobian([rng.uniform(-0.2, 0.2), rng.uniform(-0.6, 0.6),
                                knee if i in legs else rng.uniform(0.8, 1.6)]) for i in range(4)])
    wrench = np.array([*rng.normal(size=2), 120.0, *rng.normal(size=3) * 2])
    return AllocationProblem(FEET, wrench, jacobians=J, mu=mu,
                             joint_rates=rng.normal(size=(4, 3)) * (rng.random((4, 3)) < 0.7),
                             free_torques=rng.normal(size=(4, 3)), **extra)


def weights(objective: str, problem: AllocationProblem) -> np.ndarray:
    n = problem.n_feet
    return problem.joint_rates ** 2 + EPS if objective == "power" else np.ones((n, 3))


def objective_value(objective: str, problem: AllocationProblem, forces: np.ndarray) -> float:
    tau = problem.contact_torques(forces)
    error = problem.free_torques - tau if objective == "joule" else tau
    return float((weights(objective, problem) * error ** 2).sum())


def rule(objective: str, problem: AllocationProblem, *, cone: str | None = "pyramid",
         flat: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """The rule, written out: cvxpy + Clarabel's minimum J* of the objective under C F = W,
    fz >= 0 and the friction pyramid (``cone`` None: the closed forms' equilibrium only),
    and its forces. Where the minimisers are not unique they are F* + t d along the one
    direction ``flat`` (n, 3) that moves neither J nor the wrench: then the least ||F||^2
    among them, t = -F* . d / d . d clipped to the interval the constraints leave."""
    n = problem.n_feet
    F = cp.Variable((n, 3))
    B = problem.contact_map()
    root = np.sqrt(weights(objective, problem))
    offset = problem.free_torques if objective == "joule" else np.zeros((n, 3))
    J = sum(cp.sum_squares(cp.multiply(root[i], offset[i] - B[i] @ F[i])) for i in range(n))
    C = problem.equilibrium_matrix()
    constraints = [C @ cp.reshape(F, 3 * n, order="C") == problem.wrench]
    rows = np.zeros((0, 3 * n))  # a . F <= 0: fz >= 0 and the pyramid
    if cone is not None:
        constraints.append(F[:, 2] >= 0)
        constraints += [cp.abs(F[:, 0]) <= problem.mu * F[:, 2],
                        cp.abs(F[:, 1]) <= problem.mu * F[:, 2]]
        blocks = [[0, 0, -1]] + [[sx * (k == 0), sx * (k == 1), -problem.mu]
                                 for k in (0, 1) for sx in (1, -1)]
        rows = np.vstack([np.kron(np.eye(n)[i], np.array(blocks)) for i in range(n)])
    best = cp.Problem(cp.Minimize(J), constraints)
    best.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    assert best.status == "optimal", best.status
    forces = F.value.ravel()
    if flat is not None:
        d = flat.ravel()
        t = -forces @ d / (d @ d)
        slope, slack = rows @ d, -(rows @ forces)  # t slope <= slack
        if len(rows):
            t = min(t, (slack[slope > 1e-12] / slope[slope > 1e-12]).min(initial=np.inf))
            t = max(t, (slack[slope < -1e-12] / slope[slope < -1e-12]).max(initial=-np.inf))
        forces = forces + t * d
    return forces.reshape(n, 3), best.value


def test_a_stretched_knee_is_singular_by_the_projects_test():
    assert singular_jacobians(leg_jacobian([0.1, 0.3, 0.0]))
    assert determinant_ratios(leg_jacobian([0.1, 0.3, 1e-3])) > 1e-4


@pytest.mark.parametrize("objective", TORQUE_OBJECTIVES)
@pytest.mark.parametrize("seed", range(3))
def test_closed_forms_at_a_stretched_knee_follow_the_rule(objective, seed):
    problem = problem_with_knee(0.0, seed, legs=(1, 2), mu=None)
    assert singular_jacobians(problem.jacobians)[[1, 2]].all()
    result = get_allocator(f"min-{objective}").allocate(problem)
    assert result.status.solved  # the equilibrium met (the closed forms ignore fz >= 0)
    F, best = rule(objective, problem, cone=None)
    assert objective_value(objective, problem, result.forces) <= best * (1 + 1e-7) + 1e-9
    np.testing.assert_allclose(result.forces, F, atol=1e-5 * np.abs(F).max())


@pytest.mark.parametrize("objective", TORQUE_OBJECTIVES)
@pytest.mark.parametrize("spec", ["", ":solver=qoco", ":solver=clarabel", ":solver=osqp",
                                  ":solver=quadprog", ":equilibrium=soft,wrench_weight=1e8"])
@pytest.mark.parametrize("seed", range(3))
def test_qps_at_a_stretched_knee_follow_the_rule(objective, spec, seed):
    problem = problem_with_knee(0.0, seed, legs=(1, 2))
    result = get_allocator(f"qp-{objective}{spec}").allocate(problem)
    soft = "soft" in spec
    assert result.status in ((Status.OPTIMAL, Status.OUT_OF_REACH) if soft else (Status.OPTIMAL,)), \
        result.reason
    F, best = rule(objective, problem)
    value = objective_value(objective, problem, result.forces)
    assert value <= best * (1 + (1e-5 if soft else 1e-6)) + 1e-9
    np.testing.assert_allclose(result.forces, F, atol=(1e-3 if soft else 1e-5) * np.abs(F).max())


def against_each_other(seed: int, n: int = 2) -> tuple[AllocationProblem, np.ndarray]:
    """n feet of which the first two stand on stretched legs whose null direction (the
    leg's axis) is the line through both feet: pushing them against each other moves
    neither the torques nor the wrench, so the minimiser is not unique. The problem and
    that direction d (n, 3)."""
    rng = np.random.default_rng(seed)
    feet = FEET[[0, 2, 1, 3][:n]] * [1, 1, 0] + [0, 0, -0.3]
    axis = (feet[1] - feet[0]) / np.linalg.norm(feet[1] - feet[0])
    J = rng.normal(scale=0.1, size=(n, 3, 3))
    for i in (0, 1):  # J^T's null space (its left null space) along the axis
        J[i] -= np.outer(axis, axis @ J[i])
    forces = np.column_stack([rng.uniform(-3, 3, (n, 2)), rng.uniform(20, 40, n)])
    C = AllocationProblem(feet, np.zeros(6)).equilibrium_matrix()
    flat = np.zeros((n, 3))
    flat[0], flat[1] = axis, -axis
    return AllocationProblem(feet, C @ forces.ravel(), jacobians=J, mu=0.9,
                             joint_rates=rng.normal(size=(n, 3)),
                             free_torques=rng.normal(size=(n, 3))), flat


@pytest.mark.parametrize("objective", TORQUE_OBJECTIVES)
@pytest.mark.parametrize("n", [2, 4])
@pytest.mark.parametrize("seed", range(3))
def test_a_minimiser_that_is_not_unique_gets_the_least_force(objective, n, seed):
    """The active-set backends (daqp, the default; quadprog) resolve the ridge: the rule's
    forces; an interior-point one (qoco) stops at a minimiser within its tolerance, along
    the flat direction only as close as its tolerance over the ridge (docs/allocation.md,
    "Singular legs")."""
    problem, flat = against_each_other(seed, n)
    F, best = rule(objective, problem, flat=flat)
    for spec in ("", ":solver=quadprog", ":solver=qoco"):
        result = get_allocator(f"qp-{objective}{spec}").allocate(problem)
        assert result.status is Status.OPTIMAL, result.reason
        assert objective_value(objective, problem, result.forces) <= best * (1 + 1e-6) + 1e-9
        if spec != ":solver=qoco":
            np.testing.assert_allclose(result.forces, F, atol=1e-6 * np.abs(F).max())
    closed = get_allocator(f"min-{objective}").allocate(problem)
    F_closed, _ = rule(objective, problem, cone=None, flat=flat)
    assert closed.status.solved or closed.status is Status.OUT_OF_REACH
    np.testing.assert_allclose(closed.forces, F_closed, atol=1e-5 * np.abs(F_closed).max())


@pytest.mark.parametrize("name", [f"{kind}-{o}" for kind in ("min", "qp") for o in TORQUE_OBJECTIVES])
def test_forces_are_continuous_as_the_knee_straightens(name):
    """F(knee) -> F(0) as the knee angle goes to 0 (the minimiser is unique at 0 here):
    the distance shrinks with the angle, and is within 1e-5 of the forces' size at 1e-9
    rad (det J about 1e-9 of its bound: the last angle the singular test calls regular)."""
    at_zero = get_allocator(name).allocate(problem_with_knee(0.0, 4, mu=0.6))
    assert at_zero.status.solved
    size = np.abs(at_zero.forces).max()
    distances = []
    for knee in 10.0 ** -np.arange(1.0, 13.0):
        near = get_allocator(name).allocate(problem_with_knee(knee, 4, mu=0.6))
        assert near.status is at_zero.status
        distances.append(np.abs(near.forces - at_zero.forces).max() / size)
    assert distances[-1] <= 1e-6, distances
    assert max(distances[8:]) <= 1e-5, distances
    assert distances[4] <= 10 * distances[1] + 1e-9  # shrinking, not growing


@pytest.mark.parametrize("name", ["min-torque", "min-power", "min-joule"])
def test_a_batch_with_stretched_knees_equals_its_instants(name):
    problems = [problem_with_knee(knee, seed, legs=legs, mu=None) for seed, (knee, legs) in
                enumerate([(0.0, (1,)), (0.5, (1,)), (0.0, (0, 1, 2, 3)), (1e-12, (2,)), (0.0, (3,))])]
    batch = BatchProblem(np.array([p.feet for p in problems]), np.ones((5, 4), bool),
                         np.array([p.wrench for p in problems]),
                         jacobians=np.array([p.jacobians for p in problems]),
                         joint_rates=np.array([p.joint_rates for p in problems]),
                         free_torques=np.array([p.free_torques for p in problems]))
    together = get_allocator(name).allocate_batch(batch)
    for k, problem in enumerate(problems):
        alone = get_allocator(name).allocate(problem)
        assert together.status[k] is alone.status
        np.testing.assert_allclose(together.forces[k], alone.forces, rtol=1e-9, atol=1e-9)
    for k, instant in enumerate(batch.instants()):
        np.testing.assert_array_equal(instant.singular_legs(), problems[k].singular_legs())


@pytest.mark.parametrize("objective", TORQUE_OBJECTIVES)
def test_a_reused_allocator_after_a_stretched_knee_answers_as_a_fresh_one(objective):
    """The singular terms (the equality rows' penalty couples the feet) do not stay in the
    reused QP's buffers: the next, regular problem is solved as by a fresh allocator."""
    reused = get_allocator(f"qp-{objective}")
    for seed in range(4):
        for knee in (0.0, 1.0):
            problem = problem_with_knee(knee, seed)
            again, fresh = reused.allocate(problem), get_allocator(f"qp-{objective}").allocate(problem)
            assert again.status is fresh.status is Status.OPTIMAL, again.reason
            np.testing.assert_allclose(again.forces, fresh.forces,
                                       atol=1e-7 * np.abs(fresh.forces).max())
