"""Kinematics, inverse kinematics and floating-base inverse dynamics of a
:class:`~dynamics.robot.Robot`, batched over samples through Pinocchio.

States are leg joint arrays ``q, qd, qdd`` of shape (..., 4, 3) [rad, rad/s, rad/s^2]
(legs LF RF LH RH, joints trunk to foot) and, for the dynamics, the trunk's linear
velocity and acceleration (..., 3) in the body frame [m/s, m/s^2]; the trunk is level and
does not turn (docs/conventions.md, "Real robots"). Foot positions are the foot frames'
origins in the body frame (the URDF's root link frame); Jacobians are the foot frames'
``LOCAL_WORLD_ALIGNED`` linear Jacobians restricted to the leg's own joints, which for a
level trunk are body-frame ones.
"""

from __future__ import annotations

import numpy as np

from footforce.dynamics.robot import LEG_NAMES, Robot, pinocchio
from footforce.errors import UnreachableError

#: inverse kinematics: converged when the foot is this close to its target [m]
IK_TOLERANCE = 1e-10
IK_MAX_ITERATIONS = 100
#: Levenberg-Marquardt damping of a step, relative to the squared residual [1/m^2 · m^2]
IK_DAMPING = 1e-6
#: a posture whose smallest Jacobian singular value is below this is stretched [m/rad]
STRETCHED = 1e-3
#: how far an inverse-kinematics start is kept inside the joint limits (share of the range)
LIMIT_MARGIN = 0.05


