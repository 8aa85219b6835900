"""The convex MPC (footforce.control.mpc) against references written here: the same
problem in cvxpy (its own dynamics, discretised by scipy's matrix exponential, its own
friction pyramid), the rigid body integrated by solve_ivp, qpsolvers on build_qp, fresh
against warm, infeasible horizons, bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from conftest import leg_jacobian, rz
from footforce.allocation import Status, available_solvers
from footforce.control import ConvexMPC, HorizonProblem
from footforce.control.mpc import predict
from footforce.control.mpc_reference import plan_horizon
from footforce.errors import NoSolution, ProblemError, SolverNotFound

cp = pytest.importorskip("cvxpy")

MASS = 12.0
INERTIA = np.array([[0.06, 0.002, -0.004], [0.002, 0.21, 0.001], [-0.004, 0.001, 0.23]])
HIPS = np.array([[0.19, 0.11, -0.3], [0.19, -0.11, -0.3], [-0.19, 0.11, -0.3],
                 [-0.19, -0.11, -0.3]])
N = 10
DT = 0.03
WEIGHTS = np.array([0.25, 0.25, 10.0, 2.0, 2.0, 50.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1])
ALPHA = 4e-5


def random_horizon(rng, *, contact=True):
    """The arrays of a random horizon: state, reference, schedule, feet and (``contact``)
    a per-step, per-foot contact model (mu, tilted normals, fz bounds)."""
    state = np.concatenate([rng.uniform(-0.1, 0.1, 2), rng.uniform(-math.pi, math.pi, 1),
                            rng.uniform(-0.2, 0.2, 2), rng.uniform(0.25, 0.35, 1),
                            rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.8, 0.8, 3)])
    reference = np.tile(state, (N, 1)) + rng.normal(0.0, 0.05, (N, 12))
    reference[:, 5] = 0.3
    reference[:, 9] += rng.uniform(-1.0, 1.0)
    reference[:, 2] = state[2] + rng.uniform(-0.5, 0.5) * DT * np.arange(1, N + 1)
    schedule = rng.random((N, 4)) < 0.6
    feet = HIPS + rng.uniform(-0.06, 0.06, (N, 4, 3))
    feet = np.einsum("ij,klj->kli", rz(state[2]), feet)  # world axes
    arrays = dict(state=state, reference=reference, schedule=schedule, feet=feet)
    if contact:
        tilt = rng.uniform(-0.3, 0.3, (N, 4, 2))
        normals = np.concatenate([tilt, np.ones((N, 4, 1))], axis=-1)
        normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
        arrays.update(mu=rng.uniform(0.3, 1.0, 4), normals=normals,
                      fz_min=rng.uniform(0.0, 5.0, (N, 4)),
                      fz_max=rng.uniform(40.0, 120.0, (N, 4)))
    return arrays


def step_model(yaw, feet, dt):
    """(A_d, B_d) of one step: the continuous yaw-linearised rigid body (Di Carlo eq. 16)
    discretised by the matrix exponential of [[A, B], [0, 0]] dt (zero-order hold)."""
    n = len(feet)
    A = np.zeros((13, 13))
    R = rz(yaw)
    A[0:3, 6:9] = R.T
    A[3:6, 9:12] = np.eye(3)
    A[11, 12] = 1.0
    B = np.zeros((13, 3 * n))
    inverse = R @ np.linalg.inv(INERTIA) @ R.T
    for i, r in enumerate(feet):
        cross = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        B[6:9, 3 * i:3 * i + 3] = inverse @ cross
        B[9:12, 3 * i:3 * i + 3] = np.eye(3) / MASS
    M = np.zeros((13 + 3 * n, 13 + 3 * n))
    M[:13, :13], M[:13, 13:] = A, B
    E = expm(M * dt)
    return E[:13, :13], E[:13, 13:]


def linearisation_yaws(state, reference):
    return np.concatenate(([state[2]], reference[:-1, 2]))


def cvxpy_plan(arrays, *, joule=None, torque_limits=None, cone="pyramid"):
    """The horizon's optimal plan (N, 4, 3) written from scratch in cvxpy (Clarabel at
    1e-10): the cost sum_k ||x_k - ref_k||_Q^2 + alpha sum J(F), J = ||F||^2 or, with
    ``joule`` = (jacobians, rotations, free torques, weights), the Joule loss; each
    stance foot's fz bounds on F . n and the pyramid on the tangents t1 (the world x
    projected), t2 = n x t1; optional |free - J^T R^T F| <= limits."""
    state, reference, schedule = arrays["state"], arrays["reference"], arrays["schedule"]
    feet = arrays["feet"]
    yaws = linearisation_yaws(state, reference)
    F = cp.Variable((N * 4, 3))
    x = np.append(state, -9.81)
    cost, constraints = 0, []
    mu = np.broadcast_to(arrays.get("mu", 0.6), (4,))
    normals = arrays.get("normals", np.broadcast_to([0.0, 0.0, 1.0], (N, 4, 3)))
    fz_min = np.broadcast_to(arrays.get("fz_min", 0.0), (N, 4))
    fz_max = np.broadcast_to(arrays.get("fz_max", np.inf), (N, 4))
    edge = mu / math.sqrt(2.0) if cone == "inner-pyramid" else mu
    for k in range(N):
        Ad, Bd = step_model(yaws[k], feet[k], DT)
        x = Ad @ x + Bd @ cp.vec(F[4 * k:4 * k + 4], order="C")
        error = x[:12] - reference[k]
        cost += cp.sum(cp.multiply(WEIGHTS, cp.square(error)))
        for i in range(4):
            f = F[4 * k + i]
            if not schedule[k, i]:
                constraints.append(f == 0)
                continue
            n = normals[k, i]
            t1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
            t1 /= np.linalg.norm(t1)
            t2 = np.cross(n, t1)
            constraints.append(f @ n >= fz_min[k, i])
            if cone == "cone":
                constraints.append(cp.norm(cp.hstack([f @ t1, f @ t2])) <= mu[i] * (f @ n))
            else:
                constraints += [cp.abs(f @ t1) <= edge[i] * (f @ n),
                                cp.abs(f @ t2) <= edge[i] * (f @ n)]
            if np.isfinite(fz_max[k, i]):
                constraints.append(f @ n <= fz_max[k, i])
            if joule is None:
                cost += ALPHA * cp.sum_squares(f)
            else:
                J, R, free, w = (a[k, i] for a in joule)
                tau = free - J.T @ R.T @ f
                cost += ALPHA * cp.sum(cp.multiply(w, cp.square(tau)))
                if torque_limits is not None:
                    constraints.append(cp.abs(tau) <= torque_limits[i])
    problem = cp.Problem(cp.Minimize(cost), constraints)
    problem.solve(solver="CLARABEL", tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert problem.status == "optimal", problem.status
    return F.value.reshape(N, 4, 3)


def controller(**options):
    return ConvexMPC(MASS, INERTIA, steps=N, dt=DT, weights=WEIGHTS, force_weight=ALPHA,
                     **options)


def relative_error(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


def solve(mpc, arrays):
    arrays = dict(arrays)
    return mpc.solve(arrays.pop("state"), arrays.pop("reference"), arrays.pop("schedule"),
                     arrays.pop("feet"), **arrays)


@pytest.mark.parametrize("seed", range(6))
def test_plan_matches_cvxpy(seed):
    """Random states, schedules and per-step, per-foot contact models: the MPC's plan is
    cvxpy's to 1e-6 relative, and OPTIMAL."""
    arrays = random_horizon(np.random.default_rng(seed))
    result = solve(controller(), arrays)
    assert result.status is Status.OPTIMAL, result.reason
    assert relative_error(result.plan, cvxpy_plan(arrays)) <= 1e-6
    np.testing.assert_array_equal(result.forces, result.plan[0])
    assert not result.plan[~arrays["schedule"]].any()


