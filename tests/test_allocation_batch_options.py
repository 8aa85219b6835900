"""``allocate_batch`` against ``allocate`` instant by instant, as a controller calls it
(each instant's ``previous_forces`` the forces of the instant before on its stance legs),
for every registered allocator and every option it lists (``allocator_options``), each
set to values other than its default."""

import dataclasses

import numpy as np
import pytest

from footforce.allocation import (BatchProblem, Status, allocator_options,
                                  available_allocators, available_solvers, get_allocator)
from footforce.errors import NoSolution

#: non-default values of every option a built-in allocator lists; an option missing
#: here fails the test, so a new option is checked too
VALUES = {
    "solver": [s for s in ("quadprog", "clarabel") if s in available_solvers()],
    "cone": ["inner-pyramid", "cone"],
    "equilibrium": ["soft"],
    "eps": [1e-3],
    "wrench_weight": [50.0],
    "wrench_weights": [(1.0, 1.0, 1.0, 20.0, 20.0, 5.0)],
    "force_weight": [0.3],
    "smoothing": [0.5],
    "fallback": ["soft", "previous", "closed-form", "raise"],
}
#: options that act together: the MIT balance QP (soft, smoothed), a smoothed fallback
PAIRS = [dict(equilibrium="soft", wrench_weight=1000.0, smoothing=0.1,
              wrench_weights=(1.0, 1.0, 1.0, 20.0, 20.0, 5.0)),
         dict(fallback="previous", smoothing=0.5), dict(fallback="soft", smoothing=2.0)]


def cases():
    for name in available_allocators():
        options = allocator_options(name)
        yield pytest.param(name, {}, id=f"{name}-defaults")
        for option in options:
            assert option.name in VALUES, f"{name}: option {option.name!r} has no test value"
            for value in VALUES[option.name]:
                yield pytest.param(name, {option.name: value}, id=f"{name}-{option.name}={value}")
        listed = {option.name for option in options}
        for pair in PAIRS:
            if set(pair) <= listed:
                yield pytest.param(name, pair, id=f"{name}-" + ",".join(map(str, pair.values())))


@pytest.fixture(scope="module")
def batch(make_instant):
    """30 instants of a random 4-legged robot: 2 to 4 stance feet, an instant whose
    wrench pulls the feet down (infeasible for the QPs and the LP), one with two feet
    and a moment they cannot make (out of reach)."""
    rng = np.random.default_rng(21)
    N, L = 30, 4
    arrays = [make_instant(rng, L) for _ in range(N)]
    stack = {key: np.stack([a[key] for a in arrays]) for key in arrays[0]}
    stance = np.ones((N, L), bool)
    stance[np.arange(N), rng.integers(0, L, N)] = rng.random(N) < 0.6  # some three-foot
    stance[5:8] = [True, False, False, True]  # a trot's diagonal pair: out of reach
    stack["wrench"][12, 2] = -5.0  # pulls the feet down
    return BatchProblem(stack["feet"], stance, stack["wrench"], jacobians=stack["jacobians"],
                        rotations=stack["rotations"], joint_rates=stack["joint_rates"],
                        free_torques=stack["free_torques"], mu=0.6, fz_max=40.0)


def one_by_one(allocator, batch):
    """A controller's loop: each instant's problem with the forces of the instant before
    on its stance legs (zero on a leg that was in swing) as previous_forces."""
    allocations, previous = [], None
    for k in range(len(batch)):
        problem = batch.instant(k)
        if previous is not None:
            problem = dataclasses.replace(problem, previous_forces=previous[batch.stance[k]])
        allocations.append(allocator.allocate(problem))
        previous = np.zeros((batch.n_legs, 3))
        previous[batch.stance[k]] = allocations[-1].forces
    return allocations


@pytest.mark.parametrize("name, options", list(cases()))
def test_batch_equals_allocate_instant_by_instant(batch, name, options):
    if name == "min-abs-power" and options.get("cone") == "cone":
        with pytest.raises(Exception, match="cone"):  # the LP refuses the exact cone by name
            get_allocator(name, **options)
        return
    if options.get("fallback") == "raise":
        with pytest.raises(NoSolution):
            get_allocator(name, **options).allocate_batch(batch)
        with pytest.raises(NoSolution):
            one_by_one(get_allocator(name, **options), batch)
        return
    result = get_allocator(name, **options).allocate_batch(batch)
    allocations = one_by_one(get_allocator(name, **options), batch)
    assert list(result.status) == [a.status for a in allocations]
    for k, allocation in enumerate(allocations):
        np.testing.assert_allclose(result.forces[k, batch.stance[k]], allocation.forces,
                                   rtol=0.0, atol=1e-9 * batch.instant(k).scale,
                                   err_msg=f"{name} {options} instant {k}")
    statuses = set(result.status)
    assert Status.OUT_OF_REACH in statuses  # the two-foot instants, every allocator
    if options.get("smoothing") and not name.startswith("min-"):
        # the term is there: without it the forces differ
        plain = get_allocator(name, **{**options, "smoothing": 0.0}).allocate_batch(batch)
        assert np.abs(plain.forces - result.forces).max() > 1e-3


def test_the_chained_smoothing_term_is_the_documented_one(batch):
    """qp-force's batch with smoothing beta, against cvxpy: at each instant k with three
    or more feet, min ||F||^2 + beta ||F - F_prev||^2 s.t. C F = W, the pyramid and
    0 <= fz <= 40 N, F_prev the batch's forces of instant k - 1 on instant k's stance legs
    (docs/allocation.md, "Soft allocation": m/2 = 1 for qp-force)."""
    import cvxpy as cp
    from footforce_testing.statics import C_of

    beta = 3.0
    result = get_allocator("qp-force", smoothing=beta).allocate_batch(batch)
    checked = 0
    for k in range(1, len(batch)):
        stance = batch.stance[k]
        if stance.sum() < 3 or result.status[k] is not Status.OPTIMAL:
            continue
        previous = result.forces[k - 1, stance]
        n = int(stance.sum())
        F = cp.Variable((n, 3))
        f = cp.reshape(F, 3 * n, order="C")
        cost = cp.sum_squares(f) + beta * cp.sum_squares(f - previous.ravel())
        constraints = [C_of(batch.feet[k, stance]) @ f == batch.wrench[k], F[:, 2] >= 0,
                       F[:, 2] <= 40.0, cp.abs(F[:, 0]) <= 0.6 * F[:, 2],
                       cp.abs(F[:, 1]) <= 0.6 * F[:, 2]]
        cp.Problem(cp.Minimize(cost), constraints).solve(
            solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
        np.testing.assert_allclose(result.forces[k, stance], F.value, atol=1e-6 * 14.6,
                                   err_msg=f"instant {k}")
        checked += 1
    assert checked >= 10
