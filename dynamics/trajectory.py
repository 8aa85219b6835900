"""One gait cycle of the whole robot: joint trajectories, feet, Jacobians, free torques.

:func:`walk` builds a :class:`Trajectory` for a :class:`~dynamics.config.Config`, one code
path for every robot (:class:`~dynamics.robot.Robot`, through its Pinocchio model):

- stance feet at their leg's first joint plus the stance offset
  (:func:`~dynamics.planned_path.stance_offsets`: ``x = hip_x + x_off + S/2 - v ts``,
  ``y = hip_y ± R0`` outward, ``z = -h``), joint angles by the leg's inverse kinematics
  (the paper leg's closed form, else damped Newton:
  :meth:`~dynamics.floating_base.Evaluator.inverse_kinematics`), rates and accelerations
  by eqs. (7)-(8), ``q̇ = J⁻¹ ṗ`` and ``q̈ = -J⁻¹ J̇ q̇`` with ``ṗ = (-v, 0, 0)`` in the body
  frame;
- swing legs on the degree-6 joint polynomial (eq. 4) between the lift-off and touch-down
  postures through the IK of their midpoint raised by the step height;
- ``free_torques`` the leg rows of the whole robot's RNEA at the planned state (trunk level
  at constant velocity v): eq. (10) without the contact force, ``M θ̈ + H + G``;
- ``wrench`` its trunk rows (``[wrench] model = "floating-base"``) or the weight alone
  (``"static"``; docs/conventions.md, "Body wrench");
- ``jacobians`` in each leg's frame (:attr:`~dynamics.robot.Robot.rotations`: the paper
  leg's frame {0}, the body frame for a URDF robot).

The paper's Lagrange-Euler dynamics (:mod:`footforce.dynamics.lagrange_euler`) give the
same free torques on the DH robot (tested to 1e-12 relative along the whole gait).

That is the level trunk (``[plan] method = "level"``, the DH robot's default). On the trunk
planned against the robot's floating-base dynamics (``"centroidal"``, a URDF robot's
default) the arrays come from :mod:`footforce.dynamics.planned_walk` (docs/planning.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footforce.dynamics import swing
from footforce.dynamics.config import LEG_NAMES, Config
from footforce.dynamics.centroidal import TrunkPlan
from footforce.dynamics.floating_base import Evaluator
from footforce.dynamics.gait import Schedule, sample_times, schedule
from footforce.dynamics.planned_path import planned_base, stance_offsets
from footforce.dynamics.planned_walk import planned_arrays
from footforce.errors import ConfigError, UnreachableError
from footforce.jacobians import first_singular

@dataclass(frozen=True, eq=False)
class Trajectory:
    """One gait cycle sampled at ``t_k = (k + 1/2) dt``. Legs ordered LF, RF, LH, RH.

    Arrays: ``t`` (N,) [s]; ``q``, ``qd``, ``qdd`` (N, 4, 3) [rad, rad/s, rad/s^2];
    ``feet`` (N, 4, 3) body frame [m]; ``stance`` (N, 4) bool; ``wrench`` (N, 6) [N, N m];
    ``jacobians`` (N, 4, 3, 3) leg frame; ``rotations`` (4, 3, 3) leg->body;
    ``free_torques`` (N, 4, 3) [N m]; ``base_position``, ``base_velocity``,
    ``base_acceleration`` (N, 3) the planned trunk (body origin) in the world frame [m, m/s,
    m/s^2]; ``base_orientation`` (N, 3, 3) world from body, ``base_angular_velocity``,
    ``base_angular_acceleration`` (N, 3) world frame [rad/s, rad/s^2] (identities and zeros
    for a level trunk); ``config`` the scenario it came from; ``plan`` the centroidal plan
    (:class:`~dynamics.centroidal.TrunkPlan`), None for a level trunk. The leg frames are the
    robot's (:attr:`~dynamics.robot.Robot.rotations`): the paper leg's frame {0} for the DH
    robot, the body frame for a URDF robot (``rotations`` identities; docs/conventions.md,
    "Real robots"). On a tilted trunk the ground's normal in the body frame is
    ``base_orientation[k].T @ (0, 0, 1)``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    feet: np.ndarray
    stance: np.ndarray
    wrench: np.ndarray
    jacobians: np.ndarray
    rotations: np.ndarray
    free_torques: np.ndarray
    base_position: np.ndarray
    base_velocity: np.ndarray
    base_acceleration: np.ndarray
    base_orientation: np.ndarray
    base_angular_velocity: np.ndarray
    base_angular_acceleration: np.ndarray
    config: Config
    plan: TrunkPlan | None = None

    @property
    def dt(self) -> float:
        """Sample spacing [s]."""
        return self.config.gait.dt

    @property
    def cycle_time(self) -> float:
        """T [s]."""
        return self.config.gait.cycle_time

    def __len__(self) -> int:
        return len(self.t)

    def __str__(self) -> str:
        counts = self.stance.sum(axis=1)
        per_leg = self.stance.mean(axis=0)
        lines = [
            f"Trajectory of {self.config.name!r}: {len(self)} samples, dt = {self.dt * 1e3:g} ms, "
            f"one cycle T = {self.cycle_time:g} s",
            f"  stance feet per sample: {counts.min()}..{counts.max()} (mean {counts.mean():.2f}); "
            f"stance share per leg {dict(zip(LEG_NAMES, np.round(per_leg, 3).tolist()))}",
            f"  body wrench Fz = {self.wrench[:, 2].mean():.4f} N "
            f"(robot mass {self.config.robot.total_mass:.3f} kg), |M| max {np.abs(self.wrench[:, 3:]).max():.3g} N m",
        ]
        for j, name in enumerate(("theta1", "theta2", "theta3")):
            lines.append(
                f"  {name}: [{np.degrees(self.q[..., j].min()):7.2f}, {np.degrees(self.q[..., j].max()):7.2f}] deg, "
                f"|rate| max {np.abs(self.qd[..., j]).max():.3f} rad/s, "
                f"|free torque| max {np.abs(self.free_torques[..., j]).max():.4f} N m"
            )
        return "\n".join(lines)

    __repr__ = __str__


