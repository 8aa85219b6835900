"""A URDF with joints on no leg (example-robot-data's B1 with a Z1 arm): the arm is locked at
its neutral posture and rides on the trunk; the robot's dynamics are the full URDF's with the
arm held there, checked against Pinocchio's model of the whole URDF."""

from __future__ import annotations

import numpy as np
import pytest

from footforce.dynamics.robot import pinocchio
from footforce.dynamics.urdf import LockedJointsWarning, resolve_urdf, urdf_robot

FEET = ("FL_foot", "FR_foot", "RL_foot", "RR_foot")
ARM = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "jointGripper"]


@pytest.fixture(scope="module")
def models():
    pin = pinocchio()
    path = resolve_urdf("b1-z1")
    with pytest.warns(LockedJointsWarning, match=r"b1-z1\.urdf: joints on no leg locked .*" + repr(ARM).replace("[", r"\[")
                      .replace("]", r"\]")):
        robot = urdf_robot(path, FEET)
    return robot, pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())


def test_the_arm_rides_on_the_trunk(models):
    robot, full = models
    assert [robot.model.names[j] for j in range(2, robot.model.njoints)] == [n for n in full.names[2:] if n not in ARM]
    assert robot.total_mass == pytest.approx(sum(i.mass for i in full.inertias), rel=1e-12)


def test_dynamics_are_the_full_urdf_with_the_arm_held(models):
    pin = pinocchio()
    robot, full = models
    reduced = robot.model
    rng = np.random.default_rng(3)
    q_r = pin.randomConfiguration(reduced, -np.ones(reduced.nq), np.ones(reduced.nq))
    v_r, a_r = rng.standard_normal(reduced.nv), rng.standard_normal(reduced.nv)
    # the same state of the whole URDF: the arm at zero (its neutral posture, inside its limits)
    q_f, v_f, a_f = pin.neutral(full), np.zeros(full.nv), np.zeros(full.nv)
    for j in range(1, reduced.njoints):
        jf = full.getJointId(reduced.names[j])
        jr = reduced.joints[j]
        q_f[full.joints[jf].idx_q:full.joints[jf].idx_q + jr.nq] = q_r[jr.idx_q:jr.idx_q + jr.nq]
        v_f[full.joints[jf].idx_v:full.joints[jf].idx_v + jr.nv] = v_r[jr.idx_v:jr.idx_v + jr.nv]
        a_f[full.joints[jf].idx_v:full.joints[jf].idx_v + jr.nv] = a_r[jr.idx_v:jr.idx_v + jr.nv]
    tau_r = pin.rnea(reduced, reduced.createData(), q_r, v_r, a_r)
    tau_f = pin.rnea(full, full.createData(), q_f, v_f, a_f)
    kept = [full.joints[full.getJointId(reduced.names[j])] for j in range(1, reduced.njoints)]
    rows = np.concatenate([np.arange(j.idx_v, j.idx_v + j.nv) for j in kept])
    np.testing.assert_allclose(tau_r, tau_f[rows], rtol=1e-10, atol=1e-9)
