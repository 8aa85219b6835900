"""Per-foot normal-force bounds (issue 12, item 5's prerequisite: a load ramp bounds ONE
foot's normal force while the others keep theirs): every reader honours each foot's own
fz_min, fz_max -- the QP allocators and min-abs-power against cvxpy, the admissibility
grade and its reason, the violation measures, save/load, a batch's per-leg and
per-instant forms -- and a cached QP never keeps another problem's bounds."""

import math
import re

import cvxpy as cp
import numpy as np
import pytest

from footforce.allocation import AllocationProblem, BatchProblem, Status, get_allocator
from footforce.allocation.admissible import violation
from footforce.errors import ProblemError
from footforce_testing.statics import C_of

#: |F - F_cvxpy|_inf tolerance [N] per backend (problems of ~15 N)
FORCE_TOL = {"daqp": 1e-6, "clarabel": 1e-5}


def cvxpy_forces(problem, objective):
    """min ||F||^2 (force) or ||J^T R^T F||^2 (torque) s.t. C F = W, the friction pyramid
    and fz_min,i <= fz_i <= fz_max,i foot by foot, in cvxpy + Clarabel: forces (n, 3)."""
    n = problem.n_feet
    F = cp.Variable((n, 3))
    cons = [C_of(problem.feet) @ cp.reshape(F, 3 * n, order="C") == problem.wrench]
    cons += bound_constraints(problem, F[:, 2])
    cons += [cp.abs(F[:, 0]) <= problem.mu * F[:, 2], cp.abs(F[:, 1]) <= problem.mu * F[:, 2]]
    if objective == "force":
        cost = cp.sum_squares(F)
    else:
        cost = sum(cp.sum_squares(problem.jacobians[i].T @ problem.rotations[i].T @ F[i])
                   for i in range(n))
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    assert prob.status == "optimal", prob.status
    return F.value


def cvxpy_power(problem):
    """min sum_j |qd_j tau_j| (full torque) under the same constraints, in cvxpy +
    Clarabel, solved with F in units of |W|_inf and the cost over |W| |qd| |J| [W]."""
    n = problem.n_feet
    s = np.abs(problem.wrench).max()
    rate, jac = np.abs(problem.joint_rates).max(), np.abs(problem.jacobians).max()
    G = cp.Variable((n, 3))  # F = s G
    cons = [C_of(problem.feet) @ cp.reshape(G, 3 * n, order="C") == problem.wrench / s]
    cons += bound_constraints(problem, G[:, 2], scale=s)
    cons += [cp.abs(G[:, 0]) <= problem.mu * G[:, 2], cp.abs(G[:, 1]) <= problem.mu * G[:, 2]]
    tau = [problem.free_torques[i] / (s * jac)
           - (problem.jacobians[i].T / jac) @ problem.rotations[i].T @ G[i] for i in range(n)]
    cost = sum(cp.sum(cp.abs(cp.multiply(problem.joint_rates[i] / rate, tau[i])))
               for i in range(n))
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    assert prob.status == "optimal", prob.status
    return prob.value * s * jac * rate


def bound_constraints(problem, fz, scale=1.0):
    """fz_min,i <= fz_i <= fz_max,i for each foot i (the finite upper bounds only)."""
    low = np.broadcast_to(problem.fz_min, (problem.n_feet,))
    high = np.broadcast_to(problem.fz_max, (problem.n_feet,))
    cons = [fz >= low / scale]
    cons += [fz[i] <= high[i] / scale for i in range(problem.n_feet) if math.isfinite(high[i])]
    return cons


def bounded_instant(make_instant, seed, objective="force", capped=0):
    """A 4-foot instant (mu = 0.6) with a bound on each of two feet: foot ``capped``'s
    fz_max at 0.8 and foot 3's fz_min at 1.25 of the normal forces ``objective``'s QP
    gives without bounds; the other feet unbounded (fz_min = 0, fz_max = inf)."""
    arrays = make_instant(np.random.default_rng(seed), 4)
    free = get_allocator(f"qp-{objective}").allocate(AllocationProblem(**arrays, mu=0.6))
    fz = free.forces[:, 2]
    fz_min = np.array([0.0, 0.0, 0.0, 1.25 * fz[3]])
    fz_max = np.full(4, math.inf)
    fz_max[capped] = 0.8 * fz[capped]
    return AllocationProblem(**arrays, mu=0.6, fz_min=fz_min, fz_max=fz_max)


