"""A URDF robot's gait cycle on a planned trunk (``[plan] method = "centroidal"``): the
footholds fixed in the world, the trunk from :func:`~dynamics.centroidal.plan_trunk`, and
every leg and wrench array at that planned state through Pinocchio (docs/planning.md).

- every foot's path is fixed in the world, whatever the trunk does: a stance foot of leg i
  touching down at t_d stays at ``(v t_d, 0, 0) + hip_i + (x_off + S/2, ±R0, 0)``, where the
  level plan puts it; a swing foot moves from its lift-off to its touch-down foothold on the
  degree-6 polynomial of eq. (4) per world axis, through the midpoint raised by the step
  height, at rest in the world at both ends (``swing_end_rates`` does not apply);
- every leg: inverse kinematics of its foot seen from the planned trunk, ``r = R^T (f - p)``
  (body frame), per sample; rates and accelerations from the foot's world velocity and
  acceleration, ``J q' = f' - v0`` and ``J q'' = f'' - a0`` (J the foot's world-aligned
  Jacobian, v0 and a0 its velocity and classical acceleration at zero joint rates and
  accelerations);
- a schedule of more than ``[plan] max_samples`` samples: the trunk planned on its knots
  (:func:`~dynamics.centroidal.knots`) and evaluated at every sample on the plan's spline
  (:func:`~dynamics.centroidal.spline_path`); the legs and wrenches below at every sample;
- ``wrench`` and ``free_torques``: Pinocchio's RNEA of the whole robot at the planned
  state, trunk rows (body frame, moment about the body origin) and leg rows; the free-flyer
  velocity is body-frame, ``v = R^T [p', w]``, ``a = R^T [p'', w'] - [w_b x v_b, 0]``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from footforce.dynamics import swing
from footforce.dynamics.centroidal import Dynamics, PlanSettings, TrunkPath, TrunkPlan, knots, plan_trunk, spline_path
from footforce.dynamics.floating_base import Evaluator
from footforce.dynamics.gait import Schedule
from footforce.errors import ConfigError, UnreachableError
from footforce.jacobians import first_singular


def foot_paths(config, sched: Schedule) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every foot's world position, velocity, acceleration (N, 4, 3) [m, m/s, m/s^2]."""
    robot, gait = config.robot, config.gait
    x0 = robot.hips[:, 0] + gait.stroke_offset + gait.stroke / 2
    y = robot.hips[:, 1] + robot.sides * gait.foot_lateral_offset
    since_touchdown = np.where(sched.stance, sched.stance_time, gait.duty_factor * gait.cycle_time + sched.swing_time)
    start = np.stack(np.broadcast_arrays(gait.body_speed * (sched.t[:, None] - since_touchdown) + x0, y, 0.0), -1)
    position, velocity, acceleration = start.copy(), np.zeros_like(start), np.zeros_like(start)
    if gait.duty_factor < 1.0:
        off = ~sched.stance
        stroke = np.array([gait.body_speed * gait.cycle_time, 0.0, 0.0])  # lift-off to the next touch-down
        zero = np.zeros(3)
        coefficients = swing.swing_coefficients(zero, zero, zero, stroke / 2 + [0.0, 0.0, gait.step_height], stroke,
                                                zero, zero, gait.swing_time)  # (3, 7)
        x, xd, xdd = swing.evaluate(coefficients, sched.swing_time[off][:, None], gait.swing_time)
        position[off] += x
        velocity[off], acceleration[off] = xd, xdd
    return position, velocity, acceleration


