"""Numeric inputs take what numpy users pass -- Python and numpy scalars, 0-d arrays,
nested lists -- and still refuse bools, NaN, inf and out-of-range values by name."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footforce.allocation import AllocationProblem, BatchProblem, Status, get_allocator
from footforce.errors import ProblemError

FEET = np.array([[0.18, 0.2, -0.13], [0.18, -0.2, -0.13], [-0.18, 0.2, -0.13],
                 [-0.18, -0.2, -0.13]])
W = np.array([0.5, 0, 14.6, 0, 0, 0.0])
NUMPY_TYPES = [np.float16, np.float32, np.float64, np.longdouble, np.int8, np.int16,
               np.int32, np.int64, np.uint8, np.uint32, np.uint64]
FLOAT_TYPES = [np.float16, np.float32, np.float64, np.longdouble]


def spellings(value, kinds):
    """``value`` as each numpy scalar type of ``kinds``, as 0-d arrays, and in Python."""
    return ([kind(value) for kind in kinds] + [np.array(kind(value)) for kind in kinds]
            + [float(value), int(value) if float(value).is_integer() else float(value)])


@pytest.mark.parametrize("mu", spellings(0.6, FLOAT_TYPES))
def test_mu_of_any_float_type_gives_the_same_allocation(mu):
    problem = AllocationProblem(FEET, W, mu=mu)
    assert type(problem.mu) is float and problem.mu == float(np.asarray(mu))
    reference = AllocationProblem(FEET, W, mu=float(np.asarray(mu)))
    for name in ["min-force", "qp-force"]:
        got = get_allocator(name).allocate(problem)
        want = get_allocator(name).allocate(reference)
        assert got.status is want.status is Status.OPTIMAL
        np.testing.assert_array_equal(got.forces, want.forces)


@pytest.mark.parametrize("fz_max", spellings(100, NUMPY_TYPES))
@pytest.mark.parametrize("fz_min", [np.int64(1), np.array(1), np.float32(1.0), 1])
def test_fz_bounds_of_any_numeric_type(fz_min, fz_max):
    problem = AllocationProblem(FEET.tolist(), W.tolist(), fz_min=fz_min, fz_max=fz_max)
    assert (problem.fz_min, problem.fz_max) == (1.0, 100.0)
    assert type(problem.fz_min) is float and type(problem.fz_max) is float
    batch = BatchProblem([FEET.tolist()] * 2, [[True] * 4] * 2, [W.tolist()] * 2,
                         fz_min=fz_min, fz_max=fz_max, mu=np.float32(0.5))
    assert (batch.fz_min, batch.fz_max, type(batch.mu)) == (1.0, 100.0, float)
    assert batch.instant(1).structure == AllocationProblem(FEET, W, fz_min=1.0, fz_max=100.0,
                                                           mu=float(np.float32(0.5))).structure


@settings(max_examples=60, deadline=None)
@given(value=st.floats(0.01, 6e4), kind=st.sampled_from(FLOAT_TYPES),  # float16 < 65504
       zero_d=st.booleans())
def test_any_positive_float_is_taken_as_its_float64_value(value, kind, zero_d):
    scalar = kind(value)
    given_value = np.array(scalar) if zero_d else scalar
    expected = float(scalar)  # the value numpy holds, widened exactly
    problem = AllocationProblem(FEET, W, mu=given_value, fz_max=given_value)
    assert problem.mu == expected and problem.fz_max == expected
    assert get_allocator("min-power", eps=given_value).eps == expected
    assert get_allocator("qp-force", wrench_weight=given_value).wrench_weight == expected


def test_nested_lists_and_integer_arrays_for_the_arrays():
    J = [[[1, 0, 0], [0, 1, 0], [0, 0, 1]]] * 4
    problem = AllocationProblem(FEET.tolist(), [0, 0, 15, 0, 0, 0], jacobians=J,
                                joint_rates=np.ones((4, 3), dtype=np.int32),
                                torque_limits=np.int64(50))
    assert problem.jacobians.dtype == np.float64 and problem.wrench.dtype == np.float64
    np.testing.assert_array_equal(problem.torque_limits, 50.0)
    assert get_allocator("min-power").allocate(problem).status is Status.OPTIMAL


@pytest.mark.parametrize("field, value, message", [
    ("mu", True, r"mu must be a finite number > 0 or None, got True"),
    ("mu", np.bool_(True), r"mu must be .*, got np.True_"),
    ("mu", np.float32("nan"), r"mu must be .*, got np.float32\(nan\)"),
    ("mu", np.inf, r"mu must be a finite number > 0 or None, got inf"),
    ("mu", np.array(0.0), r"mu must be .* > 0 .*got array\(0.\)"),
    # one value in a 1-d array is a per-foot mu of the wrong length, not a scalar
    ("mu", np.array([0.6]), r"mu has shape \(1,\), expected \(\) or \(4,\)"),
    ("mu", [0.6], r"mu has shape \(1,\), expected \(\) or \(4,\)"),
    ("mu", "0.6", r"mu must be .*got '0.6'"),
    ("mu", 0.6 + 0j, r"mu must be .*got \(0.6\+0j\)"),
    ("fz_min", np.int64(-1), r"fz_min must be a finite number >= 0, got np.int64\(-1\)"),
    ("fz_min", False, r"fz_min must be .*got False"),
    ("fz_min", math.inf, r"fz_min must be a finite number >= 0, got inf"),
    ("fz_max", np.float64("nan"), r"fz_max must be a number \(inf allowed\), got np.float64\(nan\)"),
    ("fz_max", None, r"fz_max must be a number \(inf allowed\), got None"),
    ("fz_max", 10**400, r"fz_max must be a number \(inf allowed\), got 1000"),
])
def test_bad_scalars_are_refused_by_name(field, value, message):
    with pytest.raises(ProblemError, match=message):
        AllocationProblem(FEET, W, **{field: value})
    with pytest.raises(ProblemError, match=message):
        BatchProblem(FEET[None], np.ones((1, 4), bool), W[None], **{field: value})


def test_an_infinite_fz_max_of_any_type_is_no_bound():
    for fz_max in [math.inf, np.float32(np.inf), np.array(np.inf)]:
        assert AllocationProblem(FEET, W, fz_max=fz_max).fz_max == math.inf
    with pytest.raises(ProblemError, match=r"fz_min = 0.0 is above fz_max = -inf"):
        AllocationProblem(FEET, W, fz_max=-np.inf)


@pytest.mark.parametrize("name, option, value, message", [
    ("min-power", "eps", np.float32(0), r"eps must be a finite number > 0, got np.float32\(0.0\)"),
    ("min-power", "eps", True, r"eps must be .*got True"),
    ("qp-power", "eps", np.array(np.nan), r"eps must be .*got array\(nan\)"),
    ("qp-force", "wrench_weight", np.int64(0), r"wrench_weight must be a finite number > 0, got np.int64\(0\)"),
    ("qp-force", "wrench_weight", "1e6", r"wrench_weight must be .*got '1e6'"),
])
def test_bad_option_scalars_are_refused_by_name(name, option, value, message):
    with pytest.raises(ProblemError, match=message):
        get_allocator(name, **{option: value})
