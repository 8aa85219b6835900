"""Backends' retries after a failed solve, on fuzzed feasible problems that failed
without them: the answer certified and equal to DAQP's (an exact active-set solve)."""

import numpy as np
import pytest

from footforce.allocation import AllocationProblem, Status, get_allocator
from footforce.benchmarks import fuzz


@pytest.mark.parametrize("seed, name, cone", [
    (30035, "qp-power", "pyramid"),  # planar feet, huge rates
    (30039, "qp-power", "pyramid"),
    (30079, "qp-power", "inner-pyramid"),
])
def test_quadprog_retries_a_p_its_cholesky_refuses_with_the_equality_penalty(
        seed, name, cone, monkeypatch):
    problem = AllocationProblem(**fuzz.draw(seed).arrays)
    allocation = get_allocator(name, solver="quadprog", cone=cone).allocate(problem)
    assert allocation.status is Status.OPTIMAL, allocation.reason
    expected = get_allocator(name, solver="daqp", cone=cone).allocate(problem)
    assert expected.status is Status.OPTIMAL
    np.testing.assert_allclose(allocation.forces, expected.forces, rtol=0,
                               atol=1e-6 * np.abs(expected.forces).max())
    plain = get_allocator(name, solver="quadprog", cone=cone)
    monkeypatch.setattr(plain._backend, "solve_again", plain._backend.solve)
    failed = plain.allocate(problem)
    assert failed.status is Status.SOLVER_ERROR and "not positive definite" in failed.reason
