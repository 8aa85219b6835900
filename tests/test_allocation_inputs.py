"""Bad input: each a typed error whose message names the value."""

import math

import numpy as np
import pytest

from footforce.allocation import (AllocationProblem, BatchProblem, available_allocators,
                        available_solvers, get_allocator)
from footforce.errors import AllocatorNotFound, ProblemError, SolverNotFound

FEET = np.array([[0.18, 0.2, -0.13], [0.18, -0.2, -0.13], [-0.18, 0.2, -0.13]])
W = np.array([0, 0, 14.6, 0, 0, 0.0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(feet=FEET[:1]), r"1 stance feet cannot supply the nonzero wrench"),
    (dict(feet=np.zeros((0, 3))), r"0 stance feet"),
    (dict(wrench=[0, 0, np.nan, 0, 0, 0]), r"wrench is not finite at index \(2,\): nan"),
    (dict(wrench=[0, 0, np.inf, 0, 0, 0]), r"wrench is not finite .*inf"),
    (dict(feet=FEET[:, :2]), r"feet has shape \(3, 2\), expected \(\*, 3\)"),
    (dict(wrench=W[:5]), r"wrench has shape \(5,\), expected \(6,\)"),
    (dict(jacobians=np.zeros((2, 3, 3))), r"jacobians has shape \(2, 3, 3\), expected \(3, 3, 3\)"),
    (dict(joint_rates=np.zeros((3, 2))), r"joint_rates has shape \(3, 2\), expected \(3, 3\)"),
    (dict(mu=0.0), r"mu must be .* > 0 .*got 0.0"),
    (dict(mu=-0.5), r"got -0.5"),
    (dict(fz_min=5.0, fz_max=2.0), r"fz_min = 5.0 is above fz_max = 2.0"),
    (dict(fz_min=-1.0), r"fz_min must be .*>= 0, got -1.0"),
    (dict(jacobians=np.tile(np.eye(3), (3, 1, 1)), torque_limits=[1.0, -2.0, 1.0]),
     r"torque_limits must be >= 0 .*got -2.0"),
    (dict(torque_limits=1.0), r"torque_limits need jacobians"),
    # a robot's twelve limits flat: the shapes as Python writes them, (3,) not (3)
    (dict(jacobians=np.tile(np.eye(3), (3, 1, 1)), torque_limits=np.ones(12)),
     r"torque_limits has shape \(12,\), expected \(\) or \(3,\) or \(3, 3\)$"),
])
def test_bad_problem_raises_problem_error_naming_value(kwargs, match):
    arrays = dict(feet=FEET, wrench=W)
    arrays.update(kwargs)
    with pytest.raises(ProblemError, match=match):
        AllocationProblem(**arrays)


def test_problem_is_frozen_read_only_and_broadcasts():
    J = np.tile(np.eye(3), (3, 1, 1))
    p = AllocationProblem(FEET.tolist(), W, jacobians=J, torque_limits=[1.0, 2.0, 3.0])
    assert p.feet.dtype == np.float64 and not p.feet.flags.writeable
    np.testing.assert_array_equal(p.torque_limits, np.tile([1.0, 2.0, 3.0], (3, 1)))
    np.testing.assert_array_equal(p.rotations, J)
    np.testing.assert_array_equal(p.free_torques, 0.0)
    with pytest.raises(AttributeError):
        p.mu = 1.0
    with pytest.raises(ValueError):
        p.wrench[0] = 1.0


def stretched_leg_problem():
    J = np.tile(np.diag([0.3, 0.2, 0.1]), (3, 1, 1))
    J[1] = [[0.3, 0.0, 0.0], [0.0, 0.2, 0.1], [0.0, 0.0, 0.0]]  # stretched: rank 2
    return AllocationProblem(FEET, W, jacobians=J, joint_rates=np.ones((3, 3)))


def test_every_allocator_accepts_a_singular_jacobian():
    """A stretched leg is valid input: the torque objectives answer it by their rule for
    singular legs (tests/test_singular_legs.py checks the forces)."""
    problem = stretched_leg_problem()
    assert problem.singular_legs().tolist() == [False, True, False]
    for name in ["min-force", "qp-force", "min-abs-power", "qp-torque", "qp-power", "qp-joule"]:
        assert get_allocator(name).allocate(problem).status.ok, name
    for name in ["min-torque", "min-power", "min-joule"]:
        assert get_allocator(name).allocate(problem).status.solved, name