class Evaluator:
    """One Pinocchio ``Data`` for a robot; each method loops over samples in C++ calls."""

    def __init__(self, robot: Robot, gravity: float = 9.81):
        self.pin = pinocchio()
        self.robot = robot
        self.model = robot.model.copy()
        self.model.gravity.linear = np.array([0.0, 0.0, -gravity])
        self.data = self.model.createData()

    # ------------------------------------------------------------------ states
    def configuration(self, q_legs: np.ndarray) -> np.ndarray:
        """Pinocchio's q for leg angles (4, 3), the trunk at the origin, level."""
        q = self.pin.neutral(self.model)
        q[self.robot.q_index] = q_legs
        return q

    def velocity(self, qd_legs: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio's v (or a) for leg rates (4, 3) and a trunk linear rate (3,), body frame."""
        v = np.zeros(self.model.nv)
        v[self.robot.v_index] = qd_legs
        if base is not None:
            v[:3] = base
        return v

    # ------------------------------------------------------------------ kinematics
    def feet_and_jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Feet (..., 4, 3) [m] and leg Jacobians (..., 4, 3, 3) [m/rad], body frame."""
        pin, model, data, robot = self.pin, self.model, self.data, self.robot
        flat = q.reshape(-1, 4, 3)
        feet, jac = np.zeros(flat.shape), np.zeros(flat.shape + (3,))
        for n, q_legs in enumerate(flat):
            pin.computeJointJacobians(model, data, self.configuration(q_legs))
            pin.updateFramePlacements(model, data)
            for leg, frame in enumerate(robot.foot_frames):
                feet[n, leg] = data.oMf[frame].translation
                J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
                jac[n, leg] = J[:3, robot.v_index[leg]]
        return feet.reshape(q.shape), jac.reshape(q.shape + (3,))

    def bias_accelerations(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """J̇ q̇ of every foot, body frame, (..., 4, 3) [m/s^2]: the foot's acceleration
        relative to the trunk at zero joint acceleration."""
        pin, model, data, robot = self.pin, self.model, self.data, self.robot
        flat_q, flat_qd = q.reshape(-1, 4, 3), qd.reshape(-1, 4, 3)
        out = np.zeros(flat_q.shape)
        zero = np.zeros(model.nv)
        for n in range(len(flat_q)):
            pin.forwardKinematics(model, data, self.configuration(flat_q[n]), self.velocity(flat_qd[n]), zero)
            for leg, frame in enumerate(robot.foot_frames):
                out[n, leg] = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED).linear
        return out.reshape(q.shape)

    # ------------------------------------------------------------------ dynamics
    def inverse_dynamics(self, q, qd, qdd, base_velocity, base_acceleration) -> tuple[np.ndarray, np.ndarray]:
        """RNEA of the whole robot: the trunk rows (..., 6) (force [N], then moment about
        the body origin [N m], body frame) and the leg rows (..., 4, 3) [N m]."""
        pin, model, data, robot = self.pin, self.model, self.data, self.robot
        lead = q.shape[:-2]
        flat = [np.reshape(a, (-1,) + a.shape[len(lead):]) for a in (q, qd, qdd)]
        vb = np.broadcast_to(base_velocity, lead + (3,)).reshape(-1, 3)
        ab = np.broadcast_to(base_acceleration, lead + (3,)).reshape(-1, 3)
        trunk, legs = np.zeros((len(flat[0]), 6)), np.zeros(flat[0].shape)
        for n in range(len(flat[0])):
            tau = pin.rnea(model, data, self.configuration(flat[0][n]), self.velocity(flat[1][n], vb[n]),
                           self.velocity(flat[2][n], ab[n]))
            trunk[n], legs[n] = tau[:6], tau[robot.v_index]
        return trunk.reshape(lead + (6,)), legs.reshape(lead + (4, 3))

    def center_of_mass(self, q: np.ndarray) -> np.ndarray:
        """The whole robot's centre of mass in the body frame, (..., 3) [m]."""
        flat = q.reshape(-1, 4, 3)
        out = np.array([self.pin.centerOfMass(self.model, self.data, self.configuration(q_legs)) for q_legs in flat])
        return out.reshape(q.shape[:-2] + (3,))

    # ------------------------------------------------------------------ inverse kinematics
    def ik_start(self, leg: int) -> np.ndarray:
        """Where leg ``leg``'s Newton iterations start (which picks its knee branch): the
        URDF's zero posture moved inside the joint limits, its last joint bent by -0.5 rad
        if that leaves the leg stretched; a DH leg's last joint bent by 0.5 rad towards its
        knee branch (:attr:`~dynamics.robot.Robot.knee`: "up" -, "down" +). (3,) [rad]"""
        lower, upper = (limit[leg] for limit in self.robot.joint_limits)
        margin = LIMIT_MARGIN * np.where(np.isfinite(upper - lower), upper - lower, 0.0)
        start = np.clip(0.0, lower + margin, upper - margin)
        q = np.zeros((4, 3))
        q[leg] = start
        if self.robot.knee is not None or np.linalg.svd(self.feet_and_jacobians(q)[1][leg], compute_uv=False)[-1] < STRETCHED:
            bend = 0.5 if self.robot.knee == "down" else -0.5
            start[2] = np.clip(start[2] + bend, lower[2] + margin[2], upper[2] - margin[2])
        return start

    def inverse_kinematics(self, leg: int, targets: np.ndarray, starts: np.ndarray | None = None) -> np.ndarray:
        """Joint angles (n, 3) [rad] putting foot ``leg``'s frame at ``targets`` (n, 3) [m,
        body frame]: the leg's closed form where it has one (the paper's leg,
        :attr:`~dynamics.robot.Robot.closed_form_ik`), else damped Newton to
        :data:`IK_TOLERANCE`, each step projected into the joint limits, each solve
        warm-started from the previous one (targets along a path), or from its own row of
        ``starts`` (n, 3) [rad] where given (a path solved before, moved a little); the first
        from :meth:`ik_start`, or where that stalls at a limit from the knee bent the other
        way (unprojected, from one start, HyQ's and ANYmal C's hind legs wandered to a branch
        outside their limits, hundreds of radians round). Raises UnreachableError naming the
        foot."""
        robot = self.robot
        if robot.closed_form_ik is not None:
            return robot.closed_form_ik(leg, targets)
        out = np.zeros((len(targets), 3))
        q = None
        for n, target in enumerate(targets):
            if starts is not None:
                tries = [starts[n]]
            elif q is None:
                tries = self._ik_starts(leg)
            else:
                tries = [q]
            for start in tries:
                q, error = self._newton(leg, target, start)
                if error < IK_TOLERANCE:
                    break
            else:
                raise UnreachableError(
                    f"the {LEG_NAMES[leg]} foot {robot.feet[leg]!r} cannot reach {np.round(target, 4).tolist()} m "
                    f"(body frame) within its joint limits: {error:.3g} m short after {IK_MAX_ITERATIONS} Newton steps"
                )
            out[n] = q
        return out

    def _ik_starts(self, leg: int) -> list[np.ndarray]:
        """:meth:`ik_start`, then the same with the last joint bent 1 rad the other way
        (clipped into its limits), (3,) [rad] each."""
        first = self.ik_start(leg)
        lower, upper = (limit[leg] for limit in self.robot.joint_limits)
        other = first.copy()
        other[2] = np.clip(first[2] + (1.0 if first[2] <= 0 else -1.0), lower[2], upper[2])
        return [first, other]

    def _newton(self, leg: int, target: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, float]:
        """Damped Newton from ``start`` (3,) [rad] towards ``target`` (3,) [m, body frame],
        each step projected into the joint limits: the joint angles and the distance left [m]."""
        pin, model, data, robot = self.pin, self.model, self.data, self.robot
        frame, columns = robot.foot_frames[leg], robot.v_index[leg]
        lower, upper = (limit[leg] for limit in robot.joint_limits)
        q_legs = np.zeros((4, 3))
        q_legs[leg] = start
        for _ in range(IK_MAX_ITERATIONS):
            pin.computeJointJacobians(model, data, self.configuration(q_legs))
            pin.updateFramePlacements(model, data)
            error = target - data.oMf[frame].translation
            if np.linalg.norm(error) < IK_TOLERANCE:
                break
            J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, columns]
            damping = IK_DAMPING * float(error @ error)
            step = q_legs[leg] + J.T @ np.linalg.solve(J @ J.T + damping * np.eye(3), error)
            q_legs[leg] = np.clip(step, lower, upper)
        else:  # the distance left after the last step
            pin.framesForwardKinematics(model, data, self.configuration(q_legs))
            error = target - data.oMf[frame].translation
        return q_legs[leg].copy(), float(np.linalg.norm(error))
