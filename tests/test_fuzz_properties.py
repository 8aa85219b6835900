"""Property tests (hypothesis) of the QP allocators on random problems, in the quick loop:
an OPTIMAL answer is admissible relative to the problem's force scale; forces scale
exactly with the wrench and the fz bounds (an exact law, checked instead of a second
solver to stay fast; the fuzzer compares with cvxpy); a reused allocator answers as a
fresh one."""

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

from footforce.allocation import AllocationProblem, Status, get_allocator
from footforce.benchmarks.fuzz import draw, force_scale

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])
seeds = st.integers(0, 2**31 - 1)


def problem_of(seed, **changes):
    arrays = draw(seed).arrays
    arrays.update(changes)
    try:
        return AllocationProblem(**arrays)
    except Exception:  # noqa: BLE001 - random arrays that make no problem (ProblemError)
        return None


@SETTINGS
@given(seeds, st.sampled_from(["force", "torque", "joule"]))
def test_optimal_answers_are_admissible(seed, objective):
    problem = problem_of(seed)
    if problem is None:
        return
    a = get_allocator(f"qp-{objective}").allocate(problem)
    if a.status is Status.OPTIMAL:
        size = max(np.abs(a.forces).max(), force_scale(problem))
        assert a.wrench_residual() <= 1e-6 * size
        assert a.friction_violation(cone="pyramid") <= 1e-6 * size
        assert a.unilateral_violation() <= 1e-6 * size


@SETTINGS
@given(seeds, st.floats(-8, 6))
def test_forces_scale_with_the_wrench_and_bounds(seed, exponent):
    problem = problem_of(seed, torque_limits=None, free_torques=None)
    if problem is None:
        return
    k = 10.0 ** exponent
    scaled = problem_of(seed, torque_limits=None, free_torques=None,
                        wrench=problem.wrench * k, fz_min=problem.fz_min * k,
                        fz_max=problem.fz_max * k)
    a = get_allocator("qp-force").allocate(problem)
    b = get_allocator("qp-force").allocate(scaled)
    if a.status is Status.OPTIMAL and b.status is Status.OPTIMAL:
        size = np.abs(a.forces).max()
        assert np.abs(b.forces / k - a.forces).max() <= 1e-5 * max(size, 1e-300)


@SETTINGS
@given(st.lists(seeds, min_size=2, max_size=6))
def test_warm_equals_fresh(sequence):
    warm = get_allocator("qp-force")
    for seed in sequence:
        problem = problem_of(seed)
        if problem is None:
            continue
        fresh = get_allocator("qp-force").allocate(problem)
        again = warm.allocate(problem)
        assert again.status is fresh.status, (seed, again.reason, fresh.reason)
        if fresh.status is Status.OPTIMAL:
            size = max(np.abs(fresh.forces).max(), 1e-300)
            assert np.abs(again.forces - fresh.forces).max() <= 1e-5 * size