def test_batch_singular_jacobian_is_answered_like_its_instant():
    J = np.tile(np.eye(3) * 0.1, (5, 4, 1, 1))
    J[3, 2, 2] = 0.0
    batch = BatchProblem(np.tile(np.vstack([FEET, [[-0.18, -0.2, -0.13]]]), (5, 1, 1)),
                         np.ones((5, 4), bool), np.tile(W, (5, 1)), jacobians=J)
    together = get_allocator("min-torque").allocate_batch(batch)
    alone = get_allocator("min-torque").allocate(batch.instant(3))
    assert batch.instant(3).singular_legs().tolist() == [False, False, True, False]
    assert together.status[3] is alone.status
    np.testing.assert_allclose(together.forces[3], alone.forces, rtol=1e-9, atol=1e-9)


def test_batch_validation_names_the_instant():
    feet = np.tile(np.vstack([FEET, [[-0.18, -0.2, -0.13]]]), (4, 1, 1))
    stance = np.ones((4, 4), bool)
    stance[2, 1:] = False
    with pytest.raises(ProblemError, match=r"instant 2: 1 stance feet"):
        BatchProblem(feet, stance, np.tile(W, (4, 1)))
    with pytest.raises(ProblemError, match=r"stance must be a bool array of shape \(4, 4\)"):
        BatchProblem(feet, stance.astype(int), np.tile(W, (4, 1)))
    with pytest.raises(ProblemError, match=r"wrench has shape \(3, 6\), expected \(4, 6\)"):
        BatchProblem(feet, np.ones((4, 4), bool), np.tile(W, (3, 1)))


def test_unknown_allocator_lists_known_names():
    with pytest.raises(AllocatorNotFound) as info:
        get_allocator("min-energy")
    message = str(info.value)
    assert "'min-energy'" in message
    assert all(name in message for name in available_allocators())
    assert available_allocators() == sorted(["min-force", "min-torque", "min-power",
                                             "min-joule", "qp-force", "qp-torque",
                                             "qp-power", "qp-joule", "min-abs-power"])


def test_unknown_solver_lists_installed_ones_and_pip_extra():
    with pytest.raises(SolverNotFound) as info:
        get_allocator("qp-force", solver="gurobi")
    message = str(info.value)
    assert "'gurobi'" in message and "`pip install qpsolvers[gurobi]`" in message
    assert all(name in message for name in available_solvers())


def test_a_misspelt_solver_gets_close_names_not_a_pip_extra_that_does_not_exist():
    with pytest.raises(SolverNotFound) as info:  # in a spec, not only on the command line
        get_allocator("qp-force:solver=daqpp")
    message = str(info.value)
    assert "did you mean daqp?" in message and "pip install" not in message


@pytest.mark.parametrize("name, options, error, match", [
    ("min-force", dict(eps=1e-6), TypeError, r"'min-force'.*eps.*no options"),
    ("qp-force", dict(solvr="daqp"), TypeError, r"solvr.*It takes: solver, cone"),
    ("qp-force", dict(cone="circle"), ProblemError, r"cone must be one of .*'circle'"),
    ("qp-force", dict(fallback="retry"), ProblemError, r"fallback .*'retry'"),
    ("qp-force", dict(equilibrium="loose"), ProblemError, r"equilibrium .*'loose'"),
    ("min-power", dict(eps=-1.0), ProblemError, r"eps must be .*-1.0"),
    ("min-abs-power", dict(cone="cone"), ProblemError, r"cone must be one of"),
    ("qp-power", dict(wrench_weight=0), ProblemError, r"wrench_weight .*got 0"),
])
def test_bad_options_are_named(name, options, error, match):
    with pytest.raises(error, match=match):
        get_allocator(name, **options)


def test_missing_data_for_the_objective_is_named():
    problem = AllocationProblem(FEET, W)
    with pytest.raises(ProblemError, match="min-torque needs jacobians"):
        get_allocator("min-torque").allocate(problem)
    with_j = AllocationProblem(FEET, W, jacobians=np.tile(np.eye(3), (3, 1, 1)))
    with pytest.raises(ProblemError, match="needs joint_rates"):
        get_allocator("min-power").allocate(with_j)
    with pytest.raises(ProblemError, match="needs joint_rates"):
        get_allocator("min-abs-power").allocate(with_j)


