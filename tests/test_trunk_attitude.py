"""The trunk controller on a plan that turns the trunk ([plan] method = "centroidal"): the
plan's body-frame wrench and feet read in world axes (the feet against Pinocchio's forward
kinematics at the planned trunk pose), and the attitude loop around the planned
orientation -- against rotations written out here with scipy."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.filterwarnings("ignore::footforce.dynamics.motors.MotorDataWarning")
from scipy.spatial.transform import Rotation

from footforce import dynamics
from footforce.control.trunk_controller import TrunkController, TrunkGains


@pytest.fixture(scope="module")
def controller(tmp_path_factory):
    path = tmp_path_factory.mktemp("go1") / "go1_two_keys.toml"
    path.write_text('[robot]\nurdf = "go1"\nfeet = ["FL_foot", "FR_foot", "RL_foot", "RR_foot"]\n')
    config = dynamics.load_config(path, gait="trot")
    trajectory = dynamics.walk(config)
    assert not np.allclose(trajectory.base_orientation, np.eye(3))  # the plan turns the trunk
    return TrunkController(trajectory, TrunkGains())


def test_the_plan_is_read_in_world_axes(controller):
    traj = controller.traj
    i = int(np.argmax(np.abs(Rotation.from_matrix(traj.base_orientation).as_rotvec()).sum(axis=1)))
    R = traj.base_orientation[i]
    wrench, feet, (R_ref, omega_ref) = controller.planned(i)
    np.testing.assert_allclose(wrench[:3], R @ traj.wrench[i, :3], atol=1e-12)
    np.testing.assert_allclose(wrench[3:], R @ traj.wrench[i, 3:], atol=1e-12)
    # the feet where Pinocchio's forward kinematics puts them with the trunk at its planned pose
    pin, model, data = controller.pin, controller.model, controller.data
    q = controller.evaluator.configuration(traj.q[i])
    q[:3], q[3:7] = traj.base_position[i], Rotation.from_matrix(R).as_quat()  # Pinocchio's (x, y, z, w)
    pin.framesForwardKinematics(model, data, q)
    world = np.array([data.oMf[f].translation - q[:3] for f in controller.robot.foot_frames])
    np.testing.assert_allclose(feet, world, atol=1e-12)
    np.testing.assert_array_equal(R_ref, R)
    np.testing.assert_array_equal(omega_ref, traj.base_angular_velocity[i])


def test_the_attitude_loop_acts_on_the_error_from_the_plan(controller):
    """At the planned state the wrench is the feedforward; tilted by delta about world x
    from the planned orientation, the moment gains I_world (wr_x^2 (-delta, 0, 0))."""
    traj, ev = controller.traj, controller.evaluator
    i = len(traj) // 3
    feedforward, _, (R_ref, omega_ref) = controller.planned(i)
    base, base_velocity = traj.base_position[i], traj.base_velocity[i]

    def state(R):
        q = ev.configuration(traj.q[i])
        q[:3], q[3:7] = base, Rotation.from_matrix(R).as_quat()  # Pinocchio's (x, y, z, w)
        v = ev.velocity(traj.qd[i])
        v[:3], v[3:6] = R.T @ base_velocity, R.T @ omega_ref  # body-frame free-flyer rates
        return q, v

    at_plan = controller.wrench(*state(R_ref), base, base_velocity, feedforward, 0.0, (R_ref, omega_ref))
    np.testing.assert_allclose(at_plan, feedforward, atol=1e-9)
    delta = 0.02
    R = Rotation.from_rotvec([delta, 0.0, 0.0]).as_matrix() @ R_ref
    tilted = controller.wrench(*state(R), base, base_velocity, feedforward, 0.0, (R_ref, omega_ref))
    inertia_world = R @ controller.inertia @ R.T
    expected = inertia_world @ (controller.wr2 * np.array([-delta, 0.0, 0.0]))
    np.testing.assert_allclose(tilted[3:] - feedforward[3:], expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tilted[:3], feedforward[:3], atol=1e-9)
