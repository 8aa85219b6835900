"""The paper's approaches 1-3 against their formulas, written out here independently."""

import numpy as np
import pytest

from footforce.allocation import AllocationProblem, BatchProblem, Status, get_allocator
from footforce_testing.statics import C_of, D_of


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("seed", range(5))
def test_min_force_is_pseudo_inverse(make_instant, n, seed):
    arrays = make_instant(np.random.default_rng(seed), n)
    C, W = C_of(arrays["feet"]), arrays["wrench"]
    expected = C.T @ np.linalg.solve(C @ C.T, W)
    allocation = get_allocator("min-force").allocate(AllocationProblem(**arrays))
    assert allocation.status is Status.OPTIMAL
    np.testing.assert_allclose(allocation.forces.ravel(), expected, atol=1e-10)
    assert allocation.wrench_residual() < 1e-10


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("seed", range(5))
def test_min_torque_is_paper_formula(make_instant, n, seed):
    arrays = make_instant(np.random.default_rng(seed), n)
    C, W, D = C_of(arrays["feet"]), arrays["wrench"], D_of(arrays)
    CD = C @ D
    tau = CD.T @ np.linalg.solve(CD @ CD.T, W)
    allocation = get_allocator("min-torque").allocate(AllocationProblem(**arrays))
    np.testing.assert_allclose(allocation.forces.ravel(), D @ tau, atol=1e-9)
    np.testing.assert_allclose(allocation.contact_torques.ravel(), tau, atol=1e-10)


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("seed", range(5))
def test_min_power_is_paper_V_formula_at_nonzero_rates(make_instant, n, seed):
    arrays = make_instant(np.random.default_rng(seed), n)
    C, W, D = C_of(arrays["feet"]), arrays["wrench"], D_of(arrays)
    V = np.diag(1.0 / arrays["joint_rates"].ravel())
    CDV = C @ D @ V
    P = CDV.T @ np.linalg.solve(CDV @ CDV.T, W)  # joint powers, paper eq. 19
    expected = D @ V @ P
    allocation = get_allocator("min-power", eps=1e-14).allocate(AllocationProblem(**arrays))
    np.testing.assert_allclose(allocation.forces.ravel(), expected, rtol=1e-6, atol=1e-8)
    # the default eps = 1e-8 stays within 1e-6 N of the paper's formula here
    default = get_allocator("min-power").allocate(AllocationProblem(**arrays))
    np.testing.assert_allclose(default.forces.ravel(), expected, atol=1e-5)


@pytest.mark.parametrize("zeros", [1, 3])
def test_min_power_finite_at_zero_rates_and_continuous(make_instant, zeros):
    arrays = make_instant(np.random.default_rng(7), 4, zero_rate_joints=zeros)
    allocation = get_allocator("min-power").allocate(AllocationProblem(**arrays))
    assert allocation.status is Status.OPTIMAL
    assert np.isfinite(allocation.forces).all()
    assert allocation.wrench_residual() < 1e-6
    # the weighted form written out: min sum (qd^2 + eps) tau^2 s.t. C D tau = W
    eps = 1e-8
    C, W, D = C_of(arrays["feet"]), arrays["wrench"], D_of(arrays)
    Winv = np.diag(1.0 / (arrays["joint_rates"].ravel() ** 2 + eps))
    CD = C @ D
    tau = Winv @ CD.T @ np.linalg.solve(CD @ Winv @ CD.T, W)
    np.testing.assert_allclose(allocation.forces.ravel(), D @ tau, rtol=1e-5, atol=1e-6)
    # and it is the limit of nonzero rates tending to zero: the gap shrinks like rate^2
    gaps = []
    for rate in (1e-1, 1e-2, 1e-3, 1e-4):
        nearby = dict(arrays, joint_rates=np.where(arrays["joint_rates"] == 0, rate,
                                                   arrays["joint_rates"]))
        near = get_allocator("min-power").allocate(AllocationProblem(**nearby))
        gaps.append(np.abs(near.forces - allocation.forces).max())
    assert all(later < earlier / 50 for earlier, later in zip(gaps, gaps[1:])), gaps
    assert gaps[-1] < 1e-6