def test_inner_pyramid_default_contact_matches_cvxpy():
    """The default contact model (one mu, +z normals, fz >= 0) under the inner pyramid."""
    arrays = random_horizon(np.random.default_rng(11), contact=False)
    result = solve(controller(mu=0.6, cone="inner-pyramid"), arrays)
    assert result.status is Status.OPTIMAL, result.reason
    assert relative_error(result.plan, cvxpy_plan(arrays, cone="inner-pyramid")) <= 1e-6


def joule_legs(rng):
    """Per-cell Jacobians (eq. 9 at random bent knees), lateral rotations, free torques
    and Joule weights over (N, 4)."""
    q = np.stack([rng.uniform(-0.4, 0.4, (N, 4)), rng.uniform(-0.9, -0.4, (N, 4)),
                  rng.uniform(-1.8, -0.8, (N, 4))], axis=-1)
    jacobians = np.array([[leg_jacobian(q[k, i], a=(0.08, 0.2, 0.2)) for i in range(4)]
                          for k in range(N)])
    rotations = np.array([rz(math.pi / 2 if i % 2 == 0 else -math.pi / 2) for i in range(4)])
    free = rng.uniform(-0.5, 0.5, (N, 4, 3))
    weights = rng.uniform(0.5, 2.0, (N, 4, 3))
    return jacobians, rotations, free, weights


