"""An independent Pinocchio reading of a URDF quadruped at a trajectory's planned states:
the model built straight from the file, joints found by the names the trajectory reports,
the trunk placed where the trajectory plans it. Nothing here calls into ``dynamics``
beyond reading ``config.robot.path``, ``feet`` and ``joint_names``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


class UrdfReference:
    """The whole robot, free-flyer root, gravity ``(0, 0, -g)``; one state at a time."""

    def __init__(self, path, feet, joint_names, gravity=9.81):
        self.model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        self.model.gravity.linear = np.array([0.0, 0.0, -gravity])
        self.data = self.model.createData()
        joints = [[self.model.joints[self.model.getJointId(str(n))] for n in leg] for leg in joint_names]
        self.iq = np.array([[j.idx_q for j in leg] for leg in joints])
        self.iv = np.array([[j.idx_v for j in leg] for leg in joints])
        self.frames = [self.model.getFrameId(name) for name in feet]

    @classmethod
    def of(cls, config):
        robot = config.robot
        return cls(robot.path, robot.feet, robot.joint_names, config.wrench.gravity)

    def state(self, trajectory, k):
        """Pinocchio (q, v, a) of sample k: trunk at ``base_position`` turned by
        ``base_orientation`` R, moving as planned; free-flyer rates are body-frame:
        v = R^T [p', w], a = R^T [p'', w'] - [w_b x v_b, 0]."""
        R = trajectory.base_orientation[k]
        q = pin.neutral(self.model)
        q[:3], q[3:7] = trajectory.base_position[k], pin.Quaternion(R).coeffs()
        q[self.iq] = trajectory.q[k]
        v, a = np.zeros(self.model.nv), np.zeros(self.model.nv)
        v[:3], v[3:6] = R.T @ trajectory.base_velocity[k], R.T @ trajectory.base_angular_velocity[k]
        a[:3] = R.T @ trajectory.base_acceleration[k] - np.cross(v[3:6], v[:3])
        a[3:6] = R.T @ trajectory.base_angular_acceleration[k]
        v[self.iv], a[self.iv] = trajectory.qd[k], trajectory.qdd[k]
        return q, v, a

    def feet_and_jacobians(self, q):
        """Foot origins relative to the trunk origin (4, 3) and full LOCAL_WORLD_ALIGNED
        linear Jacobians (4, 3, nv)."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        feet = np.array([self.data.oMf[f].translation - q[:3] for f in self.frames])
        jac = np.array([pin.getFrameJacobian(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED)[:3] for f in self.frames])
        return feet, jac

    def foot_accelerations(self, q, v, a):
        """Classical world accelerations of the foot origins (4, 3)."""
        pin.forwardKinematics(self.model, self.data, q, v, a)
        return np.array([pin.getFrameClassicalAcceleration(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED).linear
                         for f in self.frames])

    def rnea(self, q, v, a):
        return pin.rnea(self.model, self.data, q, v, a)
