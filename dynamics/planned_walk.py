"""A URDF robot's gait cycle on a planned trunk (``[plan] method = "centroidal"``): the
footholds fixed in the world, the trunk from :func:`~dynamics.centroidal.plan_trunk`, and
every leg and wrench array at that planned state through Pinocchio (docs/planning.md).

- footholds where the level plan puts the stance feet, in the world: a stance foot of leg i
  touching down at t_d stays at ``(v t_d, 0, h) + hip_i + (x_off + S/2, ±R0, -h)``;
- stance legs: inverse kinematics of the foothold seen from the planned trunk,
  ``r = R^T (f - p)`` (body frame), rates and accelerations keeping the foot still in the
  world (``J q' = -(v_b + w_b x r)``, ``J q'' = -a0`` with a0 the foot's classical
  acceleration at zero joint acceleration);
- swing legs: the degree-6 joint polynomial (eq. 4) between the lift-off and touch-down
  postures at the planned trunk of those instants, through the raised midpoint;
- ``wrench`` and ``free_torques``: Pinocchio's RNEA of the whole robot at the planned
  state, trunk rows (body frame, moment about the body origin) and leg rows; the free-flyer
  velocity is body-frame, ``v = R^T [p', w]``, ``a = R^T [p'', w'] - [w_b x v_b, 0]``.
"""

from __future__ import annotations

import numpy as np

from footforce.dynamics import swing
from footforce.dynamics.centroidal import Dynamics, PlanSettings, TrunkPath, TrunkPlan, plan_trunk
from footforce.dynamics.floating_base import Evaluator
from footforce.dynamics.gait import Schedule
from footforce.errors import ConfigError, UnreachableError
from footforce.jacobians import first_singular


def footholds(config, sched: Schedule) -> np.ndarray:
    """World foot positions (N, 4, 3) [m] of the stance feet (zero for swing feet)."""
    robot, gait = config.robot, config.gait
    touchdown = sched.t[:, None] - sched.stance_time  # (N, 4)
    out = np.zeros((len(sched.t), 4, 3))
    out[..., 0] = gait.body_speed * touchdown + robot.hips[:, 0] + gait.stroke_offset + gait.stroke / 2
    out[..., 1] = robot.hips[:, 1] + robot.sides * gait.foot_lateral_offset
    return np.where(sched.stance[..., None], out, 0.0)


