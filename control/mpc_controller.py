"""The convex MPC (:class:`~footforce.control.mpc.ConvexMPC`) as the closed loop's stance
controller: the measured state in, the stance feet's forces over the horizon out.

Each solve (every :attr:`MPCSettings.every` control steps, and at every planned contact
switch, so that step 0's stance is the one in force until the next solve), from the
*measured* state (Pinocchio's, of MuJoCo's):

1. **State** x_0: roll, pitch, yaw of the trunk (Z-Y-X), the robot's centre of mass and
   its velocity, and as omega ``I_w^-1 L``, L the centroidal angular momentum and I_w the
   MPC's inertia in world axes (``pinocchio.ccrba``, world axes): the momentum of the legs'
   own motion, which a single rigid body leaves out, is in the measured state.
2. **Reference** at the end of each of the N steps: the trunk controller's reference
   (:meth:`~footforce.control.trunk_controller.TrunkController.reference`: the planned trunk
   from where the robot settled, its speed ramped up from rest) plus the planned posture's
   centre-of-mass offset; level, no turn (the plan's yaw 0, unwrapped next to the measured
   yaw), omega 0. Its x and y move on by ``wi`` times the integral of the centre of mass's
   horizontal error (``wi`` = :attr:`~footforce.control.trunk_controller.TrunkGains.integral`,
   the shift at most :data:`INTEGRAL_SHIFT` h), as the trunk controller's integral term:
   the legs' own inertia, which a single rigid body leaves out, would otherwise leave the
   trunk behind its reference.
3. **Schedule and feet** from the plan (:func:`~footforce.control.mpc_reference.plan_horizon`),
   step 0's stance the plan's of this instant; a foot on the ground now is held where it
   is measured for as long as its stance lasts in the horizon (relative to the centre of
   mass the reference moves on from the measured one), later stances at their planned
   touch-downs relative to the planned centre of mass, moved by the swing law's Raibert
   shift of the velocity error now (where the swing legs will put them).
4. **Robot**: the whole robot's mass and its composite inertia about the centre of mass
   at the planned posture of t = 0 (``pinocchio.ccrba`` of the model MuJoCo simulates,
   :func:`~footforce.control.mujoco_model.physical_model`), as one rigid body.

Step 0's forces F (world axes) are held until the next solve; the runner maps them to
joint torques as the trunk controller's, ``tau = free - J^T F`` on the stance legs (J the
measured feet's ``LOCAL_WORLD_ALIGNED`` Jacobians), and drives the swing legs by the trunk
controller's swing law (:meth:`~footforce.control.trunk_controller.TrunkController.swing_torques`).
A failed solve falls back on the last plan's next step (``fallback="previous"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from footforce.control.mpc import DEFAULT_FORCE_WEIGHT, DEFAULT_STEPS, ConvexMPC, MPCResult, default_dt
from footforce.control.mpc_reference import plan_horizon
from footforce.control.trunk_controller import TrunkController
from footforce.errors import ConfigError

__all__ = ["CLOSED_LOOP_WEIGHTS", "MAX_DEFAULT_DT", "MPCController", "MPCSettings", "composite_rigid_body"]

#: Q of the closed loop (roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz): MIT's
#: (:data:`~footforce.control.mpc.DEFAULT_WEIGHTS`) with the x, y, vx and vy weights 5
#: times theirs (the footholds here are the plan's, not re-planned every step, and on feet
#: that stay put MIT's weights let the trunk drift sideways: docs/mpc.md, "The cost"), roll
#: and pitch 20 times theirs and wx, wy 0.05: on a trot's two feet MIT's let Go1's trunk
#: roll by 19 and pitch by 13 degrees (docs/closed-loop.md, "The convex MPC")
CLOSED_LOOP_WEIGHTS = (5.0, 5.0, 10.0, 10.0, 10.0, 50.0, 0.05, 0.05, 0.3, 1.0, 1.0, 0.1)
#: the largest shift of the reference by the integral term, as a share of the body height
INTEGRAL_SHIFT = 0.2
#: the longest MPC step by default [s] (a slow walk's cycle / 16 would be coarser than its swings)
MAX_DEFAULT_DT = 0.05


@dataclass(frozen=True)
class MPCSettings:
    """The MPC controller's settings (``SimOptions.mpc``).

    ``steps`` N of the horizon; ``dt`` [s] its step (None: one 16th of the gait cycle,
    :func:`~footforce.control.mpc.default_dt`, at most :data:`MAX_DEFAULT_DT`); ``every``
    control steps between solves (None: ``dt`` over the control period, rounded; a planned
    contact switch solves at once too); ``weights`` Q (12,) and ``force_weight`` alpha of
    the cost (:class:`~footforce.control.mpc.ConvexMPC`); ``solver`` its backend.
    """

    steps: int = DEFAULT_STEPS
    dt: float | None = None
    every: int | None = None
    weights: tuple[float, ...] = CLOSED_LOOP_WEIGHTS
    force_weight: float = DEFAULT_FORCE_WEIGHT
    solver: str = "daqp"

    def __post_init__(self):
        if self.every is not None and (isinstance(self.every, bool) or not isinstance(self.every, int)
                                       or self.every < 1):
            raise ConfigError(f"MPCSettings.every must be None or an integer >= 1 [control steps], got {self.every!r}")
        if self.dt is not None and (isinstance(self.dt, bool) or not isinstance(self.dt, (int, float))
                                    or not (math.isfinite(self.dt) and self.dt > 0)):
            raise ConfigError(f"MPCSettings.dt must be None or a finite number > 0 [s], got {self.dt!r}")


def composite_rigid_body(model, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The whole robot of Pinocchio ``model`` at configuration ``q`` (its trunk at the world
    origin, level) as one rigid body: mass [kg], its inertia about the centre of mass in
    trunk axes (3, 3) [kg m^2] and the centre of mass relative to the trunk origin (3,) [m]
    (``pinocchio.ccrba``)."""
    from footforce.dynamics.urdf import pinocchio

    pin = pinocchio()
    data = model.createData()
    q = np.array(q, dtype=float, copy=True)
    q[:7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    pin.ccrba(model, data, q, np.zeros(model.nv))
    inertia = np.array(data.Ig.inertia)
    return float(data.Ig.mass), 0.5 * (inertia + inertia.T), np.array(data.com[0])


class MPCController:
    """The stance forces of the module docstring for one robot, its plan and its trunk
    controller (whose reference and kinematics it shares); ``mu`` and ``fz_min``/``fz_max``
    [N] the contact model of every stance cell; ``dt_control`` [s] the control period."""

    def __init__(self, trunk: TrunkController, settings: MPCSettings, *, mu: float, fz_min=0.0,
                 fz_max=np.inf, dt_control: float):
        traj = trunk.traj
        self.trunk, self.traj, self.settings = trunk, traj, settings
        self.physical = trunk.physical
        self.data = self.physical.createData()
        mass, inertia, self.com_offset = composite_rigid_body(self.physical, trunk.evaluator.configuration(traj.q[0]))
        self.mass, self.mpc_inertia = mass, inertia
        dt = settings.dt if settings.dt is not None else min(default_dt(traj.cycle_time), MAX_DEFAULT_DT)
        self.mpc = ConvexMPC(mass, inertia, steps=settings.steps, dt=dt, weights=settings.weights,
                             force_weight=settings.force_weight, mu=mu, fz_min=fz_min, fz_max=fz_max,
                             gravity=trunk.g, solver=settings.solver, fallback="previous")
        self.every = settings.every if settings.every is not None else max(1, round(dt / dt_control))
        self.result: MPCResult | None = None
        self.solved_at = 0.0  # the time of the last solve [s]
        self.error_integral = np.zeros(2)  # int (reference - measured centre of mass) dt over x, y [m s]
        self.integral_limit = INTEGRAL_SHIFT * trunk.h / max(trunk.gains.integral, 1e-300)  # [m s]
        self.stance = np.zeros(4, bool)  # the stance of the last solve
        self.since = 0  # control steps since the last solve

    @property
    def name(self) -> str:
        """The summary's ``allocator`` of an MPC run: the MPC's name (e.g. ``mpc-force``)."""
        return self.mpc.name

    def state(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """x_0 (12,) of the Pinocchio state (q, v): roll, pitch, yaw [rad], the centre of
        mass [m], omega = I_w^-1 L [rad/s] (L the centroidal angular momentum) and the
        centre of mass's velocity [m/s], world axes."""
        from footforce.dynamics.urdf import pinocchio

        pin = pinocchio()
        rotation = Rotation.from_quat(q[3:7])
        yaw, pitch, roll = rotation.as_euler("ZYX")
        pin.ccrba(self.physical, self.data, q, v)  # the centre of mass and the centroidal momentum
        R = rotation.as_matrix()
        omega = np.linalg.solve(R @ self.mpc_inertia @ R.T, self.data.hg.angular)
        return np.concatenate([[roll, pitch, yaw], self.data.com[0], omega, self.data.hg.linear / self.mass])

    def forces(self, t: float, q: np.ndarray, v: np.ndarray, feet: np.ndarray, stance: np.ndarray,
               origin: np.ndarray) -> tuple[np.ndarray, MPCResult | None]:
        """The forces (4, 3) [N, world axes] on the feet at time t [s] of the gait (zero on
        swing feet), and the solve made now (None where the last one's forces still hold):
        ``q``, ``v`` the measured Pinocchio state, ``feet`` (4, 3) the measured feet
        relative to the trunk origin (world axes) [m], ``stance`` (4,) the planned stance
        now, ``origin`` (x, y) [m] where the robot settled."""
        due = self.result is None or self.since >= self.every or not np.array_equal(stance, self.stance)
        if not due:
            self.since += 1
            return self.result.forces, None
        x0 = self.state(q, v)
        # integral action on x, y: what the model leaves out (the legs' own inertia) would
        # otherwise leave the trunk behind its reference (the trunk controller's integral term)
        error = (self.trunk.reference(t, self.sample(t), origin)[0] + self.com_offset - x0[3:6])[:2]
        limit = self.integral_limit
        self.error_integral = np.clip(self.error_integral + (t - self.solved_at) * error, -limit, limit)
        self.result = self.mpc.solve(*self.horizon(t, x0, q[:3] + feet, stance, origin))
        self.stance, self.since, self.solved_at = stance.copy(), 1, t
        return self.result.forces, self.result

    def planned_horizon(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`horizon` at time t [s] of the plan from the planned state (the robot where
        the plan puts it, from the world origin, at the planned speed), the integral term as
        it is: the horizons ``footforce bench timing`` times."""
        traj, evaluator, i = self.traj, self.trunk.evaluator, self.sample(t)
        q = evaluator.configuration(traj.q[i])
        q[:3] = traj.base_position[i] + math.floor(t / traj.cycle_time + 1e-9) * self.trunk.cycle_shift
        v = evaluator.velocity(traj.qd[i], traj.base_velocity[i])
        feet = self.trunk.kinematics(q)[0]
        return self.horizon(t, self.state(q, v), q[:3] + feet, traj.stance[i], np.zeros(2))

    def horizon(self, t, x0, feet, stance, origin) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(state, reference, schedule, feet) of the solve at time t [s] from the measured
        state ``x0`` (12,), the feet ``feet`` (4, 3) [m, world], the planned ``stance`` now
        and the ``origin`` (see :meth:`forces`)."""
        traj, N, dt = self.traj, self.mpc.steps, self.mpc.dt
        times = t + dt * np.arange(N + 1)
        references = [self.trunk.reference(s, self.sample(s), origin) for s in times]
        base = np.array([position for position, _ in references])
        base_velocity = np.array([velocity for _, velocity in references[1:]])
        reference = np.zeros((N, 12))
        reference[:, 2] = 2 * math.pi * round(x0[2] / (2 * math.pi))  # the plan's yaw 0, unwrapped
        reference[:, 3:6] = base[1:] + self.com_offset
        reference[:, 3:5] += self.trunk.gains.integral * self.error_integral
        reference[:, 9:12] = base_velocity
        schedule, planned = plan_horizon(t, N, dt, traj.base_position, traj.base_velocity, traj.stance, traj.feet,
                                         cycle_time=traj.cycle_time, com_offset=self.com_offset)[1:]
        schedule[0] = stance
        # a foot on the ground now stays where it is, the centre of mass moving as the reference does
        com = x0[3:6] + 0.5 * (base[:-1] + base[1:]) - base[0]  # (N, 3) at each step's middle
        held = np.logical_and.accumulate(schedule, axis=0) & stance
        measured = feet[None, :, :] - com[:, None, :]
        # a later stance lands where the swing law puts it: the planned foothold moved by the
        # Raibert shift of the trunk's velocity error (TrunkController.swing_torques)
        shift = self.trunk.raibert_shift(x0[9:12] - base_velocity[0])
        return x0, reference, schedule, np.where(held[..., None], measured, planned + shift)

    def sample(self, t: float) -> int:
        """The plan's sample index of time t [s] (modulo the cycle)."""
        traj = self.traj
        return int(math.floor((t % traj.cycle_time) / traj.dt + 1e-9)) % len(traj)

    @staticmethod
    def joint_torques(free: np.ndarray, jacobians: np.ndarray, forces: np.ndarray, stance: np.ndarray) -> np.ndarray:
        """Eq. (10) on the stance legs, ``tau = free - J^T F`` (4, 3) [N m]; the swing legs'
        ``free`` as given (the caller adds their swing law)."""
        tau = np.array(free, dtype=float, copy=True)
        tau[stance] -= np.einsum("lji,lj->li", jacobians[stance], forces[stance])
        return tau