@pytest.mark.parametrize("limited", [False, True])
def test_joule_objective_matches_cvxpy(limited):
    """objective="joule": the force term is the motors' Joule loss of the full joint
    torques (a linear term from the free torques), with and without torque limits."""
    rng = np.random.default_rng(21 + limited)
    arrays = random_horizon(rng)
    J, R, free, w = joule_legs(rng)
    limits = np.full((4, 3), 12.0) if limited else None
    legs = dict(jacobians=J, rotations=R, free_torques=free, joule_weights=w)
    if limited:
        legs["torque_limits"] = limits
    result = solve(controller(objective="joule"), {**arrays, **legs})
    assert result.status is Status.OPTIMAL, result.reason
    expected = cvxpy_plan(arrays, joule=(J, np.broadcast_to(R, (N, 4, 3, 3)), free, w),
                          torque_limits=limits)
    assert relative_error(result.plan, expected) <= 1e-6


@pytest.mark.parametrize("backend", [None, "clarabel", "daqp", "quadprog"])
def test_exact_cone_matches_cvxpy(backend):
    """cone="cone": the exact Coulomb cone at every stance cell, as a second-order cone on
    qoco (the default for it) and clarabel, by tangent planes on daqp and quadprog; the
    plan is cvxpy's SOCP to 1e-5 relative, inside every cell's cone. build_qp refuses it."""
    arrays = random_horizon(np.random.default_rng(31))
    arrays["mu"] = np.full(4, 0.35)  # friction binds
    mpc = controller(cone="cone", solver=backend)
    result = solve(mpc, arrays)
    assert result.status is Status.OPTIMAL, result.reason
    assert relative_error(result.plan, cvxpy_plan(arrays, cone="cone")) <= 1e-5
    with pytest.raises(ProblemError, match="second-order cone program"):
        mpc.build_qp(result.problem)


@pytest.mark.parametrize("backend", ["osqp", "proxqp"])
def test_exact_cone_on_first_order_backends_answers_or_says_why(backend):
    """On osqp and proxqp the tangent planes may stop short (their iteration limits) or
    land a little off the cone's optimum: OPTIMAL within 1e-3 of cvxpy, or a failure
    status with a reason and zero forces."""
    if backend not in available_solvers():
        pytest.skip(f"{backend} not installed")
    arrays = random_horizon(np.random.default_rng(31))
    arrays["mu"] = np.full(4, 0.35)
    result = solve(controller(cone="cone", solver=backend), arrays)
    if result.status is Status.OPTIMAL:
        assert relative_error(result.plan, cvxpy_plan(arrays, cone="cone")) <= 1e-3
    else:
        assert result.reason and not result.plan.any()


