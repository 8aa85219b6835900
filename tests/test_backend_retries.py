"""Backends' retries after a failed solve, on fuzzed feasible problems that failed
without them: the answer certified and equal to another backend's, and the same problem
failing with the retry made the first solve again."""

import numpy as np
import pytest

from footforce.allocation import AllocationProblem, Status, get_allocator
from footforce.benchmarks import fuzz


def _retried(seed: int, name: str, cone: str, solver: str, reference: str, monkeypatch):
    """Allocate fuzzed problem ``seed`` with ``name`` on ``solver``: OPTIMAL and equal to
    ``reference``'s forces to 1e-6 of their size; returns the allocation the same solver
    gives with its retry (``solve_again``) replaced by its first solve."""
    problem = AllocationProblem(**fuzz.draw(seed).arrays)
    allocation = get_allocator(name, solver=solver, cone=cone).allocate(problem)
    assert allocation.status is Status.OPTIMAL, allocation.reason
    expected = get_allocator(name, solver=reference, cone=cone).allocate(problem)
    assert expected.status is Status.OPTIMAL
    np.testing.assert_allclose(allocation.forces, expected.forces, rtol=0,
                               atol=1e-6 * np.abs(expected.forces).max())
    plain = get_allocator(name, solver=solver, cone=cone)
    monkeypatch.setattr(plain._backend, "solve_again", plain._backend.solve)
    return plain.allocate(problem)


@pytest.mark.parametrize("seed, name, cone", [
    (30035, "qp-power", "pyramid"),  # planar feet, huge rates
    (30039, "qp-power", "pyramid"),
    (30079, "qp-power", "inner-pyramid"),
])
def test_quadprog_retries_a_p_its_cholesky_refuses_with_the_equality_penalty(
        seed, name, cone, monkeypatch):
    """quadprog against DAQP (an exact active-set solve)."""
    failed = _retried(seed, name, cone, "quadprog", "daqp", monkeypatch)
    assert failed.status is Status.SOLVER_ERROR and "not positive definite" in failed.reason


@pytest.mark.parametrize("seed, name, cone, direct", [
    (50149, "qp-torque", "pyramid", Status.INFEASIBLE),  # planar feet, joints at rest
    (50039, "qp-joule", "pyramid", Status.INFEASIBLE),
    (50039, "qp-power", "inner-pyramid", Status.INFEASIBLE),
    (50608, "qp-torque", "pyramid", Status.INACCURATE),  # planar feet, huge rates
])
def test_daqp_retries_its_failures_in_its_proximal_mode(seed, name, cone, direct, monkeypatch):
    """Fuzzed feasible problems whose ill-conditioned Hessians DAQP's direct mode calls
    infeasible or leaves uncertified: the proximal retry solves them, equal to
    Clarabel's (an interior point; cvxpy finds them feasible with a margin)."""
    assert _retried(seed, name, cone, "daqp", "clarabel", monkeypatch).status is direct  # what the retry saves