def test_per_foot_bounds_are_stored_per_foot_and_scalars_stay_scalar(make_instant):
    arrays = make_instant(np.random.default_rng(0), 4)
    problem = AllocationProblem(**arrays, fz_min=[0, 1, 2, 3], fz_max=np.int64(50))
    assert problem.fz_min.dtype == np.float64 and problem.fz_min.shape == (4,)
    assert not problem.fz_min.flags.writeable
    assert type(problem.fz_max) is float and problem.fz_max == 50.0
    assert problem.structure.fz_min == (0.0, 1.0, 2.0, 3.0) and problem.structure.fz_max == 50.0
    scalar = AllocationProblem(**arrays, fz_min=np.float32(1.0), fz_max=np.array(9.0))
    assert type(scalar.fz_min) is float and type(scalar.fz_max) is float


@pytest.mark.parametrize("solver", ["daqp", "clarabel"])
@pytest.mark.parametrize("objective", ["force", "torque"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_qp_allocators_honour_each_foots_bounds(make_instant, solver, objective, seed):
    problem = bounded_instant(make_instant, seed, objective)
    allocation = get_allocator(f"qp-{objective}", solver=solver).allocate(problem)
    assert allocation.status is Status.OPTIMAL, allocation.reason
    expected = cvxpy_forces(problem, objective)
    assert np.abs(allocation.forces - expected).max() <= FORCE_TOL[solver]
    # foot 3's floor binds (foot 0's cap then holds with room: the diagonal foot 3 takes
    # load off it), and a floor of 1.25 fz_3 on every foot could not be met
    assert expected[3, 2] == pytest.approx(problem.fz_min[3], abs=1e-6)
    assert expected[0, 2] <= problem.fz_max[0]
    assert 4 * problem.fz_min[3] > problem.wrench[2]


@pytest.mark.parametrize("seed", [1, 3, 5, 6])
def test_min_abs_power_honours_each_foots_bounds(make_instant, seed):
    problem = bounded_instant(make_instant, seed, capped=1)
    allocation = get_allocator("min-abs-power").allocate(problem)
    assert allocation.status is Status.OPTIMAL, allocation.reason
    reference = cvxpy_power(problem)
    assert allocation.stance_power() == pytest.approx(reference, rel=1e-6, abs=1e-9)
    assert allocation.unilateral_violation() <= 1e-7 * problem.scale
    assert allocation.forces[1, 2] <= problem.fz_max[1] + 1e-7 * problem.scale
    assert allocation.forces[3, 2] >= problem.fz_min[3] - 1e-7 * problem.scale
    unbounded = AllocationProblem(**{name: getattr(problem, name) for name in (
        "feet", "wrench", "jacobians", "rotations", "joint_rates", "free_torques", "mu")})
    assert reference > get_allocator("min-abs-power").allocate(unbounded).stance_power() + 1e-4


def instant_without(make_instant, seed, foot):
    """The arrays of a 4-foot instant whose wrench the feet other than ``foot`` can supply:
    the wrench of 5 N normal forces on them (tangential ones inside the mu = 0.3 pyramid)
    and none on ``foot``."""
    arrays = make_instant(np.random.default_rng(seed), 4)
    rng = np.random.default_rng(seed + 100)
    forces = np.column_stack([rng.uniform(-0.3, 0.3, (4, 2)) * 5.0, np.full(4, 5.0)])
    forces[foot] = 0.0
    arrays["wrench"] = C_of(arrays["feet"]) @ forces.ravel()
    return arrays


def unloaded_foot_instant(make_instant, seed):
    """An instant of :func:`instant_without` foot 2, foot 2 bounded to carry nothing
    (fz_min = fz_max = 0), mu = 0.6; the others keep fz_min = 0.5 N."""
    return AllocationProblem(**instant_without(make_instant, seed, 2), mu=0.6,
                             fz_min=[0.5, 0.5, 0.0, 0.5], fz_max=[np.inf, np.inf, 0.0, np.inf])


@pytest.mark.parametrize("name", ["qp-force", "qp-torque", "qp-power", "min-abs-power"])
def test_a_foot_with_fz_max_zero_carries_nothing(make_instant, name):
    for seed in range(3):
        problem = unloaded_foot_instant(make_instant, seed)
        allocation = get_allocator(name).allocate(problem)
        assert allocation.status is Status.OPTIMAL, allocation.reason
        assert np.abs(allocation.forces[2]).max() <= 1e-7 * problem.scale
        assert allocation.wrench_residual() <= 1e-6 * problem.scale
        assert (allocation.forces[[0, 1, 3], 2] >= 0.5 - 1e-7).all()


def test_the_grade_names_the_foot_and_its_own_bound(make_instant):
    arrays = make_instant(np.random.default_rng(5), 4)
    fz = get_allocator("min-force").allocate(AllocationProblem(**arrays)).forces[:, 2]
    # every foot's cap above its force but foot 2's; foot 1's floor above its force
    fz_max = fz * 2.0
    fz_max[2] = fz[2] - 0.25
    fz_min = np.zeros(4)
    fz_min[1] = fz[1] + 0.1
    problem = AllocationProblem(**arrays, fz_min=fz_min, fz_max=fz_max)
    allocation = get_allocator("min-force").allocate(problem)
    assert allocation.status is Status.INADMISSIBLE
    assert allocation.reason == (f"fz = {fz[2]:.4g} N on foot 2 is above fz_max = "
                                 f"{fz_max[2]:g} N; 2 of 4 feet break a constraint")
    assert allocation.unilateral_violation() == pytest.approx(0.25, abs=1e-12)
    low = AllocationProblem(**arrays, fz_min=fz_min, fz_max=fz * 2.0)
    assert violation(low, allocation.forces) == (
        f"fz = {fz[1]:.4g} N on foot 1 is below fz_min = {fz_min[1]:g} N; "
        "1 of 4 feet break a constraint")
    assert not allocation.is_feasible()


def walk_batch(make_instant, N=12):
    """N instants of 4 legs (random stance of 2 to 4 legs, each instant's arrays from
    :func:`make_instant`), mu = 0.6, as a dict of BatchProblem arrays."""
    rng = np.random.default_rng(9)
    parts = [make_instant(rng, 4) for _ in range(N)]
    arrays = {name: np.array([p[name] for p in parts]) for name in parts[0]}
    stance = np.ones((N, 4), dtype=bool)
    for k in range(N):
        stance[k, rng.choice(4, int(rng.integers(0, 3)), replace=False)] = False
    for k in range(N):  # the swing legs' share of the wrench goes: W from the stance feet
        fz = np.where(stance[k], 14.6 / stance[k].sum(), 0.0)
        forces = np.column_stack([rng.uniform(-0.2, 0.2, (4, 2)) * fz[:, None], fz])
        arrays["wrench"][k] = C_of(arrays["feet"][k]) @ forces.ravel()
    return dict(arrays, stance=stance, mu=0.6)


@pytest.mark.parametrize("form", ["per leg", "per instant"])
@pytest.mark.parametrize("name", ["qp-force", "qp-torque", "min-abs-power", "min-force"])
def test_batch_bounds_equal_the_per_problem_ones(make_instant, form, name):
    arrays = walk_batch(make_instant)
    N, L = arrays["stance"].shape
    if form == "per leg":
        fz_min, fz_max = np.array([0.5, 3.0, 0.0, 1.0]), np.array([6.0, np.inf, 5.0, 9.0])
        per_cell_min, per_cell_max = np.tile(fz_min, (N, 1)), np.tile(fz_max, (N, 1))
    else:
        rng = np.random.default_rng(4)
        fz_min = per_cell_min = rng.uniform(0.0, 3.0, (N, L))
        fz_max = per_cell_max = per_cell_min + rng.uniform(2.0, 8.0, (N, L))
        fz_max[rng.random((N, L)) < 0.3] = np.inf
    batch = BatchProblem(**arrays, fz_min=fz_min, fz_max=fz_max)
    instants = batch.instants()
    allocator = get_allocator(name)
    singles = []
    for k in range(N):
        s = arrays["stance"][k]
        single = AllocationProblem(
            feet=arrays["feet"][k, s], wrench=arrays["wrench"][k], mu=0.6,
            jacobians=arrays["jacobians"][k, s], rotations=arrays["rotations"][k, s],
            joint_rates=arrays["joint_rates"][k, s], free_torques=arrays["free_torques"][k, s],
            fz_min=per_cell_min[k, s], fz_max=per_cell_max[k, s])
        for gathered in (instants[k], batch.instant(k)):
            assert gathered.structure == single.structure
            np.testing.assert_array_equal(gathered.fz_min, single.fz_min)
            np.testing.assert_array_equal(gathered.fz_max, single.fz_max)
        singles.append(allocator.allocate(single))
    result = allocator.allocate_batch(batch)
    assert list(result.status) == [a.status for a in singles]
    # a batch's reasons name feet by leg, a problem's by stance index
    assert result.reason == [re.sub(r"on foot (\d)", lambda m: f"on foot {legs[int(m[1])]}",
                                    a.reason)
                             for a, legs in zip(singles, map(np.flatnonzero, arrays["stance"]))]
    for k, allocation in enumerate(singles):
        np.testing.assert_allclose(result.forces[k, arrays["stance"][k]], allocation.forces,
                                   rtol=0, atol=1e-12)
    assert {Status.OPTIMAL, Status.INADMISSIBLE, Status.INFEASIBLE} & set(result.status)


def test_a_batch_with_one_bound_per_instant_and_leg_is_graded_per_cell(make_instant):
    arrays = walk_batch(make_instant)
    N, L = arrays["stance"].shape
    forces = get_allocator("min-force").allocate_batch(BatchProblem(**arrays)).forces
    k, leg = 3, int(np.flatnonzero(arrays["stance"][3])[-1])
    fz_max = np.full((N, L), np.inf)
    fz_max[k, leg] = forces[k, leg, 2] - 0.5  # only this cell's cap is below its force
    result = get_allocator("min-force").allocate_batch(BatchProblem(**arrays, fz_max=fz_max))
    assert [i for i, s in enumerate(result.status) if s is not Status.OPTIMAL] == [k]
    assert result.reason[k].startswith(
        f"fz = {forces[k, leg, 2]:.4g} N on foot {leg} is above fz_max = {fz_max[k, leg]:g} N")


@pytest.mark.parametrize("kind", ["problem", "batch"])
def test_per_foot_bounds_round_trip(make_instant, tmp_path, kind):
    if kind == "problem":
        arrays = dict(make_instant(np.random.default_rng(6), 4), mu=0.6)
        fz_min, fz_max = [0.5, 0.0, 1.0, 2.0], [9.0, np.inf, 7.0, 8.0]
        cls = AllocationProblem
    else:
        arrays, fz_min, fz_max = walk_batch(make_instant), [0.5, 0.0, 1.0, 2.0], 9.0
        cls = BatchProblem
    problem = cls(**arrays, fz_min=fz_min, fz_max=fz_max)
    problem.save(tmp_path / "bounds.npz")
    loaded = cls.load(tmp_path / "bounds.npz")
    np.testing.assert_array_equal(loaded.fz_min, problem.fz_min)
    assert not loaded.fz_min.flags.writeable
    np.testing.assert_array_equal(loaded.fz_max, problem.fz_max)
    if kind == "batch":
        assert type(loaded.fz_max) is float
        assert loaded.instant(0).structure == problem.instant(0).structure
    else:
        assert loaded.structure == problem.structure


@pytest.mark.parametrize("kind, bounds, message", [
    ("problem", dict(fz_min=[0, 1, 2]), r"fz_min has shape \(3,\), expected \(\) or \(4,\)"),
    ("problem", dict(fz_max=[[1, 2, 3, 4]]), r"fz_max has shape \(1, 4\), expected"),
    ("problem", dict(fz_min=[0, -1, 0, 0]), r"fz_min must be >= 0, got -1.0 at index \(1,\)"),
    ("problem", dict(fz_min=[0, 0, np.inf, 0]), r"fz_min is not finite at index \(2,\)"),
    ("problem", dict(fz_max=[1, np.nan, 1, 1]), r"fz_max is not a number at index \(1,\)"),
    ("problem", dict(fz_min=[1, 5, 0, 0], fz_max=[9, 2, 9, 9]),
     r"fz_min = 5 N is above fz_max = 2 N on foot 1"),
    ("problem", dict(fz_min=3.0, fz_max=[9, 9, 9, 2.5]),
     r"fz_min = 3 N is above fz_max = 2.5 N on foot 3"),
    ("problem", dict(fz_min=["1", "2", "3", "4"]), r"fz_min is not a numeric array"),
    ("problem", dict(fz_max="10"), r"fz_max must be a number \(inf allowed\), got '10'"),
    ("problem", dict(fz_min=[1, [2, 3], 0, 0]), r"fz_min is not a numeric array"),
    ("batch", dict(fz_min=[0, 1, 2]), r"fz_min has shape \(3,\), expected"),
    ("batch", dict(fz_min=np.zeros((5, 4))), r"fz_min has shape \(5, 4\), expected"),
    ("batch", dict(fz_min=[1, 1, 1, 4], fz_max=[9, 9, 9, 3]),
     r"fz_min = 4 N is above fz_max = 3 N on \(instant, foot\) \(0, 3\)"),
])
def test_bad_per_foot_bounds_are_refused_by_name(make_instant, kind, bounds, message):
    if kind == "problem":
        arrays, cls = make_instant(np.random.default_rng(7), 4), AllocationProblem
    else:
        arrays, cls = walk_batch(make_instant), BatchProblem
    with pytest.raises(ProblemError, match=message):
        cls(**arrays, **bounds)


def test_one_bad_cell_of_a_per_instant_batch_is_named(make_instant):
    arrays = walk_batch(make_instant)
    fz_min = np.zeros(arrays["stance"].shape)
    fz_min[7, 2] = 4.0
    with pytest.raises(ProblemError, match=r"fz_min = 4 N is above fz_max = 1.5 N on "
                                           r"\(instant, foot\) \(7, 2\)"):
        BatchProblem(**arrays, fz_min=fz_min, fz_max=1.5)


def ramp_sequence(make_instant):
    """One 4-foot instant (:func:`instant_without` foot 1) whose foot 1's fz_max is
    ramped down to 0 and back while the others keep theirs (the load ramp of a lift-off
    and touch-down), then bounds as scalars, per foot again, and the last bounds under
    another mu; every problem of the same shape, so a QP allocator reuses one cached QP
    over all of them (only the bounds rewritten while only they change)."""
    arrays = dict(instant_without(make_instant, 8, 1), mu=0.6)
    fz = get_allocator("qp-force").allocate(AllocationProblem(**arrays)).forces[:, 2]
    problems = []
    for share in [1.0, 0.75, 0.5, 0.25, 0.0, 0.25, 0.5, 1.0]:
        fz_max = np.full(4, 3.0 * fz.max())
        fz_max[1] = share * fz[1]
        problems.append(AllocationProblem(**arrays, fz_min=[0.2, 0.0, 0.2, 0.2], fz_max=fz_max))
    problems.append(AllocationProblem(**arrays, fz_min=0.2, fz_max=3.0 * fz.max()))
    problems.append(AllocationProblem(**arrays, fz_min=[0.2, 0.0, 0.2, 0.2],
                                      fz_max=[3.0 * fz.max(), 0.5 * fz[1], np.inf, np.inf]))
    problems.append(AllocationProblem(**dict(arrays, mu=0.45), fz_min=[0.2, 0.0, 0.2, 0.2],
                                      fz_max=[3.0 * fz.max(), 0.5 * fz[1], np.inf, np.inf]))
    return problems


@pytest.mark.parametrize("cone", ["pyramid", "cone"])
@pytest.mark.parametrize("solver", ["daqp", "clarabel"])
@pytest.mark.parametrize("name", ["qp-force", "qp-torque"])
def test_a_reused_allocator_never_keeps_stale_bounds(make_instant, solver, name, cone):
    problems = ramp_sequence(make_instant)
    assert len({p.structure for p in problems}) == 8  # shares 1, 0.5, 0.25 come twice
    warm = get_allocator(name, solver=solver, cone=cone)
    for k, problem in enumerate(problems * 2):
        fresh = get_allocator(name, solver=solver, cone=cone).allocate(problem)
        again = warm.allocate(problem)
        assert again.status is fresh.status is Status.OPTIMAL, (k, again.reason, fresh.reason)
        np.testing.assert_allclose(again.forces, fresh.forces, rtol=0,
                                   atol=FORCE_TOL[solver] * np.abs(fresh.forces).max())
        assert again.forces[1, 2] <= np.broadcast_to(problem.fz_max, (4,))[1] + 1e-7 * problem.scale


@pytest.mark.parametrize("seed", [100, 103])
def test_the_fuzzer_draws_per_foot_bounds_and_its_reference_honours_them(seed):
    """Problems the fuzzer draws with one bound per foot: qp-force's optimum equals its
    cvxpy reference's, and the same problem with the bounds made one scalar (their
    largest) has another optimum: the reference reads each foot's own bound."""
    from footforce.benchmarks import fuzz

    drawn = fuzz.draw(seed)
    arrays, kind = drawn.arrays, drawn.kind
    assert kind.endswith("-per-foot-bounds")
    problem = AllocationProblem(**arrays)
    allocation = get_allocator("qp-force").allocate(problem)
    assert allocation.status is Status.OPTIMAL
    value = fuzz.objective_value(allocation, "qp-force")
    reference, _ = fuzz.reference(problem, "qp-force", "pyramid")
    assert value == pytest.approx(reference, rel=1e-7)
    scalar = {bound: float(np.max(arrays[bound])) for bound in ("fz_min", "fz_max")
              if bound in arrays}
    merged, _ = fuzz.reference(AllocationProblem(**{**arrays, **scalar}), "qp-force", "pyramid")
    assert merged is None or abs(merged - reference) > 1e-4 * reference