def test_prediction_is_the_linearised_model_integrated():
    """Each predicted state is the continuous yaw-linearised model integrated by solve_ivp
    over its step under the plan's forces (held): the discretisation is exact."""
    arrays = random_horizon(np.random.default_rng(3))
    result = solve(controller(), arrays)
    yaws = linearisation_yaws(arrays["state"], arrays["reference"])
    x = np.append(arrays["state"], -9.81)
    for k in range(N):
        R = rz(yaws[k])
        forces, feet = result.plan[k], arrays["feet"][k]

        def rates(t, y):
            out = np.zeros(13)
            out[0:3] = R.T @ y[6:9]
            out[3:6] = y[9:12]
            out[6:9] = R @ np.linalg.solve(INERTIA, R.T @ np.cross(feet, forces).sum(axis=0))
            out[9:12] = forces.sum(axis=0) / MASS + np.array([0.0, 0.0, y[12]])
            return out

        x = solve_ivp(rates, (0.0, DT), x, rtol=1e-12, atol=1e-12).y[:, -1]
        np.testing.assert_allclose(result.states[k + 1], x[:12], rtol=0, atol=1e-9)


def rigid_body(state, forces, feet, dt, tolerance=1e-12):
    """The nonlinear single rigid body over dt: Z-Y-X Euler angles (their rates from the
    world angular velocity), I_w = R I R^T, the gyroscopic term; forces and feet
    (relative to the centre of mass) held."""
    def rates(t, y):
        roll, pitch, yaw = y[:3]
        Rz, Ry = rz(yaw), np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0],
                                    [-math.sin(pitch), 0, math.cos(pitch)]])
        Rx = np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)],
                       [0, math.sin(roll), math.cos(roll)]])
        E = np.column_stack([Rz @ Ry @ [1.0, 0, 0], Rz @ [0, 1.0, 0], [0, 0, 1.0]])
        Iw = (Rz @ Ry @ Rx) @ INERTIA @ (Rz @ Ry @ Rx).T
        w = y[6:9]
        out = np.empty(12)
        out[:3] = np.linalg.solve(E, w)
        out[3:6] = y[9:12]
        out[6:9] = np.linalg.solve(Iw, np.cross(feet, forces).sum(axis=0) - np.cross(w, Iw @ w))
        out[9:12] = forces.sum(axis=0) / MASS - [0.0, 0.0, 9.81]
        return out

    return solve_ivp(rates, (0.0, dt), state, rtol=tolerance, atol=tolerance).y[:, -1]


def test_prediction_against_the_rigid_body_is_third_order():
    """From a level trunk at rest in rotation (the linearisation's point), the predicted
    state after one step under a plan's first forces differs from the nonlinear rigid
    body's by O(dt^3): the same forces over half the step give about an eighth of the
    error (the model drops only terms of the attitude and rate it gains). The error is
    small beside the step's change of state."""
    arrays = random_horizon(np.random.default_rng(5))
    arrays["state"][[0, 1, 6, 7, 8]] = 0.0
    plan = solve(controller(), arrays).plan
    errors = []
    for dt in (DT, DT / 2, DT / 4):
        problem = ConvexMPC(MASS, INERTIA, steps=N, dt=dt).horizon(
            arrays["state"], arrays["reference"], arrays["schedule"], arrays["feet"])
        predicted = predict(problem, plan)[1]
        exact = rigid_body(arrays["state"], plan[0], arrays["feet"][0], dt)
        errors.append(np.abs(predicted - exact).max())
        assert np.abs(predicted - arrays["state"]).max() > 30.0 * errors[-1]
    ratios = np.array(errors[:-1]) / errors[1:]
    assert (ratios > 7.0).all() and (ratios < 9.0).all(), (errors, ratios)


