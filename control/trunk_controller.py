"""The trunk controller every robot walks on in MuJoCo (the paper's DH robot and the URDF
robots alike): it asks the allocator for a wrench.

Each control step, from the measured state (MuJoCo's, converted to Pinocchio's by
:func:`control.mujoco_model.to_pinocchio`):

1. **Wrench** (world axes, moments about the trunk origin): the planned floating-base
   wrench ``Trajectory.wrench`` (the RNEA trunk rows of the plan, its trunk level: body
   axes = world axes) as feedforward, plus PD feedback on the trunk's position, velocity,
   orientation and angular velocity around the planned motion
   (``Trajectory.base_position``/``base_velocity``, level, no yaw):
   ``F += m (wp^2 e_p + 2 zeta wp e_v)``, ``M += I (wr^2 e_R + 2 zeta wr e_w)``, with m the
   robot's mass, I its locked rotational inertia about the trunk origin (world axes; both of
   the robot MuJoCo simulates, :func:`~footforce.control.mujoco_model.physical_model`), e_R
   the rotation vector of the orientation error, and an integral term on the horizontal
   position error, ``F_xy += m wp^2 wi int(e_p) dt`` (``wi`` =
   :attr:`TrunkGains.integral`; its share of the force bounded by
   :data:`INTEGRAL_LIMIT` m g): what the swing legs and the trot's unreachable moments
   take from the forward force otherwise leaves the trunk a constant distance behind its
   reference (3.5 cm on A1's trot). The gains follow from the robot:
   :class:`TrunkGains` holds natural frequencies and a damping ratio only, so one default
   serves a 1.5 kg and a 50 kg robot. The reference starts from rest: its speed ramps up
   over :attr:`TrunkGains.start_ramp` (:meth:`TrunkController.reference`).
   Where the stance feet cannot supply the wrench (two feet: no moment about the line
   through them), the controller asks for the part they can, moments first
   (:meth:`TrunkController.reachable`): a trot then tips about its support line as a whole
   instead of spinning the trunk. Optionally (:attr:`TrunkGains.sway`, off by default) the
   reference sways towards each coming support polygon (:meth:`TrunkController.sway_path`),
   its acceleration asked for as feedforward, the footholds kept where planned.
2. **Stance legs** (planned stance): the allocator's forces F through eq. (10),
   ``tau = free - J^T F``, J the foot's ``LOCAL_WORLD_ALIGNED`` Jacobian at the measured
   state (so F is in world axes and the leg rotations are identities), ``free`` the planned
   free torques. Where the allocation is ``INADMISSIBLE`` (forces the feet cannot carry: a
   closed form that asks a foot to pull or to slide), the stance legs also hold their
   planned posture by joint PD (:meth:`TrunkController.stance_hold`): a foot the forces
   would lift is pressed back to the floor instead. Its stiffness is
   ``kp = stance_hold m g l`` per joint (:attr:`TrunkGains.stance_hold`, l the leg length
   of :func:`~footforce.dynamics.derive.measures`), critically damped on the joint's own
   inertia m_jj, its frequency sqrt(kp / m_jj) at most :data:`HOLD_RATE` / dt (the control
   period: the paper's knee, 7e-6 kg m^2, would otherwise ring at 1 kHz). The allocators
   that keep the constraints (the QPs: OPTIMAL, or a fallback that keeps them) never get it.
3. **Swing legs**: joint PD around the planned joint trajectory plus the planned free
   torques as feedforward, the position error that of the foot (planned body-frame foot
   path read in world axes, minus the measured foot) mapped to the joints by the Jacobian;
   gains ``kp = m_jj ws^2``, ``kd = 2 zeta ws m_jj`` from each
   joint's own inertia m_jj (joint-space mass matrix of the simulated robot at the planned
   stance posture: a non-physical link inertia can make it negative, the paper's knee). The
   foothold takes the trunk's velocity error into account (Raibert): the foot's target is
   moved by ``k (v - v_planned)`` (horizontal, world axes, k = :attr:`TrunkGains.raibert`
   [s]; None: ``sqrt(h / g)``), blended in over the swing (0 at lift-off, 1 at touch-down)
   and mapped to joint offsets through the leg's Jacobian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from footforce.allocation.problem import equilibrium_matrices
from footforce.control.mujoco_model import physical_model
from footforce.dynamics.derive import measures
from footforce.dynamics.floating_base import Evaluator
from footforce.dynamics.trajectory import Trajectory
from footforce.dynamics.urdf import pinocchio
from footforce.errors import ConfigError

#: the largest Raibert foothold shift, as a share of the body height
MAX_SHIFT = 0.3
#: the largest horizontal force of the integral term, as a share of the robot's weight
INTEGRAL_LIMIT = 0.2
#: harmonics of the gait cycle kept in the trunk's sway
SWAY_HARMONICS = 4
#: the stance posture hold's largest natural frequency times the control period [-]
HOLD_RATE = 0.5


@dataclass(frozen=True)
class TrunkGains:
    """Natural frequencies [rad/s] and a damping ratio; the gains follow from the robot.

    ``position`` (x, y, z) of the trunk position loop, ``orientation`` (roll, pitch, yaw) of
    the attitude loop, ``swing`` of the swing legs' joint PD, ``damping_ratio`` of all;
    ``raibert`` [s] the foothold's velocity gain (None: sqrt(h/g); 0: off);
    ``moment_weight`` [1/m^2] how much more a moment error counts than a force error when a
    wrench is out of the stance feet's reach (:meth:`TrunkController.reachable`);
    ``integral`` [rad/s] wi of the horizontal position loop's integral term (0: off);
    ``start_ramp`` [s] how long the reference takes to reach the planned speed from rest
    (0: at once); ``sway`` [-] how far the trunk sways towards the centre of each coming
    support polygon (:meth:`TrunkController.sway_path`; 0: off, 1: its centroid under the
    centre of mass); ``stance_hold`` [-] the stiffness of the stance legs' posture hold on
    an ``INADMISSIBLE`` allocation, in units of m g l per rad (m the robot's mass, l its leg
    length; 0: off).
    """

    position: tuple[float, float, float] = (5.0, 5.0, 15.0)
    orientation: tuple[float, float, float] = (15.0, 15.0, 10.0)
    swing: float = 40.0
    damping_ratio: float = 1.0
    raibert: float | None = None
    moment_weight: float = 1e4
    start_ramp: float = 0.5
    sway: float = 0.0
    integral: float = 1.0
    stance_hold: float = 1.0

    def __post_init__(self):
        for name in ("position", "orientation"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)) or np.any(value < 0):
                raise ConfigError(f"TrunkGains.{name} must be three finite frequencies >= 0 [rad/s], got {getattr(self, name)!r}")
        if not (isinstance(self.sway, (int, float)) and 0.0 <= self.sway <= 1.0):
            raise ConfigError(f"TrunkGains.sway must be a number in [0, 1], got {self.sway!r}")
        for name in ("swing", "damping_ratio", "moment_weight"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"TrunkGains.{name} must be a finite number > 0, got {value!r}")
        for name, unit in (("start_ramp", "s"), ("integral", "rad/s"), ("stance_hold", "-")):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"TrunkGains.{name} must be a finite number >= 0 [{unit}], got {value!r}")
        if self.raibert is not None and not (math.isfinite(self.raibert) and self.raibert >= 0):
            raise ConfigError(f"TrunkGains.raibert must be None or a finite number >= 0 [s], got {self.raibert!r}")


class TrunkController:
    """The control law of the module docstring for one robot and its planned cycle."""

    def __init__(self, trajectory: Trajectory, gains: TrunkGains):
        config = trajectory.config
        self.traj, self.gains = trajectory, gains
        self.robot = config.robot
        self.pin = pinocchio()
        self.evaluator = Evaluator(self.robot, config.wrench.gravity)
        self.model, self.data = self.evaluator.model, self.evaluator.data
        self.g, self.h = config.wrench.gravity, config.gait.body_height
        zeta = gains.damping_ratio
        # the locked robot at its t = 0 posture: mass and rotational inertia about the trunk origin, and
        # the joints' inertias, of the robot MuJoCo simulates (physical inertias: the paper's link 3 has none)
        self.physical = physical = physical_model(self.model)[0]  # the MPC controller shares it
        M = self.pin.crba(physical, physical.createData(), self.evaluator.configuration(trajectory.q[0]))
        M = np.triu(M) + np.triu(M, 1).T
        self.mass = float(M[0, 0])
        self.inertia = M[3:6, 3:6].copy()  # trunk axes [kg m^2]
        wp, wr = np.asarray(gains.position, float), np.asarray(gains.orientation, float)
        self.kp_pos, self.kd_pos = self.mass * wp**2, 2 * zeta * wp * self.mass
        self.wr2, self.wr_d = wr**2, 2 * zeta * wr
        self.ki_pos = self.kp_pos[:2] * gains.integral  # [N/(m s)], x and y
        # anti-windup: the integral [m s] whose force is INTEGRAL_LIMIT m g (inf where off)
        self.integral_limit = INTEGRAL_LIMIT * self.mass * self.g / np.maximum(self.ki_pos, 1e-300)
        self.error_integral = np.zeros(2)  # int e_p dt over x, y [m s]
        joint_inertia = np.diag(M)[self.robot.v_index]  # (4, 3) [kg m^2]
        self.kp_swing = joint_inertia * gains.swing**2
        self.kd_swing = 2 * zeta * gains.swing * joint_inertia
        # the stance posture hold (module docstring, 2.): kp = stance_hold m g l, critically damped, capped
        joint_inertia = np.maximum(joint_inertia, 0.0)
        kp_hold = np.full((4, 3), gains.stance_hold * self.mass * self.g * measures(self.robot).leg_length)
        self.kp_hold = np.minimum(kp_hold, joint_inertia * (HOLD_RATE / trajectory.dt) ** 2)  # [N m/rad]
        self.kd_hold = 2.0 * np.sqrt(self.kp_hold * joint_inertia)  # [N m s/rad]
        self.raibert = math.sqrt(self.h / self.g) if gains.raibert is None else gains.raibert
        self.swing_time = config.gait.swing_time
        self.cycle_shift = np.array([config.gait.body_speed * config.gait.cycle_time, 0.0, 0.0])
        self.sway = self.sway_path()  # (3, N, 3): offsets, rates, accelerations
        # a plan that turns the trunk ([plan] method = "centroidal") is followed in orientation too
        self.level = bool(np.all(trajectory.base_orientation == np.eye(3)) and not trajectory.base_angular_velocity.any())
        self._planned = [self._plan_sample(i) for i in range(len(trajectory))]  # see planned

    # ------------------------------------------------------------------ sway
    def sway_path(self, harmonics: int = SWAY_HARMONICS) -> np.ndarray:
        """The trunk's sway over the planned cycle, (3, N, 3): offsets [m], rates [m/s] and
        accelerations [m/s^2] (world x, y; z = 0) of the reference from the planned trunk.

        At each sample the target moves the robot's centre of mass (at the planned posture) a
        share :attr:`TrunkGains.sway` of the way to the centroid of the support polygon to
        come: the stance feet while a leg swings, those of the next swing while all stand. The
        targets are made smooth and periodic by keeping the first ``harmonics`` harmonics of
        the cycle (zero-phase), so the trunk is on its way before each lift-off."""
        traj = self.traj
        n = len(traj)
        target = np.zeros((n, 3))
        if self.gains.sway == 0.0:
            return np.zeros((3, n, 3))
        com = self.evaluator.center_of_mass(traj.q)
        swinging = ~traj.stance
        next_swing = np.array([next(((k + d) % n for d in range(n) if swinging[(k + d) % n].any()), k) for k in range(n)])
        for k, j in enumerate(next_swing):
            support = traj.stance[j]
            target[k, :2] = self.gains.sway * (traj.feet[j, support, :2].mean(axis=0) - com[k, :2])
        spectrum = np.fft.rfft(target, axis=0)
        spectrum[harmonics + 1:] = 0.0
        omega = 2 * np.pi * np.fft.rfftfreq(n, traj.dt)[:, None]
        return np.stack([np.fft.irfft(spectrum * (1j * omega) ** order, n, axis=0) for order in range(3)])

    # ------------------------------------------------------------------ reference
    def reference(self, t: float, i: int, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The trunk's reference position and velocity (3,) [m, m/s], world, at time t [s]
        (planned sample i): the planned trunk from ``origin`` (x, y where it settled), its
        speed ramped up linearly from rest over :attr:`TrunkGains.start_ramp` (the robot
        starts standing), so its position lags the plan by half the ramp's time at speed."""
        traj, tau = self.traj, self.gains.start_ramp
        cycle = math.floor(t / traj.cycle_time + 1e-9)
        lag = t - t * t / (2 * tau) if t < tau else tau / 2  # [s] behind the plan
        velocity = traj.base_velocity[i] * (min(1.0, t / tau) if tau > 0 else 1.0)
        position = traj.base_position[i] + cycle * self.cycle_shift - traj.base_velocity[i] * lag + self.sway[0, i]
        return position + [origin[0], origin[1], 0.0], velocity + self.sway[1, i]

    def planned(self, i: int) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        """At planned sample i: the feedforward wrench (6,) [N, N m] in world axes (the plan's
        body-frame floating-base wrench turned by the planned orientation, plus the sway's
        acceleration), the planned feet (4, 3) [m] from the trunk origin in world axes (the
        plan's body-frame feet turned likewise, less the sway: footholds stay put), and the
        planned attitude (orientation (3, 3) world from body, angular velocity (3,) [rad/s]
        world), None for a level plan (whose body axes are the world's). Tabulated once per
        run (read-only arrays): a control tick only looks it up."""
        return self._planned[i]

    def _plan_sample(self, i: int) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        """:meth:`planned`'s value at sample i, computed."""
        traj, sway = self.traj, self.sway[:, i]
        accel = np.r_[self.mass * sway[2], 0.0, 0.0, 0.0]
        if self.level:
            out = traj.wrench[i] + accel, traj.feet[i] - sway[0], None
        else:
            R = traj.base_orientation[i]
            wrench = np.r_[R @ traj.wrench[i, :3], R @ traj.wrench[i, 3:]]
            out = wrench + accel, traj.feet[i] @ R.T - sway[0], (R.copy(), traj.base_angular_velocity[i].copy())
        for array in (out[0], out[1], *(out[2] or ())):
            array.flags.writeable = False
        return out

    # ------------------------------------------------------------------ kinematics
    def kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Feet relative to the trunk origin, world axes (4, 3) [m], and their leg Jacobians
        (4, 3, 3) [m/rad], ``LOCAL_WORLD_ALIGNED``, at Pinocchio configuration ``q``."""
        pin, model, data, robot = self.pin, self.model, self.data, self.robot
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        feet, jac = np.zeros((4, 3)), np.zeros((4, 3, 3))
        for leg, frame in enumerate(robot.foot_frames):
            feet[leg] = data.oMf[frame].translation - q[:3]
            jac[leg] = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, robot.v_index[leg]]
        return feet, jac

    def static_plan(self, q_legs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Wrench (6,) and free torques (4, 3) of the robot standing still in posture ``q_legs``."""
        zero = np.zeros((4, 3))
        return self.evaluator.inverse_dynamics(q_legs, zero, zero, np.zeros(3), np.zeros(3))

    # ------------------------------------------------------------------ the law
    def wrench(self, q: np.ndarray, v: np.ndarray, base: np.ndarray, base_velocity: np.ndarray,
               feedforward: np.ndarray, dt: float = 0.0,
               attitude: tuple[np.ndarray, np.ndarray] | None = None, rotation: Rotation | None = None) -> np.ndarray:
        """The wrench (6,) [N, N m] asked of the stance feet, world axes, about the trunk origin,
        for the Pinocchio state (q, v) and the planned trunk position and velocity (3,); ``dt``
        [s] the time since the last call, over which the position error is integrated (0:
        the integral as it is); ``attitude`` the planned orientation (3, 3) and angular
        velocity (3,) [rad/s, world] the trunk follows (None: level, at rest); ``rotation``
        the trunk's Rotation of ``q[3:7]`` where the caller has it (None: made here)."""
        rotation = rotation if rotation is not None else Rotation.from_quat(q[3:7])
        R = rotation.as_matrix()
        velocity, omega = R @ v[:3], R @ v[3:6]
        error = base - q[:3]
        limit = self.integral_limit
        self.error_integral = np.clip(self.error_integral + dt * error[:2], -limit, limit)
        force = feedforward[:3] + self.kp_pos * error + self.kd_pos * (base_velocity - velocity)
        force[:2] += self.ki_pos * self.error_integral
        inertia = R @ self.inertia @ R.T
        if attitude is None:
            tilt = rotation.as_rotvec()
            moment = feedforward[3:] + inertia @ (-self.wr2 * tilt - self.wr_d * omega)
        else:  # e_R: the rotation vector from the measured to the planned orientation, world axes
            R_ref, omega_ref = attitude
            e_R = Rotation.from_matrix(R_ref @ R.T).as_rotvec()
            moment = feedforward[3:] + inertia @ (self.wr2 * e_R + self.wr_d * (omega_ref - omega))
        return np.concatenate([force, moment])

    def reachable(self, feet: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """The part of ``wrench`` (6,) that stance feet at ``feet`` (n, 3) [m, from the trunk
        origin] can supply, chosen in the metric ``diag(1, 1, 1, w, w, w)``
        (w = :attr:`TrunkGains.moment_weight` [1/m^2]): the wrench of the forces F minimising
        ``|F_err|^2 + w |M_err|^2``. The wrench itself for three or more feet not in a line;
        for two (a trot) the moment about the line through them goes, the forces giving way
        where the weight puts moments first."""
        n = len(feet)
        C = equilibrium_matrices(np.asarray(feet, dtype=float))
        if n and np.linalg.matrix_rank(C, tol=1e-9) == 6:
            return wrench
        S = np.sqrt(np.r_[np.ones(3), np.full(3, self.gains.moment_weight)])
        forces = np.linalg.lstsq(S[:, None] * C, S * wrench, rcond=None)[0]
        return C @ forces

    def stance_hold(self, q_legs: np.ndarray, qd_legs: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray) -> np.ndarray:
        """The posture hold's joint PD (4, 3) [N m] of every leg from its measured joint angles
        and rates ``q_legs``, ``qd_legs`` (4, 3) [rad, rad/s] towards the planned ``q_ref``,
        ``qd_ref``; the caller adds it on the stance legs of an ``INADMISSIBLE`` allocation
        (module docstring, 2.)."""
        return self.kp_hold * (q_ref - q_legs) + self.kd_hold * (qd_ref - qd_legs)

    def raibert_shift(self, velocity_error: np.ndarray) -> np.ndarray:
        """The foothold's Raibert shift (3,) [m, world]: :attr:`raibert` [s] times the
        trunk's horizontal velocity error (3,) [m/s], at most :data:`MAX_SHIFT` h long."""
        shift = self.raibert * np.array([velocity_error[0], velocity_error[1], 0.0])
        limit = MAX_SHIFT * self.h
        norm = np.linalg.norm(shift)
        if norm > limit:
            shift *= limit / norm
        return shift

    def swing_torques(self, legs, feet, jacobians, qd_legs, planned_feet, qd_ref, swing_time,
                      velocity_error) -> np.ndarray:
        """Joint PD (n, 3) [N m] of the legs ``legs`` (n indices or a (4,) mask) towards their
        planned foot positions: the error from ``feet`` (measured, world axes, from the trunk
        origin, (n, 3) [m]) to ``planned_feet`` (the plan's body-frame feet, read in world axes:
        the foot paths stay level when the trunk tilts) shifted by the Raibert correction
        (blended in over ``swing_time`` [s] since lift-off, (n,)), mapped to joint errors
        through the Jacobians (n, 3, 3); damping about the planned joint rates; every per-leg
        argument holds those legs' rows. The caller adds the free torques."""
        shift = self.raibert_shift(velocity_error)
        s = np.clip(swing_time / self.swing_time, 0.0, 1.0) if self.swing_time > 0 else np.zeros(len(feet))
        blend = s * s * (3.0 - 2.0 * s)  # smoothstep: 0 at lift-off, 1 at touch-down
        error = planned_feet + blend[:, None] * shift - feet
        joint_error = np.einsum("lij,lj->li", np.linalg.pinv(jacobians), error)
        return self.kp_swing[legs] * joint_error + self.kd_swing[legs] * (qd_ref - qd_legs)