def _swing_footholds(config) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per leg: lift-off time, its foothold, touch-down time, its foothold (world) [s, m]."""
    robot, gait = config.robot, config.gait
    lift = np.asarray(gait.liftoff_phases) * gait.cycle_time
    land = lift + gait.swing_time
    x0 = robot.hips[:, 0] + gait.stroke_offset + gait.stroke / 2
    y = robot.hips[:, 1] + robot.sides * gait.foot_lateral_offset
    at_lift = np.stack([gait.body_speed * (lift - gait.duty_factor * gait.cycle_time) + x0, y, np.zeros(4)], -1)
    at_land = np.stack([gait.body_speed * land + x0, y, np.zeros(4)], -1)
    return lift, at_lift, land, at_land


class PlannedState:
    """The robot along a trunk path: legs by IK and swing polynomials, dynamics by RNEA."""

    def __init__(self, config, sched: Schedule):
        self.config, self.sched = config, sched
        self.evaluator = Evaluator(config.robot, config.wrench.gravity)
        self.pin = self.evaluator.pin
        self.footholds = footholds(config, sched)
        self._warm = {}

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

    def _ik(self, leg: int, targets: np.ndarray, what: str) -> np.ndarray:
        gait = self.config.gait
        try:
            return self.evaluator.inverse_kinematics(leg, targets)
        except UnreachableError as exc:
            raise ConfigError(
                f"{what} is beyond the reach of the leg on the planned trunk (gait.body_height = {gait.body_height} m, "
                f"gait.foot_lateral_offset = {gait.foot_lateral_offset} m, stroke {gait.stroke:.4g} m, "
                f"gait.step_height = {gait.step_height} m): {exc}"
            ) from exc

    def _stance_rates(self, p, R, pd, w, pdd, wd, q_legs, qd_legs, legs):
        """Rates and accelerations (3,) of each stance leg in ``legs`` keeping its foot still."""
        pin, model, data, robot = self.pin, self.evaluator.model, self.evaluator.data, self.config.robot
        q = self._configuration(p, R, q_legs)
        qd_legs = qd_legs.copy()
        qd_legs[legs] = 0.0
        v = self._velocity(R, pd, w, qd_legs)
        pin.computeJointJacobians(model, data, q)
        pin.forwardKinematics(model, data, q, v)
        out_qd = {}
        for leg in legs:
            J = pin.getFrameJacobian(model, data, robot.foot_frames[leg], pin.LOCAL_WORLD_ALIGNED)[:3, robot.v_index[leg]]
            v0 = pin.getFrameVelocity(model, data, robot.foot_frames[leg], pin.LOCAL_WORLD_ALIGNED).linear
            out_qd[leg] = (J, -np.linalg.solve(J, v0))
        for leg in legs:
            qd_legs[leg] = out_qd[leg][1]
        v = self._velocity(R, pd, w, qd_legs)
        a = np.zeros(model.nv)
        a[:3] = R.T @ pdd - np.cross(v[3:6], v[:3])
        a[3:6] = R.T @ wd
        pin.forwardKinematics(model, data, q, v, a)
        out = {}
        for leg in legs:
            a0 = pin.getFrameClassicalAcceleration(model, data, robot.foot_frames[leg], pin.LOCAL_WORLD_ALIGNED).linear
            J = out_qd[leg][0]
            out[leg] = (out_qd[leg][1], -np.linalg.solve(J, a0), J)
        return out

    def legs(self, path: TrunkPath) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Leg angles, rates, accelerations (N, 4, 3) along ``path``."""
        config, sched, gait = self.config, self.sched, self.config.gait
        n = len(sched.t)
        R = path.orientation
        w, wd = path.angular_velocity, path.angular_acceleration
        q, qd, qdd = (np.zeros((n, 4, 3)) for _ in range(3))
        for leg in range(4):
            on = np.nonzero(sched.stance[:, leg])[0]
            order = on[np.argsort(sched.stance_time[on, leg])]
            targets = np.einsum("nji,nj->ni", R[order], self.footholds[order, leg] - path.position[order])
            if len(order):
                q[order, leg] = self._ik(leg, targets, f"the {config.robot.feet[leg]!r} foot")
        if gait.duty_factor < 1.0:
            self._swing(path, q, qd, qdd)
        for k in range(n):
            legs = np.flatnonzero(sched.stance[k])
            rates = self._stance_rates(path.position[k], R[k], path.velocity[k], w[k], path.acceleration[k], wd[k],
                                       q[k], qd[k], legs)
            for leg, (qd_leg, qdd_leg, _) in rates.items():
                qd[k, leg], qdd[k, leg] = qd_leg, qdd_leg
        return q, qd, qdd

    def _swing(self, path: TrunkPath, q, qd, qdd) -> None:
        config, sched, gait, robot = self.config, self.sched, self.config.gait, self.config.robot
        lift, at_lift, land, at_land = _swing_footholds(config)
        ends = path.at(np.concatenate([lift, land]), gait.cycle_time)
        R = ends.orientation
        w, wd = ends.angular_velocity, ends.angular_acceleration
        end_q, end_qd, end_qdd = np.zeros((2, 4, 3)), np.zeros((2, 4, 3)), np.zeros((2, 4, 3))
        for leg in range(4):
            targets = []
            for e, foot in ((leg, at_lift[leg]), (4 + leg, at_land[leg])):
                targets.append(R[e].T @ (foot - ends.position[e]))
            apex = 0.5 * (targets[0] + targets[1]) + [0.0, 0.0, gait.step_height]
            solved = self._ik(leg, np.vstack([targets[0], targets[1], apex]), f"the {robot.feet[leg]!r} foot's swing")
            end_q[:, leg] = solved[:2]
            q_mid = solved[2]
            for side, e in ((0, leg), (1, 4 + leg)):
                if gait.swing_end_rates == "match":
                    q_end = np.zeros((4, 3))
                    q_end[leg] = end_q[side, leg]
                    qd_leg, qdd_leg, _ = self._stance_rates(ends.position[e], R[e], ends.velocity[e], w[e],
                                                            ends.acceleration[e], wd[e], q_end, np.zeros((4, 3)),
                                                            [leg])[leg]
                    end_qd[side, leg], end_qdd[side, leg] = qd_leg, qdd_leg
            coefficients = swing.swing_coefficients(end_q[0, leg], end_qd[0, leg], end_qdd[0, leg], q_mid, end_q[1, leg],
                                                    end_qd[1, leg], end_qdd[1, leg], gait.swing_time)
            off = np.flatnonzero(~sched.stance[:, leg])
            q[off, leg], qd[off, leg], qdd[off, leg] = swing.evaluate(coefficients, sched.swing_time[off, leg][:, None],
                                                                      gait.swing_time)

    # ------------------------------------------------------------------ dynamics
    def inverse_dynamics(self, path: TrunkPath, q, qd, qdd):
        """RNEA at the planned state: trunk rows (N, 6) body frame, leg rows (N, 4, 3) [N m],
        the centre of mass (N, 3) and the composite inertia about the body origin (N, 3, 3),
        body frame, and the mass matrix's free-flyer block mass [kg]."""
        pin, model, data, robot = self.pin, self.evaluator.model, self.evaluator.data, self.config.robot
        n = len(path.t)
        R = path.orientation
        w, wd = path.angular_velocity, path.angular_acceleration
        trunk, legs = np.zeros((n, 6)), np.zeros((n, 4, 3))
        com, inertia = np.zeros((n, 3)), np.zeros((n, 3, 3))
        for k in range(n):
            qk = self._configuration(path.position[k], R[k], q[k])
            v = self._velocity(R[k], path.velocity[k], w[k], qd[k])
            a = np.zeros(model.nv)
            a[:3] = R[k].T @ path.acceleration[k] - np.cross(v[3:6], v[:3])
            a[3:6] = R[k].T @ wd[k]
            a[robot.v_index] = qdd[k]
            tau = pin.rnea(model, data, qk, v, a)
            trunk[k], legs[k] = tau[:6], tau[robot.v_index]
            M = pin.crba(model, data, qk)
            inertia[k] = M[3:6, 3:6]
            com[k] = pin.centerOfMass(model, data, qk) - path.position[k]
            com[k] = R[k].T @ com[k]
        return trunk, legs, com, inertia

    def dynamics(self, path: TrunkPath) -> Dynamics:
        """The :class:`~dynamics.centroidal.Dynamics` of the robot along ``path`` (world frame)."""
        q, qd, qdd = self.legs(path)
        trunk, _, com, inertia = self.inverse_dynamics(path, q, qd, qdd)
        R = path.orientation
        wrench = np.concatenate([np.einsum("nij,nj->ni", R, trunk[:, :3]), np.einsum("nij,nj->ni", R, trunk[:, 3:])], 1)
        return Dynamics(wrench, np.einsum("nij,nj->ni", R, com), R @ inertia @ np.transpose(R, (0, 2, 1)))