@pytest.mark.filterwarnings("ignore:Converted matrix")  # qpsolvers' note: dense to sparse
@pytest.mark.parametrize("backend", ["quadprog", "clarabel"])
def test_build_qp_solved_by_qpsolvers(backend):
    """build_qp() solved by qpsolvers gives the MPC's own forces over the stance cells."""
    import qpsolvers

    arrays = random_horizon(np.random.default_rng(8))
    mpc = controller()
    result = solve(mpc, arrays)
    qp = mpc.build_qp(result.problem)
    tight = (dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
             if backend == "clarabel" else {})
    x = qpsolvers.solve_problem(qp, solver=backend, **tight).x
    cells = np.argwhere(arrays["schedule"])
    assert relative_error(x.reshape(-1, 3), result.plan[cells[:, 0], cells[:, 1]]) <= 1e-6


#: the allocators' QP backends (highs is left out: its answers to these horizons miss the
#: certificate's stationarity by a little, so they come back INACCURATE -- reported, not
#: hidden; docs/mpc.md)
BACKENDS = [name for name in ("osqp", "clarabel", "proxqp", "qoco", "quadprog")
            if name in available_solvers()]


@pytest.mark.parametrize("backend", BACKENDS)
def test_backends_agree(backend):
    """Every backend gives the plan written from scratch in cvxpy (to its certificate's tolerance)."""
    arrays = random_horizon(np.random.default_rng(13))
    result = solve(controller(solver=backend), arrays)
    assert result.status is Status.OPTIMAL, result.reason
    assert result.solver == backend
    assert relative_error(result.plan, cvxpy_plan(arrays)) <= 1e-5


@pytest.mark.skipif("highs" not in available_solvers(), reason="highspy not installed")
def test_highs_answers_or_says_why():
    """HiGHS' answers to the horizons may miss the certificate (stationarity just past
    1e-6): then they are INACCURATE with a reason and zero forces, never wrong OPTIMAL
    ones."""
    for seed in range(3):
        arrays = random_horizon(np.random.default_rng(seed))
        result = solve(controller(solver="highs"), arrays)
        if result.status is Status.OPTIMAL:
            assert relative_error(result.plan, cvxpy_plan(arrays)) <= 1e-5
        else:
            assert result.status is Status.INACCURATE and "optimality check" in result.reason
            assert not result.plan.any()


def walk(seed, steps=8):
    """A trot-like sequence of horizons: each the last one moved by one step."""
    rng = np.random.default_rng(seed)
    base = random_horizon(rng, contact=False)
    phase = (np.arange(N + steps)[:, None] + np.array([0, 5, 5, 0])) % 10 < 5
    sequence = []
    for s in range(steps):
        arrays = dict(base, schedule=phase[s:s + N])
        arrays["state"] = base["state"] + rng.normal(0.0, 0.01, 12)
        sequence.append(arrays)
    return sequence


def test_warm_equals_fresh():
    """A controller warm-started from its previous plan (shifted by one step) answers as a
    fresh controller does, solve after solve; the warm path is taken."""
    warm = controller(mu=0.35, fz_max=60.0)
    for arrays in walk(17):
        result = solve(warm, arrays)
        fresh = solve(controller(mu=0.35, fz_max=60.0), arrays)
        assert result.status is fresh.status is Status.OPTIMAL
        assert relative_error(result.plan, fresh.plan) <= 1e-9
        assert warm._warm.shifted(arrays["schedule"]) is not None
    warm.reset()
    assert warm._warm.shifted(arrays["schedule"]) is None


def infeasible_horizon(rng):
    """A horizon whose torque limits no force within fz_max meets on one stance cell:
    |free - J^T F| <= 1 N m with free = 100 N m and J = 0.2 I needs fz ~ 500 N > 200 N."""
    arrays = random_horizon(rng, contact=False)
    arrays["schedule"][:] = True
    jacobians = np.broadcast_to(np.eye(3) * 0.2, (N, 4, 3, 3)).copy()
    free = np.zeros((N, 4, 3))
    free[4, 2, 2] = 100.0
    return dict(arrays, jacobians=jacobians, free_torques=free, torque_limits=1.0,
                fz_max=200.0)


