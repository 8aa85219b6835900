"""One gait cycle of the whole robot: joint trajectories, feet, Jacobians, free torques.

:func:`walk` builds a :class:`Trajectory` for a :class:`~dynamics.config.Config`,
vectorised over samples (no Python loop per sample):

- stance feet move at ``-v`` in the body frame: ``x = hip_x + x_off + S/2 - v ts``,
  ``y = hip_y ± R0`` (outward), ``z = -h``; joint rates and accelerations by eqs. (7)-(8);
- swing legs follow the degree-6 joint polynomial (eq. 4) between the lift-off and
  touch-down postures through the IK of their midpoint raised by the step height;
- ``free_torques`` is eq. (10) without the contact force, ``M θ̈ + H + G``;
- ``wrench`` is what the stance feet must supply (docs/conventions.md, "Body wrench").

A robot from a URDF walks the same schedule and foot paths through
:mod:`footforce.dynamics.urdf_gait` (docs/conventions.md, "Real robots") under the level
trunk (``[plan] method = "level"``), or on the trunk planned against its floating-base
dynamics (``"centroidal"``, its default: :mod:`footforce.dynamics.planned_walk`,
docs/planning.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footforce.dynamics import kinematics, lagrange_euler, swing
from footforce.dynamics.config import LEG_NAMES, Config
from footforce.dynamics.gait import sample_times, schedule
from footforce.dynamics.centroidal import TrunkPlan
from footforce.dynamics.planned_path import planned_base, stance_offsets
from footforce.dynamics.planned_walk import planned_arrays
from footforce.dynamics.urdf import UrdfRobot
from footforce.dynamics.urdf_gait import urdf_arrays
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
    (:class:`~dynamics.centroidal.TrunkPlan`), None for a level trunk. For a URDF robot the
    leg frames are the body frame: ``rotations`` are identities (docs/conventions.md, "Real
    robots"). On a tilted trunk the ground's normal in the body frame is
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


def _stance_postures(config: Config, stance_time: np.ndarray, legs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leg-frame stance foot position [m] and its IK q [rad] of leg ``legs`` (indices 0..3)
    at ``stance_time`` [s] since its touch-down (broadcast shapes)."""
    robot, gait = config.robot, config.gait
    p = np.einsum("...ji,...j->...i", robot.rotations[legs], stance_offsets(config, stance_time, legs))
    try:
        return p, robot.leg.inverse_kinematics(p, robot.knee)
    except UnreachableError as exc:
        raise ConfigError(
            f"gait.body_height = {gait.body_height} m with gait.foot_lateral_offset = "
            f"{gait.foot_lateral_offset} m and stroke {gait.stroke:.4g} m is beyond the leg's reach: {exc}"
        ) from exc