def plan(config, sched: Schedule, settings: PlanSettings) -> tuple[TrunkPlan, PlannedState]:
    """The centroidal trunk plan of a URDF robot's config on schedule ``sched``."""
    state = PlannedState(config, sched)
    gait = config.gait
    nominal = TrunkPath.level(sched.t, gait.body_height, gait.body_speed)
    mass = config.robot.total_mass
    result = plan_trunk(nominal, gait.cycle_time, sched.stance, state.footholds, mass, config.wrench.gravity,
                        state.dynamics, settings)
    return result, state


def planned_arrays(config, sched: Schedule, settings: PlanSettings) -> tuple[dict[str, np.ndarray], TrunkPlan]:
    """Every :class:`~dynamics.trajectory.Trajectory` array of a URDF robot on its planned
    trunk, with ``base_orientation`` (N, 3, 3), ``base_angular_velocity`` and
    ``base_angular_acceleration`` (N, 3, world frame), and the plan (its status)."""
    result, state = plan(config, sched, settings)
    path = result.path
    q, qd, qdd = state.legs(path)
    trunk, free_torques, _, _ = state.inverse_dynamics(path, q, qd, qdd)
    feet, jacobians = state.evaluator.feet_and_jacobians(q)
    singular = first_singular(np.where(sched.stance[..., None, None], jacobians, np.eye(3)))
    if singular is not None:
        raise ConfigError(f"a stance posture on the planned trunk is singular ({singular[1]})")
    arrays = dict(q=q, qd=qd, qdd=qdd, feet=feet, wrench=trunk, jacobians=jacobians,
                  rotations=config.robot.rotations.copy(), free_torques=free_torques,
                  base_position=path.position, base_velocity=path.velocity, base_acceleration=path.acceleration,
                  base_orientation=path.orientation, base_angular_velocity=path.angular_velocity,
                  base_angular_acceleration=path.angular_acceleration)
    return arrays, result