class PlannedState:
    """The robot along a trunk path: legs by IK of the world foot paths, dynamics by RNEA."""

    def __init__(self, config, sched: Schedule):
        self.config, self.sched = config, sched
        self.evaluator = Evaluator(config.robot, config.wrench.gravity)
        self.pin = self.evaluator.pin
        self.feet, self.feet_velocity, self.feet_acceleration = foot_paths(config, sched)
        self.footholds = np.where(sched.stance[..., None], self.feet, 0.0)
        self._last = None  # the legs of the last path: where the next one's IK starts
        self._evaluated = None  # (path, legs, RNEA rows) of the last dynamics(path): see evaluate

    # ------------------------------------------------------------------ legs
    def _configuration(self, p, R, q_legs):
        pin, robot = self.pin, self.config.robot
        q = pin.neutral(self.evaluator.model)
        q[:3] = p
        q[3:7] = pin.Quaternion(R).coeffs()
        q[robot.q_index] = q_legs
        return q

    def _velocity(self, R, linear, angular, legs):
        v = np.zeros(self.evaluator.model.nv)
        v[:3], v[3:6] = R.T @ linear, R.T @ angular
        v[self.config.robot.v_index] = legs
        return v

    def legs(self, path: TrunkPath) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Leg angles, rates, accelerations (N, 4, 3) along ``path``."""
        config, gait = self.config, self.config.gait
        pin, model, data, robot = self.pin, self.evaluator.model, self.evaluator.data, config.robot
        n = len(path.t)
        R = path.orientation
        w, wd = path.angular_velocity, path.angular_acceleration
        targets = np.einsum("nji,nlj->nli", R, self.feet - path.position[:, None])
        q = np.zeros((n, 4, 3))
        for leg in range(4):
            # the first path: one warm-started sweep from the touch-down (the level plan's first target:
            # its knee branch); later paths: each sample from the last path's posture
            order = np.roll(np.arange(n), -int(np.argmin(np.where(self.sched.stance[:, leg], self.sched.stance_time[:, leg],
                                                                  np.inf))))
            starts = None if self._last is None else self._last[order, leg]  # the previous path's, nearby
            try:
                q[order, leg] = self.evaluator.inverse_kinematics(leg, targets[order, leg], starts)
            except UnreachableError as exc:
                raise ConfigError(
                    f"the {robot.feet[leg]!r} foot cannot follow its stance path and swing from the planned trunk: "
                    f"gait.body_height = {gait.body_height} m with gait.foot_lateral_offset = {gait.foot_lateral_offset} m, "
                    f"stroke {gait.stroke:.4g} m and gait.step_height = {gait.step_height} m is beyond the leg's reach: {exc}"
                ) from exc
        self._last = q
        qd, qdd = np.zeros((n, 4, 3)), np.zeros((n, 4, 3))
        for k in range(n):
            qk = self._configuration(path.position[k], R[k], q[k])
            v = self._velocity(R[k], path.velocity[k], w[k], np.zeros((4, 3)))
            pin.computeJointJacobians(model, data, qk)
            pin.forwardKinematics(model, data, qk, v)
            jacobians = []
            for leg in range(4):
                frame = robot.foot_frames[leg]
                J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, robot.v_index[leg]]
                v0 = pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED).linear
                qd[k, leg] = np.linalg.solve(J, self.feet_velocity[k, leg] - v0)
                jacobians.append(J)
            v = self._velocity(R[k], path.velocity[k], w[k], qd[k])
            a = np.zeros(model.nv)
            a[:3] = R[k].T @ path.acceleration[k] - np.cross(v[3:6], v[:3])
            a[3:6] = R[k].T @ wd[k]
            pin.forwardKinematics(model, data, qk, v, a)
            for leg in range(4):
                a0 = pin.getFrameClassicalAcceleration(model, data, robot.foot_frames[leg], pin.LOCAL_WORLD_ALIGNED).linear
                qdd[k, leg] = np.linalg.solve(jacobians[leg], self.feet_acceleration[k, leg] - a0)
        return q, qd, qdd

    # ------------------------------------------------------------------ dynamics
    def inverse_dynamics(self, path: TrunkPath, q, qd, qdd, *, sensitivities: bool = False):
        """RNEA at the planned state: trunk rows (N, 6) body frame [N, N m], leg rows (N, 4, 3)
        [N m]; with ``sensitivities`` also the trunk rows' derivative by the trunk's
        acceleration and the centre of mass's by the trunk's pose, the stance feet held
        (:class:`~dynamics.centroidal.Dynamics`, world frame), else None for both."""
        pin, model, data, robot = self.pin, self.evaluator.model, self.evaluator.data, self.config.robot
        n = len(path.t)
        R = path.orientation
        w, wd = path.angular_velocity, path.angular_acceleration
        trunk, legs = np.zeros((n, 6)), np.zeros((n, 4, 3))
        inertia, com_jacobian = np.zeros((n, 6, 6)), np.zeros((n, 3, 6))
        for k in range(n):
            qk = self._configuration(path.position[k], R[k], q[k])
            v = self._velocity(R[k], path.velocity[k], w[k], qd[k])
            a = np.zeros(model.nv)
            a[:3] = R[k].T @ path.acceleration[k] - np.cross(v[3:6], v[:3])
            a[3:6] = R[k].T @ wd[k]
            a[robot.v_index] = qdd[k]
            tau = pin.rnea(model, data, qk, v, a)
            trunk[k], legs[k] = tau[:6], tau[robot.v_index]
            if sensitivities:
                inertia[k], com_jacobian[k] = self._sensitivities(qk, R[k])
        return trunk, legs, (inertia if sensitivities else None), (com_jacobian if sensitivities else None)

    def _sensitivities(self, q, R):
        """The effective spatial inertia (6, 6) and the centre of mass's Jacobian (3, 6) by
        the trunk's world twist, every leg's joints moving to keep its foot on its path."""
        pin, model, data, robot = self.pin, self.evaluator.model, self.evaluator.data, self.config.robot
        M = pin.crba(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        N = np.zeros((model.nv, 6))  # generalised velocity per trunk twist (body frame)
        N[:6] = np.eye(6)
        for leg in range(4):
            J = pin.getFrameJacobian(model, data, robot.foot_frames[leg], pin.LOCAL_WORLD_ALIGNED)[:3]
            N[robot.v_index[leg]] = -np.linalg.solve(J[:, robot.v_index[leg]], J[:, :6])
        J_com = pin.jacobianCenterOfMass(model, data, q, False)
        to_body = np.zeros((6, 6))
        to_body[:3, :3] = to_body[3:, 3:] = R.T
        upper = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        inertia = to_body.T @ upper[:6] @ N @ to_body
        return inertia, J_com @ N @ to_body

    def evaluate(self, path: TrunkPath):
        """The legs (q, qd, qdd) and the RNEA rows (trunk, legs) along ``path``
        (:meth:`legs`, :meth:`inverse_dynamics`): those :meth:`dynamics` last computed where
        ``path`` is that path (the planner's last linearisation is the plan's path)."""
        if self._evaluated is not None and self._evaluated[0] is path:
            return self._evaluated[1], self._evaluated[2]
        legs = self.legs(path)
        return legs, self.inverse_dynamics(path, *legs)[:2]

    def dynamics(self, path: TrunkPath) -> Dynamics:
        """The :class:`~dynamics.centroidal.Dynamics` of the robot along ``path`` (world frame)."""
        q, qd, qdd = self.legs(path)
        trunk, leg_rows, inertia, com_jacobian = self.inverse_dynamics(path, q, qd, qdd, sensitivities=True)
        self._evaluated = (path, (q, qd, qdd), (trunk, leg_rows))
        R = path.orientation
        wrench = np.concatenate([np.einsum("nij,nj->ni", R, trunk[:, :3]), np.einsum("nij,nj->ni", R, trunk[:, 3:])], 1)
        return Dynamics(wrench, inertia, com_jacobian)


def plan(config, sched: Schedule, settings: PlanSettings) -> tuple[TrunkPlan, PlannedState]:
    """The centroidal trunk plan of a URDF robot's config on schedule ``sched``, and the
    robot's state on its samples. A schedule of more than ``settings.max_samples`` samples
    (:data:`~dynamics.centroidal.PLAN_MAX_SAMPLES` by default) is planned on its
    :func:`~dynamics.centroidal.knots` and the plan's ``path`` is its spline at every sample
    (``forces`` only at the knots: between them the stance forces are not planned)."""
    gait = config.gait
    chosen = knots(sched.stance, settings.max_samples)
    coarse = sched if len(chosen) == len(sched.t) else Schedule(sched.t[chosen], sched.stance[chosen],
                                                                 sched.stance_time[chosen], sched.swing_time[chosen])
    state = PlannedState(config, coarse)
    nominal = TrunkPath.level(coarse.t, gait.body_height, gait.body_speed)
    mass = config.robot.total_mass
    result = plan_trunk(nominal, gait.cycle_time, coarse.stance, state.footholds, mass, config.wrench.gravity,
                        state.dynamics, settings)
    if coarse is sched:
        return result, state
    path = spline_path(result.path, gait.cycle_time, nominal.drift(gait.cycle_time), sched.t)
    return replace(result, path=path, infeasible=chosen[result.infeasible], knots=chosen), PlannedState(config, sched)


def planned_arrays(config, sched: Schedule, settings: PlanSettings) -> tuple[dict[str, np.ndarray], TrunkPlan]:
    """Every :class:`~dynamics.trajectory.Trajectory` array of a URDF robot on its planned
    trunk, with ``base_orientation`` (N, 3, 3), ``base_angular_velocity`` and
    ``base_angular_acceleration`` (N, 3, world frame), and the plan (its status)."""
    result, state = plan(config, sched, settings)
    path = result.path
    (q, qd, qdd), (trunk, free_torques) = state.evaluate(path)
    feet, jacobians = state.evaluator.feet_and_jacobians(q)
    singular = first_singular(np.where(sched.stance[..., None, None], jacobians, np.eye(3)))
    if singular is not None:
        raise ConfigError(f"a stance posture on the planned trunk is singular ({singular[1]})")
    robot = config.robot
    arrays = dict(q=q, qd=qd, qdd=qdd, feet=feet, wrench=trunk,
                  jacobians=np.einsum("lji,nljk->nlik", robot.rotations, jacobians),  # R_i^T J: leg frames
                  rotations=robot.rotations.copy(), free_torques=free_torques,
                  base_position=path.position, base_velocity=path.velocity, base_acceleration=path.acceleration,
                  base_orientation=path.orientation, base_angular_velocity=path.angular_velocity,
                  base_angular_acceleration=path.angular_acceleration)
    return arrays, result