def test_grading_is_computed_from_the_problem():
    from footforce.allocation import Allocation, Status

    J = np.tile(np.eye(3), (3, 1, 1))
    problem = AllocationProblem(FEET, W, jacobians=J, joint_rates=np.full((3, 3), 2.0),
                                free_torques=np.full((3, 3), 0.5), mu=0.5, fz_min=1.0,
                                fz_max=6.0, torque_limits=1.0)
    F = np.array([[3.0, 4.0, 2.0], [0.0, 0.0, 7.0], [0.0, 0.0, 0.5]])
    a = Allocation(problem, F, Status.OPTIMAL, None, 0.0)
    np.testing.assert_allclose(a.contact_torques, F)  # tau_c = J^T R^T F = F (J = R = I)
    assert a.wrench_residual() == pytest.approx(np.abs(
        np.array([3, 4, 9.5 - 14.6, 0.0, 0.0, 0.0])
        + np.r_[0, 0, 0, np.cross(FEET[0], F[0]) + np.cross(FEET[1], F[1])
                + np.cross(FEET[2], F[2])]).max())
    assert a.friction_violation() == pytest.approx(5.0 - 1.0)  # ||(3,4)|| - 0.5 * 2
    assert a.friction_violation(cone="pyramid") == pytest.approx(4.0 - 1.0)
    assert a.friction_violation(cone="inner-pyramid") == pytest.approx(4.0 - 1.0 / math.sqrt(2))
    assert a.unilateral_violation() == pytest.approx(1.0)  # 7 - 6 (and 1 - 0.5 = 0.5)
    np.testing.assert_allclose(a.joint_torques(), 0.5 - F)
    assert a.torque_violation() == pytest.approx(6.5 - 1.0)
    assert a.stance_power() == pytest.approx(np.abs((0.5 - F) * 2.0).sum())
    assert not a.is_feasible()
    free = AllocationProblem(FEET, W)
    b = Allocation(free, F, Status.OPTIMAL, None, 0.0)
    assert b.friction_violation() == 0.0 and b.torque_violation() == 0.0


# ------------------------------------------------- inputs that once slipped through (issue 14)
J3 = np.tile(np.diag([0.3, 0.2, 0.1]), (3, 1, 1))
ROTATED = dict(jacobians=J3, joint_rates=np.ones((3, 3)))


@pytest.mark.parametrize("kwargs, match", [
    (dict(feet=FEET.astype(str)), r"(?s)feet is not a numeric array: .*'0.18'.*real numbers only"),
    (dict(feet=[["0.1", "0.2", "-0.1"]] * 3), r"feet is not a numeric array: .*\(its entries are <U"),
    (dict(feet=FEET + 0j), r"(?s)feet is not a numeric array: .*complex128; real numbers only"),
    (dict(feet=FEET + 1j), r"feet is not a numeric array"),
    (dict(wrench=W.astype(object).tolist()[:5] + ["1"]), r"wrench is not a numeric array"),
    (dict(mu=True), r"mu must be a finite number > 0 or None, got True"),
    (dict(mu=np.True_), r"mu must be .* got np.True_"),
    (dict(mu=[True, True, True]), r"mu is not a numeric array: \[True, True, True\] .*bool"),
    (dict(jacobians=J3, torque_limits=True), r"torque_limits is not a numeric array: True"),
    (dict(jacobians=J3, torque_limits=[1.0, True, 1.0]), r"torque_limits is not a numeric array: "
                                                         r".*\(it holds a bool; real numbers only\)"),
    (dict(fz_max=True), r"fz_max must be a number .*got True"),
    (dict(fz_min=np.bool_(False)), r"fz_min must be .*got np.False_"),
    (dict(wrench=[0, 0, 1e16, 0, 0, 0]), r"wrench is beyond the bound \|x\| <= MAX_MAGNITUDE = "
                                         r"1e\+15 at index \(2,\): 1e\+16"),
    (dict(wrench=[0, 0, 1e31, 0, 0, 0]), r"wrench is beyond the bound"),
    (dict(jacobians=J3, free_torques=np.full((3, 3), -1e20)), r"free_torques is beyond the bound"),
    (dict(fz_max=1e300), r"fz_max must be of magnitude <= MAX_MAGNITUDE = 1e\+15, got 1e\+300"),
    (dict(mu=10 ** 400), r"mu must be a finite number"),
])
def test_strings_bools_complex_and_absurd_magnitudes_are_refused(kwargs, match):
    arrays = dict(feet=FEET, wrench=W)
    arrays.update(kwargs)
    with pytest.raises(ProblemError, match=match):
        AllocationProblem(**arrays)


def test_numpy_scalars_and_infinite_bounds_stay_accepted():
    p = AllocationProblem(FEET, W.astype(np.float32), mu=np.float16(0.5), fz_max=np.float64(np.inf),
                          jacobians=J3.astype(np.int64) + 1, torque_limits=[np.inf, 2, np.int8(3)])
    assert p.mu == 0.5 and p.fz_max == math.inf and p.torque_limits[0, 0] == math.inf
    assert AllocationProblem(FEET, np.array(W, dtype=object)).wrench.dtype == np.float64


