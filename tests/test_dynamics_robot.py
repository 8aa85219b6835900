"""One robot type: the paper's DH robot as a Pinocchio model, against the paper's own method.

References, each independent of the shared (Pinocchio) path :func:`dynamics.walk` takes:
the Lagrange-Euler dynamics of eq. (10) (:class:`dynamics.LegModel`), the paper leg's DH
forward kinematics and Jacobian (eq. 9), and a Pinocchio model of one leg built separately
in the tests (``footforce_testing.pinocchio_leg``).
"""

from __future__ import annotations

import numpy as np
import pytest

from footforce import allocation, dynamics
from footforce_testing import pinocchio_leg

CASES = {
    "paper": {},
    "paper-match": {"gait.swing_end_rates": "match"},
    "paper-knee-down": {"robot.knee": "down"},
    "paper-trot": {"gait.duty_factor": 0.5, "gait.liftoff_phases": [0.0, 0.5, 0.5, 0.0], "gait.dt": 0.004},
    # another DH leg, with no closed-form IK: damped Newton, knee branch from robot.knee
    "twisted-knee-down": {"robot.link_twists_deg": [90.0, 0.0, 5.0], "robot.knee": "down", "gait.dt": 0.004},
}


@pytest.fixture(scope="module", params=sorted(CASES))
def walked(request):
    config = dynamics.load_config("paper", CASES[request.param], warn_unphysical=False)
    return config, dynamics.walk(config)


def test_one_type_for_both_builders():
    dh = dynamics.load_config("paper", warn_unphysical=False).robot
    urdf = dynamics.load_config("go1").robot
    assert type(dh) is type(urdf) is dynamics.Robot
    assert dh.joint_names[0].tolist() == ["LF_q1", "LF_q2", "LF_q3"] and dh.feet[3] == "RH_foot"
    assert dh.total_mass == pytest.approx(0.297 + 4 * (0.152 + 0.040 + 0.106), rel=1e-15)
    np.testing.assert_array_equal(dh.torque_limits, np.inf)


def test_free_torques_are_eq_10_along_the_whole_gait(walked):
    """The walk's free torques (Pinocchio RNEA leg rows) = the paper's Lagrange-Euler
    M θ̈ + H + G with gravity in each leg frame, to 1e-12 relative at every sample."""
    config, traj = walked
    leg, R = config.robot.leg, config.robot.rotations
    gravity_leg = np.einsum("lji,j->li", R, [0.0, 0.0, -config.wrench.gravity])
    expected = leg.inverse_dynamics(traj.q, traj.qd, traj.qdd, gravity=gravity_leg[None])
    scale = np.abs(expected).max()
    np.testing.assert_allclose(traj.free_torques, expected, rtol=0, atol=1e-12 * scale)


def test_feet_and_jacobians_are_the_dh_ones(walked):
    """Feet (body frame) and leg-frame Jacobians = the DH forward kinematics and eq. (9); the
    knee on the configured branch."""
    config, traj = walked
    robot = config.robot
    assert np.all(np.sign(traj.q[..., 2]) == (1 if robot.knee == "down" else -1))
    p_leg, J_leg = robot.leg.foot_and_jacobian(traj.q)
    np.testing.assert_allclose(traj.feet, np.einsum("lij,nlj->nli", robot.rotations, p_leg) + robot.hips, atol=1e-15)
    np.testing.assert_allclose(traj.jacobians, J_leg, atol=1e-15)
    np.testing.assert_array_equal(traj.rotations, robot.rotations)


def test_the_model_is_the_separately_built_pinocchio_leg():
    """Each leg of the DH robot's model, at random states, against a one-leg Pinocchio model
    built in the tests from the same DH rows (leg frame {0} as its world)."""
    config = dynamics.load_config("paper", warn_unphysical=False)
    robot = config.robot
    reference = pinocchio_leg.build(robot.leg, gravity=(0.0, 0.0, -9.81))
    import pinocchio as pin

    model = robot.model.copy()
    model.gravity.linear = np.array([0.0, 0.0, -9.81])  # legs' z0 is vertical: same gravity in leg frames
    data = model.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q_legs, qd_legs, qdd_legs = (rng.uniform(-1.5, 1.5, (4, 3)) for _ in range(3))
        q, v, a = pin.neutral(model), np.zeros(model.nv), np.zeros(model.nv)
        q[robot.q_index], v[robot.v_index], a[robot.v_index] = q_legs, qd_legs, qdd_legs
        tau = pin.rnea(model, data, q, v, a)  # trunk fixed in the world (v = a = 0 on the free flyer)
        pin.framesForwardKinematics(model, data, q)
        for i in range(4):
            np.testing.assert_allclose(tau[robot.v_index[i]], reference.rnea(q_legs[i], qd_legs[i], qdd_legs[i]),
                                       rtol=0, atol=1e-13)
            foot = data.oMf[robot.foot_frames[i]].translation
            expected = robot.rotations[i] @ reference.foot_position(q_legs[i]) + robot.hips[i]
            np.testing.assert_allclose(foot, expected, atol=1e-15)


@pytest.mark.slow
def test_table_3_on_the_paper_method_equals_the_shared_path():
    """Table 3's three powers from the walk and from the paper's own chain (eq. 9 Jacobians,
    eq. 10 free torques) agree to 1e-12 relative: the one robot path moves no number."""
    config = dynamics.load_config("paper", warn_unphysical=False)
    traj = dynamics.walk(config)
    leg, R = config.robot.leg, config.robot.rotations
    gravity_leg = np.einsum("lji,j->li", R, [0.0, 0.0, -config.wrench.gravity])
    paper_J = leg.jacobian(traj.q)
    paper_free = leg.inverse_dynamics(traj.q, traj.qd, traj.qdd, gravity=gravity_leg[None])
    for name in ("min-force", "min-torque", "min-power"):
        allocator = allocation.get_allocator(name)
        powers = []
        for J, free in ((traj.jacobians, traj.free_torques), (paper_J, paper_free)):
            total = 0.0
            for k in range(len(traj)):
                idx = np.flatnonzero(traj.stance[k])
                problem = allocation.AllocationProblem(traj.feet[k, idx], traj.wrench[k], jacobians=J[k, idx],
                                                       rotations=R[idx], joint_rates=traj.qd[k, idx],
                                                       free_torques=free[k, idx])
                tau = free[k].copy()
                tau[idx] = allocator.allocate(problem).joint_torques()
                total += np.abs(tau * traj.qd[k]).sum()
            powers.append(total / len(traj))
        assert powers[0] == pytest.approx(powers[1], rel=1e-12), name