@pytest.mark.parametrize("name", ["min-force", "min-torque", "min-power"])
def test_two_feet_out_of_reach_reports_least_squares(make_instant, name):
    arrays = make_instant(np.random.default_rng(3), 2)
    allocation = get_allocator(name).allocate(AllocationProblem(**arrays))
    assert allocation.status is Status.OUT_OF_REACH and not allocation.status.ok
    assert "residual" in allocation.reason
    assert np.isfinite(allocation.forces).all()
    # least squares: the residual is orthogonal to the range of C
    C = C_of(arrays["feet"])
    r = C @ allocation.forces.ravel() - arrays["wrench"]
    np.testing.assert_allclose(C.T @ r, 0.0, atol=1e-9)
    assert allocation.wrench_residual() == pytest.approx(np.abs(r).max())
    # and the weighted minimum-norm one among them: L (C L)^+ W
    Lw = _weight_factor(name, arrays)
    np.testing.assert_allclose(allocation.forces.ravel(),
                               Lw @ np.linalg.pinv(C @ Lw) @ arrays["wrench"], atol=1e-9)


def test_two_feet_reachable_wrench_is_optimal(make_instant):
    arrays = make_instant(np.random.default_rng(4), 2)
    C = C_of(arrays["feet"])
    pushing = np.random.default_rng(5).normal(size=6) + [0, 0, 7.0, 0, 0, 7.0]  # fz > 0
    reachable = C @ pushing
    allocation = get_allocator("min-force").allocate(
        AllocationProblem(**dict(arrays, wrench=reachable)))
    assert allocation.status is Status.OPTIMAL
    np.testing.assert_allclose(allocation.forces.ravel(), np.linalg.pinv(C) @ reachable,
                               atol=1e-9)


@pytest.mark.parametrize("n", [0, 1])
def test_fewer_than_two_feet_with_zero_wrench_gives_zero_forces(make_instant, n):
    arrays = make_instant(np.random.default_rng(0), n)
    arrays["wrench"] = np.zeros(6)
    for name in ["min-force", "min-torque", "min-power", "qp-force", "qp-power"]:
        allocation = get_allocator(name).allocate(AllocationProblem(**arrays))
        assert allocation.status is Status.OPTIMAL, name
        np.testing.assert_array_equal(allocation.forces, np.zeros((n, 3)))


def _trajectory(make_instant, N=60, seed=11):
    rng = np.random.default_rng(seed)
    L = 4
    arrays = [make_instant(rng, L) for _ in range(N)]
    stance = np.ones((N, L), bool)
    stance[np.arange(N), rng.integers(0, L, N)] = False  # three feet at a time
    stance[::7] = True
    stance[3, :2] = False  # two feet: out of reach
    stack = {k: np.stack([a[k] for a in arrays]) for k in arrays[0]}
    return BatchProblem(stack["feet"], stance, stack["wrench"],
                        jacobians=stack["jacobians"], rotations=stack["rotations"],
                        joint_rates=stack["joint_rates"], free_torques=stack["free_torques"])


@pytest.mark.parametrize("name", ["min-force", "min-torque", "min-power"])
def test_batched_closed_form_equals_per_instant(make_instant, name):
    batch = _trajectory(make_instant)
    allocator = get_allocator(name)
    result = allocator.allocate_batch(batch)
    singles = [allocator.allocate(batch.instant(k)) for k in range(len(batch))]
    for k, single in enumerate(singles):
        np.testing.assert_allclose(result.forces[k][batch.stance[k]], single.forces,
                                   atol=1e-9, err_msg=f"instant {k}")
        np.testing.assert_array_equal(result.forces[k][~batch.stance[k]], 0.0)
        np.testing.assert_allclose(result.contact_torques[k][batch.stance[k]],
                                   single.contact_torques, atol=1e-10)
        assert result.status[k] is single.status
    assert result.status[3] is Status.OUT_OF_REACH and result.reason[3]
    assert result.solved_mask.sum() == len(batch) - 1
    assert 0 < result.ok_mask.sum() < len(batch) - 1  # random instants: some pull or slip
    np.testing.assert_allclose(result.wrench_residual()[result.solved_mask], 0.0, atol=1e-6)
    # eq. (20): every joint, the swing legs' torque the free torque (no force on them)
    swing = np.abs(batch.free_torques * batch.joint_rates * ~batch.stance[..., None])
    np.testing.assert_allclose(result.power(), [single.stance_power() + swing[k].sum()
                                                for k, single in enumerate(singles)], rtol=1e-9)
    assert (swing.sum(axis=(1, 2)) > 0).any()  # the swing legs count


def _weight_factor(name, arrays, eps=1e-8):
    """L of Q = L L^T written out: I, D = blockdiag(R_i J_i^-T), or D diag(qd^2 + eps)^-1/2."""
    if name == "min-force":
        return np.eye(3 * len(arrays["feet"]))
    D = D_of(arrays)
    if name == "min-torque":
        return D
    return D @ np.diag(1.0 / np.sqrt(arrays["joint_rates"].ravel() ** 2 + eps))