def test_infeasible_horizon_is_reported(tmp_path):
    """An infeasible horizon is INFEASIBLE with a reason and zero forces -- not hidden --;
    saved and loaded it is the same problem and fails the same way; fallback="previous"
    gives the last plan's next step, fallback="raise" raises NoSolution."""
    rng = np.random.default_rng(4)
    arrays = infeasible_horizon(rng)
    result = solve(controller(), arrays)
    assert result.status is Status.INFEASIBLE
    assert "infeasible" in result.reason and "HorizonProblem.load" in result.reason
    assert not result.forces.any() and not result.status.ok

    path = tmp_path / "failed.npz"
    result.problem.save(path)
    loaded = HorizonProblem.load(path)
    for name in ("state", "reference", "schedule", "feet", "inertia", "jacobians",
                 "free_torques", "torque_limits", "rotations"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(result.problem, name))
    assert (loaded.mass, loaded.dt, loaded.fz_max, loaded.mu) == (MASS, DT, 200.0, 0.6)
    assert controller().solve_problem(loaded).status is Status.INFEASIBLE

    mpc = controller(fallback="previous")
    feasible = dict(arrays, free_torques=np.zeros((N, 4, 3)))
    good = solve(mpc, feasible)
    assert good.status is Status.OPTIMAL, good.reason
    fallen = solve(mpc, arrays)
    assert fallen.status is Status.FALLBACK_PREVIOUS
    assert fallen.fallback_from is Status.INFEASIBLE
    np.testing.assert_array_equal(fallen.forces, good.plan[1])
    again = solve(mpc, arrays)  # a further failure: one step further along the old plan
    assert again.status is Status.FALLBACK_PREVIOUS
    np.testing.assert_array_equal(again.forces, good.plan[2])
    with pytest.raises(NoSolution, match="infeasible"):
        solve(controller(fallback="raise"), arrays)


def test_flight_is_ballistic():
    """No foot on the ground over the horizon: no forces, the trunk falls freely."""
    arrays = random_horizon(np.random.default_rng(6), contact=False)
    arrays["schedule"][:] = False
    result = solve(controller(), arrays)
    assert result.status is Status.OPTIMAL and not result.plan.any()
    t = DT * np.arange(N + 1)
    x0 = arrays["state"]
    np.testing.assert_allclose(result.states[:, 5], x0[5] + x0[11] * t - 9.81 * t ** 2 / 2,
                               atol=1e-12)
    with pytest.raises(ProblemError, match="no QP"):
        controller().build_qp(result.problem)


@pytest.mark.parametrize("change, message", [
    (dict(mass=-1.0), "mass must be a finite number > 0, got -1.0"),
    (dict(inertia=[[1, 2, 0], [0, 1, 0], [0, 0, 1]]), "inertia must be symmetric"),
    (dict(inertia=-np.eye(3)), "inertia must be positive definite"),
    (dict(schedule=np.ones((N, 4))), "schedule must be a bool array"),
    (dict(reference=np.zeros((N + 1, 12))), r"reference has shape \(11, 12\)"),
    (dict(state=[np.nan] + [0.0] * 11), r"state is not finite at index \(0,\)"),
    (dict(feet=np.zeros((N, 3, 3))), r"feet has shape \(10, 3, 3\)"),
    (dict(mu=-0.5), "mu must be a finite number > 0"),
    (dict(fz_min=[5.0, 0, 0, 0], fz_max=2.0), "fz_min = 5 N is above fz_max = 2 N"),
    (dict(normals=[0.0, 0.0, 2.0]), "normals must be unit vectors"),
])
def test_bad_horizon_inputs_name_the_value(change, message):
    arrays = dict(random_horizon(np.random.default_rng(0), contact=False), **change)
    mpc = controller()
    if "mass" in arrays or "inertia" in arrays:
        robot = dict(mass=arrays.pop("mass", MASS), inertia=arrays.pop("inertia", INERTIA))
        with pytest.raises(ProblemError, match=message):
            ConvexMPC(**robot, steps=N, dt=DT)
        return
    with pytest.raises(ProblemError, match=message):
        solve(mpc, arrays)


