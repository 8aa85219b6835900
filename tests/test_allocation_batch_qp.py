"""A QP allocator's batch path against the same instants allocated one by one."""

import numpy as np
import pytest

from footforce import dynamics
from footforce.allocation import get_allocator
from footforce.benchmarks.problems import batch_problem
from test_allocation_replay import assert_same_fields


@pytest.fixture(scope="module")
def trajectories():
    """The paper's walk with tight torque limits (0.9 of the largest joint torque of
    its min-force forces) and Go1's walk with its URDF's effort limits, mu = 0.6."""
    paper = dynamics.walk(dynamics.load_config("paper", warn_unphysical=False))
    free = get_allocator("min-force").allocate_batch(batch_problem(paper))
    limit = 0.9 * np.abs(free.joint_torques()).max()
    go1_config = dynamics.load_config("go1")
    return {"paper": batch_problem(paper, mu=0.6, torque_limits=limit),
            "go1": batch_problem(dynamics.walk(go1_config), mu=0.6,
                                 torque_limits=go1_config.robot.torque_limits)}


def test_instants_are_the_problems_of_instant(trajectories):
    batch = trajectories["go1"]
    for k, problem in enumerate(batch.instants()):
        single = batch.instant(k)
        for name in ["feet", "wrench", "jacobians", "rotations", "joint_rates",
                     "free_torques", "torque_limits", "joule_weights", "normals"]:
            a, b = getattr(problem, name), getattr(single, name)
            assert (a is None) == (b is None) and (a is None or np.array_equal(a, b)), name
        assert_same_fields(problem, single)  # every constructor field, mu and cone included
        assert problem.structure == single.structure and problem.scale == single.scale
        np.testing.assert_array_equal(problem.contact_map(), single.contact_map())
        np.testing.assert_array_equal(problem.equilibrium_matrix(), single.equilibrium_matrix())
        assert not problem.equilibrium_matrix().flags.writeable


@pytest.mark.parametrize("trajectory", ["paper", "go1"])
@pytest.mark.parametrize("name", ["qp-force", "qp-torque", "qp-power", "qp-joule"])
def test_batch_equals_the_instants_one_by_one(trajectories, trajectory, name):
    batch = trajectories[trajectory]
    result = get_allocator(name).allocate_batch(batch)
    single = get_allocator(name)
    allocations = [single.allocate(batch.instant(k)) for k in range(len(batch))]
    assert list(result.status) == [a.status for a in allocations]
    assert result.reason == [a.reason for a in allocations]
    for k, allocation in enumerate(allocations):
        np.testing.assert_array_equal(result.forces[k, batch.stance[k]], allocation.forces)
    assert result.ok_mask.any()