def _mixed_batch(make_instant, N=40, L=5, seed=21):
    """L legs, 3 to L stance feet per instant; instant 6 has its three stance feet on a
    line (C of rank 5), instant 9 all L."""
    rng = np.random.default_rng(seed)
    arrays = [make_instant(rng, L) for _ in range(N)]
    stance = np.zeros((N, L), bool)
    for k in range(N):
        stance[k, rng.choice(L, rng.integers(3, L + 1), replace=False)] = True
    stance[6], stance[9] = [True, False, True, True, False], True
    arrays[6]["feet"][[0, 2, 3]] = [[0.2, 0.1, -0.13], [0.0, 0.1, -0.13], [-0.15, 0.1, -0.13]]
    stack = {k: np.stack([a[k] for a in arrays]) for k in arrays[0]}
    batch = BatchProblem(stack["feet"], stance, stack["wrench"], jacobians=stack["jacobians"],
                         rotations=stack["rotations"], joint_rates=stack["joint_rates"])
    return batch, [{k: v if k == "wrench" else v[stance[i]] for k, v in a.items()}
                   for i, a in enumerate(arrays)]


@pytest.mark.parametrize("name", ["min-force", "min-torque", "min-power"])
def test_batch_of_mixed_stance_counts_is_the_dense_formula(make_instant, name):
    batch, instants = _mixed_batch(make_instant)
    result = get_allocator(name).allocate_batch(batch)
    assert len({int(n) for n in batch.stance.sum(axis=1)}) == 3  # 3, 4 and 5 feet
    for k, arrays in enumerate(instants):
        C, W, Lw = C_of(arrays["feet"]), arrays["wrench"], _weight_factor(name, arrays)
        if k == 6:  # collinear feet: the least-squares forces L (C L)^+ W, out of reach
            expected = Lw @ np.linalg.pinv(C @ Lw) @ W
            assert np.linalg.matrix_rank(C) == 5
            assert result.status[k] is Status.OUT_OF_REACH
            residual = np.abs(C @ expected - W).max()
            assert residual > 1e-3 and f"{residual:.3e}" in result.reason[k]
        else:
            Q = Lw @ Lw.T
            expected = Q @ C.T @ np.linalg.solve(C @ Q @ C.T, W)
            assert result.status[k].solved, k
        np.testing.assert_allclose(result.forces[k][batch.stance[k]].ravel(), expected,
                                   atol=1e-9, err_msg=f"instant {k}")
        np.testing.assert_array_equal(result.forces[k][~batch.stance[k]], 0.0)
    single = get_allocator(name).allocate(batch.instant(6))
    assert single.status is Status.OUT_OF_REACH
    np.testing.assert_allclose(single.forces, result.forces[6][batch.stance[6]], atol=1e-12)


@pytest.mark.parametrize("name", ["min-torque", "min-power"])
def test_batch_singular_legs_are_found_by_instant_and_leg_not_stance_slot(make_instant, name):
    """Singular stance legs are answered (the least-force rule), each instant as it is
    alone; a swing leg's singular Jacobian does not count, and an instant's singular leg is
    its stance slot's (instant 7's leg 3 is its second stance foot)."""
    batch, _ = _mixed_batch(make_instant)
    jacobians, stance = batch.jacobians.copy(), batch.stance.copy()
    jacobians[4, 3, :, 2] = 0.0  # a swing leg's singular Jacobian does not matter
    stance[4, 3] = False
    jacobians[7, 3] = jacobians[7, 3, :, [0, 1, 1]].T  # two equal columns: det J = 0
    stance[7] = [False, True, False, True, True]  # leg 3 is the second stance foot
    jacobians[30, 1, :, 2] = 0.0
    stance[30, 1] = True
    bad = BatchProblem(batch.feet, stance, batch.wrench, jacobians=jacobians,
                       rotations=batch.rotations, joint_rates=batch.joint_rates)
    instants = bad.instants()
    assert instants[7].singular_legs().tolist() == [False, True, False]
    assert not instants[4].singular_legs().any() and instants[30].singular_legs()[1]
    together = get_allocator(name).allocate_batch(bad)
    for k in (4, 7, 30):
        alone = get_allocator(name).allocate(bad.instant(k))
        assert together.status[k] is alone.status
        np.testing.assert_allclose(together.forces[k][stance[k]], alone.forces, rtol=1e-9,
                                   atol=1e-9)
    assert get_allocator("min-force").allocate_batch(bad).solved_mask.sum() == len(batch) - 1