def test_bad_controller_options_name_the_value():
    with pytest.raises(ProblemError, match="steps must be an integer >= 1, got 0"):
        ConvexMPC(MASS, INERTIA, steps=0)
    with pytest.raises(ProblemError, match=r"weights must be >= 0, got -1.0 at index \(3,\)"):
        ConvexMPC(MASS, INERTIA, weights=[1.0] * 3 + [-1.0] + [1.0] * 8)
    with pytest.raises(ProblemError, match="force_weight must be a finite number > 0"):
        ConvexMPC(MASS, INERTIA, force_weight=0.0)
    with pytest.raises(ProblemError, match="fallback must be one of"):
        ConvexMPC(MASS, INERTIA, fallback="soft")
    with pytest.raises(ProblemError, match="cone must be one of"):
        ConvexMPC(MASS, INERTIA, cone="exact")
    with pytest.raises(SolverNotFound, match="nope"):
        ConvexMPC(MASS, INERTIA, solver="nope")
    mpc = ConvexMPC(MASS, INERTIA, steps=N)
    arrays = random_horizon(np.random.default_rng(0), contact=False)
    with pytest.raises(ProblemError, match="schedule has 4 steps; this controller's horizon "
                                           "is steps = 10"):
        mpc.solve(arrays["state"], arrays["reference"][:4], arrays["schedule"][:4],
                  arrays["feet"][:4])
    with pytest.raises(ProblemError, match="mpc-joule needs jacobians; the horizon has none"):
        solve(controller(objective="joule"), arrays)
    with pytest.raises(ProblemError, match="solves a HorizonProblem, got dict"):
        mpc.solve_problem(arrays)


def test_defaults():
    """dt_mpc: one 16th of the gait cycle where given, else 0.03 s; the contact model's
    defaults may be per foot (the constructor's are a solve's, validated there)."""
    assert ConvexMPC(MASS, INERTIA).dt == 0.03
    assert ConvexMPC(MASS, INERTIA, cycle_time=0.5).dt == 0.5 / 16
    arrays = random_horizon(np.random.default_rng(9))
    per_foot = {name: arrays.pop(name) for name in ("mu", "normals", "fz_min", "fz_max")}
    result = solve(controller(**per_foot), arrays)
    assert result.status is Status.OPTIMAL, result.reason
    assert relative_error(result.plan, cvxpy_plan({**arrays, **per_foot})) <= 1e-6


def test_plan_horizon_reads_the_plan_across_cycles():
    """The horizon from a plan of one cycle (8 samples of a 0.5 s cycle, the trunk at
    0.4 m/s): each step's end reads the sample holding it, a later cycle moved on by the
    cycle's progress; the schedule and feet are read at the steps' middles, the feet
    relative to the centre of mass."""
    T, cycle, v = 8, 0.5, np.array([0.4, 0.0, 0.0])
    t = (np.arange(T) + 0.5) * cycle / T
    position = np.outer(t, v) + [0.0, 0.0, 0.3]
    velocity = np.tile(v, (T, 1))
    stance = (np.arange(T)[:, None] + np.array([0, 4, 4, 0])) % 8 < 4
    feet = HIPS + np.arange(T)[:, None, None] * [0.01, 0.0, 0.0]
    offset = np.array([0.02, 0.0, -0.01])
    reference, schedule, relative = plan_horizon(
        0.40625, 4, 0.0625, position, velocity, stance, feet, cycle_time=cycle,
        com_offset=offset)
    ends, cycles = np.array([7, 0, 1, 2]), np.array([0, 1, 1, 1])
    np.testing.assert_allclose(reference[:, 3:6], position[ends] + np.outer(cycles, v * cycle)
                               + offset)
    np.testing.assert_allclose(reference[:, 9:12], velocity[ends])
    assert not reference[:, [0, 1, 2, 6, 7, 8]].any()
    middles = np.array([7, 0, 1, 2])  # 0.4375, 0.5 (the next cycle), 0.5625, 0.625: exact
    np.testing.assert_array_equal(schedule, stance[middles])
    np.testing.assert_allclose(relative, feet[middles] - offset)
    result = controller().solve(np.concatenate([np.zeros(5), [0.3], np.zeros(3), v]),
                                np.resize(reference, (N, 12)), np.resize(schedule, (N, 4)),
                                np.resize(relative, (N, 4, 3)))
    assert result.status is Status.OPTIMAL, result.reason
    with pytest.raises(ProblemError, match="stance must be a bool array of shape"):
        plan_horizon(0.0, 4, 0.0625, position, velocity, stance.astype(int), feet,
                     cycle_time=cycle)