@pytest.mark.parametrize("rotation, what", [
    (2 * np.eye(3), r"not orthonormal \(R\^T R differs from I by up to 3\)"),
    (np.zeros((3, 3)), r"not orthonormal \(R\^T R differs from I by up to 1\)"),
    (np.diag([1.0, 1.0, -1.0]), r"a reflection, det R = -1"),
    (-np.eye(3), r"a reflection, det R = -1"),
    (np.eye(3) + 1e-3, r"not orthonormal"),
])
@pytest.mark.parametrize("name", ["min-torque", "min-power", "min-joule", "qp-torque", "qp-power",
                                  "qp-joule", "min-abs-power", "min-force", "qp-force"])
def test_rotations_that_are_not_rotations_are_refused_naming_the_foot(rotation, what, name):
    rotations = np.tile(np.eye(3), (3, 1, 1))
    rotations[2] = rotation
    with pytest.raises(ProblemError, match=r"rotations must be rotations \(R\^T R = I, det R = \+1\): "
                       rf"rotation of foot 2 .* is {what}"):
        get_allocator(name).allocate(AllocationProblem(FEET, W, rotations=rotations, **ROTATED))


def test_a_rotation_within_the_tolerance_is_accepted_and_a_batch_names_instant_and_leg():
    from footforce.allocation.legs import ROTATION_TOL

    c, s = math.cos(0.3), math.sin(0.3)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) * (1 + ROTATION_TOL / 4)
    AllocationProblem(FEET, W, rotations=np.tile(R, (3, 1, 1)), **ROTATED)
    rotations = np.tile(np.eye(3), (2, 4, 1, 1))
    rotations[1, 3] = np.diag([-1.0, 1.0, 1.0])
    with pytest.raises(ProblemError, match=r"rotation of foot \(1, 3\) .* is a reflection"):
        BatchProblem(np.zeros((2, 4, 3)), np.ones((2, 4), bool), np.zeros((2, 6)),
                     jacobians=np.tile(np.eye(3), (2, 4, 1, 1)), rotations=rotations)


def test_an_empty_solver_name_is_refused():
    with pytest.raises(SolverNotFound, match=r"QP solver '' is unknown"):
        get_allocator("qp-force", solver="")


def one_instant_batch() -> BatchProblem:
    return BatchProblem(FEET[None], np.ones((1, 3), bool), W[None], jacobians=J3[None],
                        joint_rates=np.ones((1, 3, 3)))


@pytest.mark.parametrize("name", sorted(["min-force", "min-torque", "min-power", "min-joule",
                                         "qp-force", "qp-torque", "qp-power", "qp-joule",
                                         "min-abs-power"]))
@pytest.mark.parametrize("value, what", [
    (None, "None"), ({}, "dict"), (dict(feet=FEET, wrench=W), "dict"), (FEET, "ndarray"),
    ("problem", "str"),
])
def test_allocate_of_what_is_not_a_problem_names_it(name, value, what):
    with pytest.raises(ProblemError, match=rf"{name}.allocate\(\) takes an AllocationProblem, "
                       rf"got {what}; build one with AllocationProblem"):
        get_allocator(name).allocate(value)
    with pytest.raises(ProblemError, match=rf"{name}.allocate_batch\(\) takes a BatchProblem, got "
                       rf"{what}; build one with BatchProblem"):
        get_allocator(name).allocate_batch(value)


@pytest.mark.parametrize("name", ["min-force", "min-power", "qp-force", "qp-power", "min-abs-power"])
def test_a_problem_and_a_batch_swapped_are_named(name):
    allocator = get_allocator(name)
    with pytest.raises(ProblemError, match=r"got BatchProblem; a BatchProblem goes to allocate_batch"):
        allocator.allocate(one_instant_batch())
    with pytest.raises(ProblemError, match=r"got AllocationProblem; one instant goes to allocate"):
        allocator.allocate_batch(one_instant_batch().instant(0))


def test_an_allocator_of_ones_own_uses_the_same_check():
    from footforce.allocation.problem import require_problem

    with pytest.raises(ProblemError, match=r"damped.allocate\(\) takes an AllocationProblem, got None"):
        require_problem(None, "damped")


@pytest.mark.parametrize("name", ["min-force", "min-torque", "min-power", "min-joule", "qp-force",
                                  "qp-power", "min-abs-power"])
def test_an_empty_batch_gives_an_empty_allocation(name):
    batch = BatchProblem(np.zeros((0, 4, 3)), np.zeros((0, 4), bool), np.zeros((0, 6)),
                         jacobians=np.zeros((0, 4, 3, 3)), joint_rates=np.zeros((0, 4, 3)))
    result = get_allocator(name).allocate_batch(batch)
    assert result.forces.shape == (0, 4, 3) and len(result.status) == 0
    assert result.solve_time.shape == (0,) and result.reason == []
    assert result.wrench_residual().shape == (0,)