def _stance_rates(evaluator: Evaluator, config: Config, q: np.ndarray, stance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint rates and accelerations (..., 4, 3) of postures ``q`` (..., 4, 3) with the
    feet where ``stance`` (..., 4) moving at (-v, 0, 0) in the body frame (zero elsewhere)."""
    J = evaluator.feet_and_jacobians(q)[1]
    J[~stance] = np.eye(3)  # swing legs: any regular matrix, their rates are dropped
    singular = first_singular(J)  # the project's one test (footforce.jacobians)
    if singular is not None:
        raise ConfigError(
            f"a stance posture is singular ({singular[1]}): a leg is stretched or folded "
            f"at gait.body_height = {config.gait.body_height} m, gait.foot_lateral_offset = {config.gait.foot_lateral_offset} m"
        )
    p_dot = np.where(stance[..., None], [-config.gait.body_speed, 0.0, 0.0], 0.0)
    qd = np.linalg.solve(J, p_dot[..., None])[..., 0]
    qdd = np.linalg.solve(J, -evaluator.bias_accelerations(q, qd)[..., None])[..., 0]
    return qd, np.where(stance[..., None], qdd, 0.0)


def _leg_postures(evaluator: Evaluator, config: Config, sched: Schedule) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stance joint angles (N, 4, 3) on ``sched`` (zero in swing), the stance path's ends
    (2, 4, 3: lift-off, touch-down) and each swing's apex posture (4, 3) [rad]: per leg one
    warm-started sweep along the stance path, its ends and the apex (one knee branch)."""
    gait, robot = config.gait, config.robot
    q = np.zeros((len(sched.t), 4, 3))
    ends = np.array([gait.duty_factor * gait.cycle_time, 0.0])  # lift-off, touch-down
    q_ends, q_mid = np.zeros((2, 4, 3)), np.zeros((4, 3))
    for leg in range(4):
        on = np.nonzero(sched.stance[:, leg])[0]
        order = on[np.argsort(sched.stance_time[on, leg])]
        legs = np.full(len(order) + 2, leg)
        offsets = stance_offsets(config, np.r_[sched.stance_time[order, leg], ends], legs)  # the path, then its ends
        apex = 0.5 * (offsets[-2] + offsets[-1]) + [0.0, 0.0, gait.step_height]
        try:
            solved = evaluator.inverse_kinematics(leg, robot.hips[leg] + np.vstack([offsets, apex]))
        except UnreachableError as exc:
            _unreachable(evaluator, config, leg, offsets, exc)
        q[order, leg], q_ends[:, leg], q_mid[leg] = solved[: len(order)], solved[len(order): -1], solved[-1]
    return q, q_ends, q_mid


def _unreachable(evaluator: Evaluator, config: Config, leg: int, offsets: np.ndarray, exc: UnreachableError):
    """Raise the ConfigError of leg ``leg``'s sweep that failed with ``exc``: the stance path
    (``offsets`` from its first joint) out of reach, or only the swing's apex above it."""
    g, robot = config.gait, config.robot
    try:
        evaluator.inverse_kinematics(leg, robot.hips[leg] + offsets)
    except UnreachableError:
        raise ConfigError(
            f"the {robot.feet[leg]!r} foot cannot follow its stance path: gait.body_height = {g.body_height} m with "
            f"gait.foot_lateral_offset = {g.foot_lateral_offset} m and stroke {g.stroke:.4g} m is beyond the leg's "
            f"reach: {exc}"
        ) from exc
    raise ConfigError(f"gait.step_height = {g.step_height} m lifts the foot out of reach (the {robot.feet[leg]!r} "
                      f"foot at mid-swing): {exc}") from exc


def _swing_coefficients(evaluator: Evaluator, config: Config, q_ends: np.ndarray, q_mid: np.ndarray) -> np.ndarray:
    """Degree-6 coefficients (4, 3, 7) of each leg's swing from lift-off ``q_ends[0]``
    through ``q_mid`` to touch-down ``q_ends[1]`` (``gait.swing_end_rates``: zero end rates,
    or the stance path's)."""
    gait = config.gait
    end_qd, end_qdd = _stance_rates(evaluator, config, q_ends, np.ones((2, 4), bool))
    if gait.swing_end_rates == "zero":
        end_qd, end_qdd = np.zeros_like(end_qd), np.zeros_like(end_qdd)
    return swing.swing_coefficients(q_ends[0], end_qd[0], end_qdd[0], q_mid, q_ends[1], end_qd[1], end_qdd[1],
                                    gait.swing_time)


def swing_coefficients(config: Config) -> np.ndarray:
    """The degree-6 swing coefficients (4, 3, 7) :func:`walk` uses for ``config`` (legs, joints,
    powers of the normalised swing time), for inspection and tests."""
    gait = config.gait
    t = sample_times(gait.cycle_time, gait.dt)
    evaluator = Evaluator(config.robot, config.wrench.gravity)
    _, q_ends, q_mid = _leg_postures(evaluator, config, schedule(t, gait.cycle_time, gait.duty_factor,
                                                                 gait.liftoff_phases))
    return _swing_coefficients(evaluator, config, q_ends, q_mid)


def gait_arrays(config: Config, sched: Schedule) -> dict[str, np.ndarray]:
    """The joint, foot, wrench and torque arrays of ``config``'s robot on schedule ``sched``."""
    robot, gait = config.robot, config.gait
    evaluator = Evaluator(robot, config.wrench.gravity)
    q, q_ends, q_mid = _leg_postures(evaluator, config, sched)
    qd, qdd = _stance_rates(evaluator, config, q, sched.stance)
    if gait.duty_factor < 1.0:
        coefficients = _swing_coefficients(evaluator, config, q_ends, q_mid)
        off = np.nonzero(~sched.stance)
        q[off], qd[off], qdd[off] = swing.evaluate(coefficients[off[1]], sched.swing_time[off][:, None], gait.swing_time)
    feet, jacobians = evaluator.feet_and_jacobians(q)
    trunk, free_torques = evaluator.inverse_dynamics(q, qd, qdd, [gait.body_speed, 0.0, 0.0], np.zeros(3))
    return dict(q=q, qd=qd, qdd=qdd, feet=feet, wrench=_wrench(evaluator, config, q, trunk),
                jacobians=np.einsum("lji,nljk->nlik", robot.rotations, jacobians),  # R_i^T J: leg frames
                rotations=robot.rotations.copy(), free_torques=free_torques)


def _wrench(evaluator: Evaluator, config: Config, q: np.ndarray, trunk: np.ndarray) -> np.ndarray:
    """The wrench (N, 6) [N, N m] the stance feet supply: the RNEA trunk rows, or the weight."""
    spec, robot = config.wrench, config.robot
    if spec.model == "floating-base":
        return trunk
    mass = robot.total_mass if spec.weight == "total" else robot.trunk_mass
    W = np.zeros((len(q), 6))
    W[:, 2] = mass * spec.gravity
    if spec.moment_about == "cog" and spec.weight == "total":
        W[:, 3:] = np.cross(evaluator.center_of_mass(q), W[:, :3])
    return W


def walk(config: Config) -> Trajectory:
    """Sample one gait cycle of ``config`` (see the module docstring): ``config.gait``
    holds at most :data:`~footforce.dynamics.config.MAX_SAMPLES` samples (checked when the
    config is built)."""
    gait = config.gait
    t = sample_times(gait.cycle_time, gait.dt)
    sched = schedule(t, gait.cycle_time, gait.duty_factor, gait.liftoff_phases)
    plan = None
    if config.plan.method == "centroidal":
        arrays, plan = planned_arrays(config, sched, config.plan)
        if plan.status != "optimal":
            raise ConfigError(f"config {config.name!r}: the centroidal trunk plan is {plan.status}: {plan.reason}")
    else:
        arrays = gait_arrays(config, sched)
        arrays.update(planned_base(config, t))
    arrays.update(t=t, stance=sched.stance)
    for array in arrays.values():
        array.setflags(write=False)
    return Trajectory(config=config, plan=plan, **arrays)