@pytest.mark.filterwarnings("ignore::footforce.dynamics.PhysicalConsistencyWarning")
def test_a_planned_walk_is_carried():
    """The paper robot's planned walk (footforce.dynamics.walk) through plan_horizon: from
    the planned state the first step's forces carry the weight and push no way sideways
    (the plan is level, at constant speed), on the plan's stance feet only."""
    from footforce import dynamics

    config = dynamics.load_config("paper")
    trajectory = dynamics.walk(config)
    mass = config.robot.total_mass
    mpc = ConvexMPC(mass, np.diag([0.01, 0.03, 0.035]), cycle_time=trajectory.cycle_time)
    reference, schedule, feet = plan_horizon(
        0.0, mpc.steps, mpc.dt, trajectory.base_position, trajectory.base_velocity,
        trajectory.stance, trajectory.feet, cycle_time=trajectory.cycle_time)
    state = np.concatenate([np.zeros(3), trajectory.base_position[0], np.zeros(3),
                            trajectory.base_velocity[0]])
    result = mpc.solve(state, reference, schedule, feet)
    assert result.status is Status.OPTIMAL, result.reason
    total = result.forces.sum(axis=0)
    assert abs(total[2] - mass * 9.81) <= 1e-3 * mass * 9.81
    assert np.abs(total[:2]).max() <= 1e-3
    assert not result.forces[~schedule[0]].any()


def test_closed_loop_settles_a_standing_trunk():
    """The MPC in a loop on the nonlinear rigid body: four feet fixed in the world, the
    trunk started tilted, low and drifting; re-solved each step with the feet measured
    relative to the centre of mass, its first forces applied for the step. With the xy
    position and velocity weights 5x MIT's the trunk settles on the reference, its height
    within 1 cm above it (the plan's last steps sink: the end of the horizon). With MIT's
    own it drifts sideways: the cheapest balance of an off-centre centre of mass under
    ||F||^2 is lateral friction, which pushes it further off (docs/mpc.md)."""
    world_feet = HIPS.copy()
    world_feet[:, 2] = 0.0
    reference_state = np.zeros(12)
    reference_state[5] = 0.3
    schedule = np.ones((N, 4), bool)
    finals = []
    for scale in (5.0, 1.0):
        weights = WEIGHTS * np.where(np.isin(np.arange(12), [3, 4, 9, 10]), scale, 1.0)
        mpc = ConvexMPC(MASS, INERTIA, steps=N, dt=DT, weights=weights, force_weight=ALPHA,
                        fz_max=150.0)
        x = reference_state.copy()
        x[[0, 1, 2, 5, 9, 10]] = [0.1, -0.08, 0.05, 0.27, 0.2, -0.1]
        for _ in range(60):
            feet = np.broadcast_to(world_feet - x[3:6], (N, 4, 3))
            result = mpc.solve(x, np.tile(reference_state, (N, 1)), schedule, feet)
            assert result.status is Status.OPTIMAL, result.reason
            x = rigid_body(x, result.forces, world_feet - x[3:6], DT, tolerance=1e-8)
        finals.append(x)
    settled, drifted = finals
    assert np.abs(settled[[0, 1, 2, 3, 4]]).max() < 5e-3, settled  # attitude, x, y
    assert 0.0 < settled[5] - 0.3 < 0.01, settled                    # height [m]
    assert np.abs(settled[6:12]).max() < 5e-3, settled               # rates
    assert abs(drifted[4]) > 0.1, drifted                            # MIT's: y drifts off