def _stance_rates(config: Config, P: np.ndarray, J: np.ndarray, legs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. (7)-(8): q̇ = J⁻¹ ṗ [rad/s] and q̈ = -J⁻¹ J̇ q̇ [rad/s^2] of stance postures with
    frames ``P`` and Jacobians ``J`` of leg ``legs``, the foot moving at ṗ = Rᵢᵀ(-v, 0, 0)."""
    gait = config.gait
    singular = first_singular(J)  # the project's one test (footforce.jacobians)
    if singular is not None:
        raise ConfigError(
            f"a stance posture is singular ({singular[1]}): the leg is stretched "
            f"or folded at body_height = {gait.body_height} m, foot_lateral_offset = {gait.foot_lateral_offset} m"
        )
    p_dot = np.einsum("...ji,j->...i", config.robot.rotations[legs], [-gait.body_speed, 0.0, 0.0])
    qd = np.linalg.solve(J, p_dot[..., None])[..., 0]
    qdd = np.linalg.solve(J, -np.einsum("...ij,...j->...i", kinematics.jacobian_dot(P, qd), qd)[..., None])[..., 0]
    return qd, qdd


def _swing_coefficients(config: Config) -> np.ndarray:
    """Degree-6 coefficients per leg and joint, (4, 3, 7)."""
    gait, leg = config.gait, config.robot.leg
    ends = np.array([[gait.duty_factor * gait.cycle_time], [0.0]])  # lift-off, touch-down
    legs = np.broadcast_to(np.arange(4), (2, 4))
    p, q = _stance_postures(config, ends, legs)
    P = leg.frames(q)
    qd, qdd = _stance_rates(config, P, kinematics.foot_and_jacobian(P)[1], legs)
    p_mid = 0.5 * (p[0] + p[1]) + np.array([0.0, 0.0, gait.step_height])
    try:
        q_mid = leg.inverse_kinematics(p_mid, config.robot.knee)
    except UnreachableError as exc:
        raise ConfigError(f"gait.step_height = {gait.step_height} m lifts the foot out of reach: {exc}") from exc
    if gait.swing_end_rates == "zero":
        qd, qdd = np.zeros_like(qd), np.zeros_like(qdd)
    return swing.swing_coefficients(q[0], qd[0], qdd[0], q_mid, q[1], qd[1], qdd[1], gait.swing_time)


def _wrench(config: Config, P: np.ndarray) -> np.ndarray:
    """Body wrench (N, 6) [N, N m] the stance feet supply, for leg frames ``P`` (N, 4, 4, 4, 4)."""
    robot, spec = config.robot, config.wrench
    mass = robot.total_mass if spec.weight == "total" else robot.trunk_mass
    W = np.zeros((len(P), 6))
    W[:, 2] = mass * spec.gravity
    if spec.moment_about == "cog" and spec.weight == "total":
        leg = robot.leg
        links = P[..., 1:, :, :]  # (N, 4, 3 links, 4, 4)
        com_leg = np.einsum("...jab,jb->...ja", links[..., :3, :3], leg.link_coms) + links[..., :3, 3]
        com_body = np.einsum("lab,nljb->nlja", robot.rotations, com_leg) + robot.hips[None, :, None, :]
        r_cog = np.einsum("nlja,j->na", com_body, leg.link_masses) / mass  # trunk COM at the origin
        W[:, 3:] = np.cross(r_cog, W[:, :3])
    return W


def walk(config: Config) -> Trajectory:
    """Sample one gait cycle of ``config`` (see the module docstring): ``config.gait``
    holds at most :data:`~footforce.dynamics.config.MAX_SAMPLES` samples (checked when the
    config is built)."""
    robot, gait = config.robot, config.gait
    t = sample_times(gait.cycle_time, gait.dt)
    sched = schedule(t, gait.cycle_time, gait.duty_factor, gait.liftoff_phases)
    plan = None
    if config.plan.method == "centroidal":
        arrays, plan = planned_arrays(config, sched, config.plan)
        if plan.status != "optimal":
            raise ConfigError(f"config {config.name!r}: the centroidal trunk plan is {plan.status}: {plan.reason}")
    else:
        arrays = urdf_arrays(config, sched) if isinstance(robot, UrdfRobot) else _dh_arrays(config, sched)
        arrays.update(planned_base(config, t))
    arrays.update(t=t, stance=sched.stance)
    for array in arrays.values():
        array.setflags(write=False)
    return Trajectory(config=config, plan=plan, **arrays)


def _dh_arrays(config: Config, sched) -> dict[str, np.ndarray]:
    """The joint, foot, wrench and torque arrays of the DH robot on schedule ``sched``."""
    robot, gait, leg = config.robot, config.gait, config.robot.leg
    t = sched.t
    q, qd, qdd = (np.zeros((len(t), 4, 3)) for _ in range(3))
    on = np.nonzero(sched.stance)  # (sample, leg) pairs; each is evaluated on its own path only
    q[on] = _stance_postures(config, sched.stance_time[on], on[1])[1]
    if gait.duty_factor < 1.0:
        off = np.nonzero(~sched.stance)
        coefficients = _swing_coefficients(config)[off[1]]  # (n_swing, 3, 7)
        q[off], qd[off], qdd[off] = swing.evaluate(coefficients, sched.swing_time[off][:, None], gait.swing_time)
    P = leg.frames(q)  # the one kinematic chain every array below derives from
    feet_leg, jacobians = kinematics.foot_and_jacobian(P)
    qd[on], qdd[on] = _stance_rates(config, P[on], jacobians[on], on[1])
    gravity_leg = np.einsum("lji,j->li", robot.rotations, [0.0, 0.0, -config.wrench.gravity])
    return dict(
        q=q,
        qd=qd,
        qdd=qdd,
        feet=np.einsum("lij,nlj->nli", robot.rotations, feet_leg) + robot.hips,
        wrench=_wrench(config, P),
        jacobians=jacobians,
        rotations=robot.rotations.copy(),
        free_torques=lagrange_euler.inverse_dynamics(leg, P, qd, qdd, gravity_leg[None]),
    )
