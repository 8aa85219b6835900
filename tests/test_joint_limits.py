"""Leg postures inside the URDF's joint limits: the inverse kinematics projects every Newton
step into them (unprojected, HyQ's and ANYmal C's hind legs wandered to a branch outside
them, hundreds of radians round), and a derived body height the legs cannot carry within
them is raised (HyQ's thighs at 2/3 l). Checked against Pinocchio's model of the URDF, read
here on its own."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from footforce import dynamics, errors
from footforce.benchmarks.plans import robot_config
from footforce.dynamics import derive
from footforce.dynamics.floating_base import Evaluator
from footforce.dynamics.robot import pinocchio


def loaded(robot, gait, folder, overrides=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no motor data: said once, not measured here
        config = robot_config(robot, gait, folder)
    return config.with_overrides(overrides, config.name) if overrides else config


@pytest.mark.slow
@pytest.mark.parametrize("robot, gait", [("hyq", "wave"), ("hyq", "trot"), ("anymal_c", "wave"), ("anymal_c", "trot")])
def test_planned_legs_stay_inside_the_joint_limits_and_reach_their_feet(tmp_path, robot, gait):
    config = loaded(robot, gait, tmp_path)
    trajectory = dynamics.walk(config)
    pin = pinocchio()
    model = pin.buildModelFromUrdf(str(config.robot.path), pin.JointModelFreeFlyer())
    data = model.createData()
    names = config.robot.joint_names
    joints = [[model.joints[model.getJointId(str(n))] for n in leg] for leg in names]
    lower = np.array([[model.lowerPositionLimit[j.idx_q] for j in leg] for leg in joints])
    upper = np.array([[model.upperPositionLimit[j.idx_q] for j in leg] for leg in joints])
    assert np.all(trajectory.q >= lower - 1e-12) and np.all(trajectory.q <= upper + 1e-12)
    for k in range(0, len(trajectory), 50):  # the feet where the legs put them, body frame
        q = pin.neutral(model)
        for leg, js in enumerate(joints):
            for j, joint in enumerate(js):
                q[joint.idx_q] = trajectory.q[k, leg, j]
        pin.framesForwardKinematics(model, data, q)
        feet = [data.oMf[model.getFrameId(f)].translation for f in config.robot.feet]
        np.testing.assert_allclose(feet, trajectory.feet[k], atol=1e-9)


def test_hyq_is_raised_where_its_thighs_reach(tmp_path):
    config = loaded("hyq", "trot", tmp_path)
    rule = derive.rule_height(derive.measures(config.robot))
    assert config.gait.body_height > rule
    assert "gait.body_height" in config.derived
    with pytest.raises(errors.ConfigError, match=r"'lh_foot' .* within its joint limits"):
        dynamics.walk(config.with_overrides({"gait.body_height": rule, "plan.method": "level"}, "hyq"))


def test_the_rule_height_stays_where_the_legs_reach(tmp_path):
    for robot in ("go1-urdf", "anymal_c"):
        config = loaded(robot, "wave", tmp_path)
        assert config.gait.body_height == derive.rule_height(derive.measures(config.robot))


def test_a_target_beyond_the_limits_is_unreachable(tmp_path):
    config = loaded("go1-urdf", "wave", tmp_path)
    evaluator = Evaluator(config.robot)
    reach = evaluator.inverse_kinematics(0, np.array([[0.19, 0.13, -0.28]]))
    lower, upper = config.robot.joint_limits
    assert np.all(reach[0] >= lower[0]) and np.all(reach[0] <= upper[0])
    with pytest.raises(errors.UnreachableError, match=r"within its joint limits"):
        # 0.405 m below the hip: within the leg's 0.426 m, but Go1's knee bends at least 0.888 rad (0.385 m)
        evaluator.inverse_kinematics(0, np.array([[0.19, 0.13, -0.405]]))
