"""Closed loop: the robot walking in MuJoCo, its foot forces from any allocator.

:func:`simulate` builds the MuJoCo model of a config (:func:`footforce.control.mujoco_model.build_model`,
from the robot's Pinocchio model), plans one gait cycle with :func:`dynamics.walk`
(periodic in the body frame, repeated for every cycle while the body moves forward at v)
and runs the trunk controller of :mod:`footforce.control.trunk_controller` at
``dt_control`` (1 kHz by default), the same for every robot. Each control step, from the
*measured* state (MuJoCo's, as Pinocchio's: :func:`~footforce.control.mujoco_model.to_pinocchio`):

1. stance legs from the gait schedule (the planned contact state of this instant);
2. stance feet and their Jacobians from Pinocchio's kinematics of the measured state,
   relative to the trunk origin in the *level* frame (world axes; ``frame="body"``: trunk
   axes), so the friction cone's axis is the true vertical;
3. the wrench W the trunk controller asks for
   (:meth:`~footforce.control.trunk_controller.TrunkController.wrench`: the planned
   floating-base wrench plus PID on the trunk's pose around the planned motion, gains from
   the robot's mass and inertia), cut to the part the stance feet can supply
   (:meth:`~footforce.control.trunk_controller.TrunkController.reachable`);
4. an :class:`~allocation.AllocationProblem` (feet, W, Jacobians, measured joint rates,
   planned free torques, ``SimOptions.friction_margin`` x ``mu``, the fz bounds with the
   optional load ramp ``SimOptions.load_ramp``) solved by the allocator;
5. joint torques: eq. (10) with the allocated forces on stance legs,
   ``tau = free - J^T F``; on swing legs the planned free torques plus the trunk
   controller's joint PD towards the planned foot path.

Start-up: the robot is placed in the planned posture of t = 0 with the trunk at body height
h (a small seeded perturbation of the trunk pose, ``SimOptions.init_noise``) and settles
for ``SimOptions.settle_time`` on four feet holding that posture; the clock t = 0 of the
gait starts after it. A run stops early when the robot falls (trunk origin below
``fall_height`` x h, or |roll| or |pitch| above ``fall_angle_deg``). A push
(``simulate(push=...)``) counts as survived by :func:`push_recovered`'s rule.

Measurements per control step go into :attr:`SimulationResult.steps` (a DataFrame) and a
summary dict; :meth:`SimulationResult.write` writes ``steps.csv`` and ``summary.csv``.
:func:`simulate` itself writes nothing. Needs ``mujoco`` (a core dependency).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from footforce import dynamics
from footforce.allocation import AllocationProblem, Status, get_allocator, parse_spec
from footforce.control.mpc_controller import MPCController, MPCSettings
from footforce.control.mujoco_model import CONTACT_TIMECONST, IMPRATIO, TIMESTEP, build_model, import_mujoco, to_pinocchio
from footforce.control.trunk_controller import TrunkController, TrunkGains
from footforce.dynamics.config import LEG_NAMES, Config, gait_names
from footforce.dynamics.gait import schedule
from footforce.errors import ConfigError, ProblemError
from footforce.files import write_atomic
from footforce.problem_defaults import MU, Bounds

FRAMES = ("level", "body")
#: what drives the stance legs: the trunk controller with an allocator, or the convex MPC
CONTROLLERS = ("trunk", "mpc")
#: one control step of the log, as measured after the step (world axes; legs LF RF LH RH):
#: :meth:`_Runner.steps_frame` turns these into :attr:`SimulationResult.steps`
STEP_RECORD = np.dtype([
    ("t", "f8"),  # [s]
    ("position", "f8", 3),  # trunk origin x, y, z [m]
    ("rpy", "f8", 3),  # trunk roll, pitch, yaw [rad]
    ("power", "f8"),  # sum |tau qd| over the 12 actuators during the step (tau within the motor limits) [W]
    ("stance", "?", 4),  # planned
    ("contact", "?", 4),  # measured
    ("forces", "f8", (4, 3)),  # measured ground reaction on each foot [N]
    ("slip", "f8", 4),  # horizontal travel of each stance foot in the step [m]
    ("q", "f8", (4, 3)),  # joint angles [rad]
    ("alloc_ok", "?"),  # the allocation's status OPTIMAL
    ("alloc_us", "f8"),  # its solve time [us]
    ("shortfall", "f8", 6),  # |C F - W| per axis of the allocation's problem [N, N, N, N m, N m, N m]
])
#: the wrench axes of the shortfall columns, with their units
WRENCH_AXES = (("fx", "N"), ("fy", "N"), ("fz", "N"), ("mx", "Nm"), ("my", "Nm"), ("mz", "Nm"))
#: how long a ``push`` lasts [s]
PUSH_DURATION = 0.1
#: Summary entries that measure the computer, not the run (differ between identical runs).
TIMING_KEYS = ("alloc_median_us", "wall_time_s")
#: the share of its planned distance a pushed run must walk, without a fall, for the push to count as survived
PUSH_RECOVERY_SHARE = 0.9


def push_recovered(push_N: float, fell: bool, distance_ratio: float) -> bool | float:
    """Whether a run survived its push (docs/closed-loop.md): no fall, and at least
    :data:`PUSH_RECOVERY_SHARE` of the planned distance walked; NaN for a run without a
    push (``push_N`` 0). The summary's ``push_recovered`` and ``bench closed-loop``'s
    column of the same name."""
    if not push_N:
        return math.nan
    return bool(not fell and distance_ratio >= PUSH_RECOVERY_SHARE)


@dataclass(frozen=True)
class Gains:
    """Deprecated (goes in the next release): the gains of the paper robot's own controller
    of earlier releases (trunk PD on the wrench, joint PD: ``kp_pos``/``kd_pos`` [N/m, N s/m],
    ``kp_rot``/``kd_rot`` [N m/rad, N m s/rad], ``kp_joint``/``kd_joint`` and
    ``kp_joint_stance``/``kd_joint_stance`` [N m/rad, N m s/rad]).

    What it does now: nothing but warn. Every robot, the paper's too, walks on the trunk
    controller (:class:`~footforce.control.trunk_controller.TrunkGains`: natural
    frequencies and a damping ratio, the gains following from the robot's mass and
    inertia); ``simulate(gains=...)`` still takes one, with a DeprecationWarning, and walks
    on ``trunk_gains``.
    """

    kp_pos: tuple[float, float, float] = (150.0, 150.0, 400.0)
    kd_pos: tuple[float, float, float] = (15.0, 15.0, 25.0)
    kp_rot: tuple[float, float, float] = (8.0, 8.0, 4.0)
    kd_rot: tuple[float, float, float] = (0.4, 0.4, 0.2)
    kp_joint: tuple[float, float, float] = (10.0, 10.0, 1.0)
    kd_joint: tuple[float, float, float] = (0.1, 0.1, 0.004)
    kp_joint_stance: tuple[float, float, float] | None = (10.0, 10.0, 5.0)
    kd_joint_stance: tuple[float, float, float] | None = (0.1, 0.1, 0.01)

    def __post_init__(self):
        warnings.warn("Gains tunes nothing since every robot walks on the trunk controller: use "
                      "footforce.control.trunk_controller.TrunkGains (Gains goes in the next release)",
                      DeprecationWarning, stacklevel=3)


@dataclass(frozen=True)
class SimOptions:
    """Simulation settings beyond :func:`simulate`'s arguments.

    ``timestep`` MuJoCo step [s] (must divide ``dt_control``); ``settle_time`` [s] on four
    feet before the gait starts; ``init_noise`` standard deviations of the seeded initial
    trunk perturbation (x, y [m], roll, pitch, yaw [rad]); ``fall_height`` fraction of h
    below which the robot has fallen; ``fall_angle_deg`` roll/pitch limit [deg];
    ``frame`` "level" or "body" (allocation frame, see the module docstring);
    ``foot_radius`` [m] the feet's contact spheres (None: the robot's,
    :func:`~footforce.control.mujoco_model.robot_foot_radius`: 5 mm on the paper's robot, a
    URDF's foot sphere); ``urdf_foot_radius`` [m] its name in earlier releases (used where
    ``foot_radius`` is None); ``impratio`` MuJoCo friction impedance ratio;
    ``contact_timeconst`` [s] foot-floor contact stiffness (MuJoCo solref);
    ``noslip_iterations`` MuJoCo's no-slip iterations (0 = off); ``bounds`` the fz bounds
    [N] and torque limit [N m] of every allocation problem
    (:class:`~footforce.problem_defaults.Bounds`; default: fz >= 0, no other);
    ``friction_margin`` in (0, 1]: the allocation problems' mu is this times the floor's
    (default 0.7, under 1/sqrt 2: the default friction pyramid, whose corners reach
    sqrt 2 mu, stays inside the floor's Coulomb cone; at 1 an allocator that leans on
    friction -- qp-torque, qp-joule -- plans forces at the pyramid's corners, and the feet
    slide: Go1's wave walk fell at 40 % of its distance). The model settings default to
    those of :func:`~footforce.control.mujoco_model.build_model`. ``load_ramp`` [s]: the normal-force
    bound of a stance foot ramps from ``fz_min`` up to the robot's weight over this time
    after its touch-down and back down over this time before its lift-off (as TSID does),
    so the load moves between feet smoothly instead of at the switch; 0: off. It needs
    overlapping stance (a walk, duty factor > 0.5): in a trot at duty 0.5 the pair that
    lifts and the pair that lands would both be near 0 at the switch. ``mpc``: the MPC
    controller's settings (:class:`~footforce.control.mpc_controller.MPCSettings`), for
    ``simulate(controller="mpc")``.
    """

    timestep: float = TIMESTEP
    settle_time: float = 0.25
    init_noise: tuple[float, float, float, float, float] = (1e-3, 1e-3, 0.003, 0.003, 0.003)
    fall_height: float = 0.5
    fall_angle_deg: float = 30.0
    frame: str = "level"
    foot_radius: float | None = None
    impratio: float = IMPRATIO
    contact_timeconst: float = CONTACT_TIMECONST
    noslip_iterations: int = 0
    bounds: Bounds = Bounds()
    urdf_foot_radius: float | None = None
    friction_margin: float = 0.7
    load_ramp: float = 0.0
    mpc: MPCSettings = MPCSettings()


@dataclass(eq=False)
class SimulationResult:
    """One closed-loop run: per-step ``steps`` (DataFrame) and a ``summary`` dict.

    ``steps`` columns: ``t_s`` [s]; trunk pose ``x_m, y_m, z_m, roll_deg, pitch_deg,
    yaw_deg``; per leg L in LF RF LH RH: ``L_stance`` (planned), ``L_contact`` (measured),
    ``L_fx_N, L_fy_N, L_fz_N`` (measured ground reaction on the foot, world axes),
    ``L_slip_m`` (horizontal foot travel in this step while planned stance and in contact),
    ``L_q1_rad, L_q2_rad, L_q3_rad`` (measured joint angles after the step: DH θ_1..θ_3, or
    a URDF robot's joints in ``robot.joint_names`` order);
    ``power_W`` (sum |tau qd| over the 12 actuators), ``alloc_ok``, ``alloc_us``;
    ``shortfall_fx_N`` .. ``shortfall_mz_Nm``: |C F - W| per wrench axis of the step's
    allocation, W the wrench the controller asked for (how far a trot's two feet, a soft
    equilibrium or a fallback left it).
    ``model_report``: lines about inertias the simulation model replaced.
    ``interrupted``: the run was stopped by Ctrl-C (KeyboardInterrupt) after ``summary``'s
    ``steps`` steps; the steps and summary are those of the steps it made.
    """

    steps: pd.DataFrame
    summary: dict[str, Any]
    config: Config
    model_report: tuple[str, ...] = field(default=())
    interrupted: bool = False

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``steps.csv`` and ``summary.csv`` (one row) into ``out_dir`` atomically."""
        out = Path(out_dir)
        steps = write_atomic(out / "steps.csv", lambda tmp: self.steps.to_csv(tmp, index=False))
        summary = write_atomic(out / "summary.csv", lambda tmp: pd.DataFrame([self.summary]).to_csv(tmp, index=False))
        return [steps, summary]

    def __str__(self) -> str:
        s = self.summary
        return (
            f"{s['allocator']} at mu = {s['mu']:g}, {s['cycles']} cycles: "
            f"{s['distance_m']:.4f} of {s['planned_distance_m']:.4f} m ({s['distance_ratio']:.1%}), "
            f"height error mean {s['height_error_mean_m'] * 1e3:.2f} / max {s['height_error_max_m'] * 1e3:.2f} mm, "
            f"|roll| {s['roll_max_deg']:.2f} deg, |pitch| {s['pitch_max_deg']:.2f} deg, "
            f"slip {s['slip_total_m'] * 1e3:.2f} mm (max {s['slip_max_per_stance_m'] * 1e3:.2f} mm per stance), "
            f"power {s['power_mean_W']:.3f} W, peak |F| {s['peak_contact_force_N']:.2f} N, "
            + (f"push {s['push_N']:g} N for {PUSH_DURATION:g} s: {'recovered' if s['push_recovered'] else 'not recovered'}, "
               if s["push_N"] else "")
            + (f"FELL at {s['fell_at_s']:.3f} s: {s['failure']}" if s["fell"] else "no fall")
        )

    __repr__ = __str__


# ---------------------------------------------------------------------------- helpers
def _check_inputs(mu, cycles, dt_control, options: SimOptions) -> None:
    if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not math.isfinite(mu) or mu <= 0:
        raise ConfigError(f"mu must be a finite number > 0, got {mu!r}")
    if isinstance(cycles, bool) or not isinstance(cycles, (int, np.integer)) or cycles <= 0:
        raise ConfigError(f"cycles must be a positive integer, got {cycles!r}")
    if isinstance(dt_control, bool) or not isinstance(dt_control, (int, float)) or not dt_control > 0:
        raise ConfigError(f"dt_control must be a number > 0 [s], got {dt_control!r}")
    n_sub = dt_control / options.timestep
    if not options.timestep > 0 or abs(n_sub - round(n_sub)) > 1e-9 * n_sub or round(n_sub) < 1:
        raise ConfigError(
            f"SimOptions.timestep = {options.timestep!r} s must divide dt_control = {dt_control!r} s"
        )
    if options.frame not in FRAMES:
        raise ConfigError(f"SimOptions.frame must be one of {FRAMES}, got {options.frame!r}")
    if options.settle_time < 0:
        raise ConfigError(f"SimOptions.settle_time must be >= 0 [s], got {options.settle_time!r}")
    _check_option("friction_margin", options.friction_margin, lambda x: 0.0 < x <= 1.0, "a number in (0, 1]")
    _check_option("load_ramp", options.load_ramp, lambda x: math.isfinite(x) and x >= 0.0, "a finite number >= 0 [s]")
    if not isinstance(options.bounds, Bounds):
        raise ConfigError(f"SimOptions.bounds must be a footforce.problem_defaults.Bounds, got {options.bounds!r}")
    if not isinstance(options.mpc, MPCSettings):
        raise ConfigError(f"SimOptions.mpc must be a footforce.control.mpc_controller.MPCSettings, got {options.mpc!r}")


def _check_option(name: str, value, holds, what: str) -> None:
    """ConfigError naming ``SimOptions.<name>`` unless ``value`` is a real number (not a
    bool) for which ``holds(value)``; ``what`` says what it must be."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not holds(value):
        raise ConfigError(f"SimOptions.{name} must be {what}, got {value!r}")


def _check_push(push) -> None:
    if isinstance(push, bool) or not isinstance(push, (int, float)) or not math.isfinite(push):
        raise ConfigError(f"push must be a finite force [N], got {push!r}")


def _make_allocator(allocator, options: Mapping[str, Any] | None):
    if not isinstance(allocator, str):
        if not hasattr(allocator, "allocate"):
            raise ConfigError(f"allocator must be a spec (a registered name, or MODULE:ATTRIBUTE) or have "
                              f".allocate(problem), got {allocator!r}")
        if options:
            raise ConfigError("allocator_options apply only to an allocator given by name")
        return allocator, getattr(allocator, "name", type(allocator).__name__)
    name, opts = parse_spec(allocator)  # a spec as for `footforce bench`
    opts |= dict(options or {})
    if name.startswith("qp-"):
        # a friction-limited wrench may be infeasible: relax the equilibrium, keep the cone
        opts.setdefault("fallback", "soft")
    try:
        return get_allocator(name, **opts), allocator
    except TypeError as exc:  # get_allocator's message names the option
        raise ProblemError(str(exc)) from None


# ---------------------------------------------------------------------------- simulate
def default_gait(config: str | Path) -> str | None:
    """The gait ``footforce simulate`` walks a preset or file in: ``"trot"`` where it names
    one (``[gaits.trot]``), else None (its ``[gait]``)."""
    return "trot" if "trot" in gait_names(config) else None


def check_controller(controller) -> None:
    """A ConfigError unless ``controller`` is one of :data:`CONTROLLERS`."""
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller must be one of {CONTROLLERS}, got {controller!r}")


def simulate(
    config: Config | str = "paper",
    allocator: Any = "qp-force",
    cycles: int = 3,
    mu: float = MU,
    seed: int = 0,
    dt_control: float = 1e-3,
    allocator_options: Mapping[str, Any] | None = None,
    progress: bool = True,
    *,
    gait: str | None = None,
    push: float = 0.0,
    gains: Gains | None = None,
    trunk_gains: TrunkGains | None = None,
    options: SimOptions | None = None,
    controller: str = "trunk",
) -> SimulationResult:
    """Walk ``cycles`` gait cycles of ``config`` in MuJoCo on friction ``mu``.

    Parameters
    ----------
    config : a :class:`~dynamics.config.Config` or a preset name / TOML path.
    allocator : a spec, as ``footforce bench`` takes them: a registered allocator name
        (:func:`allocation.available_allocators`), optionally with options as
        ``NAME:KEY=VALUE,...`` (e.g. ``"qp-force:cone=inner-pyramid"``), or a class or
        factory of one's own as ``MODULE:ATTRIBUTE[:KEY=VALUE,...]``; the summary's
        ``allocator`` is this text. Or an object with ``allocate(problem) -> Allocation``
        (used as is, warm state kept).
    cycles : gait cycles to walk (> 0).
    mu : Coulomb friction of feet and floor in the simulation (> 0); the problems' mu is
        ``SimOptions.friction_margin`` x this (the summary's ``mu_allocation``; only
        friction-constrained allocators use it).
    seed : seeds the initial trunk perturbation (:class:`SimOptions`); same seed, same run.
    dt_control : control period [s]; must divide the cycle time.
    allocator_options : options for :func:`allocation.get_allocator`, on top of those in
        the name (QP allocators get ``fallback="soft"`` unless given).
    progress : show a tqdm progress bar.
    gait : a named gait of the preset or file (``[gaits.NAME]``, e.g. ``"trot"``,
        ``"wave"``; :func:`dynamics.config.load_config`); None: its ``[gait]``.
    push : a lateral push [N] (world +y; negative: -y) on the trunk for 0.1 s
        (:data:`PUSH_DURATION`) from the middle of the run; 0: none. The summary's
        ``push_recovered`` says whether the robot survived it (:func:`push_recovered`).
    gains : deprecated, tunes nothing (:class:`Gains`); ``trunk_gains``:
        :class:`~footforce.control.trunk_controller.TrunkGains` of the trunk controller
        (:mod:`footforce.control.trunk_controller`); ``options``: :class:`SimOptions`
        (defaults when None).
    controller : what drives the stance legs (:data:`CONTROLLERS`): ``"trunk"`` (default),
        the trunk controller's wrench split by ``allocator``; ``"mpc"``, the convex MPC
        (:mod:`footforce.control.mpc_controller`, ``SimOptions.mpc``) at its own rate, its
        first forces through ``tau = free - J^T F``, the swing legs on the trunk
        controller's law; the robot settles on the trunk controller and ``allocator`` either
        way. The summary's ``controller``, and its ``allocator`` the MPC's name.

    Two stance feet (a trot) cannot supply every wrench (the moment about the line through
    them): the trunk controller asks for the part they can
    (:meth:`~footforce.control.trunk_controller.TrunkController.reachable`), the same
    forces a QP allocator's hard equilibrium gives with
    ``wrench_weights=(1, 1, 1, w, w, w)`` on the whole wrench (OUT_OF_REACH), for every
    allocator alike.

    Raises :class:`~footforce.errors.ConfigError` for mu <= 0, cycles <= 0 or a bad
    setting, :class:`~footforce.errors.AllocatorNotFound` for an unknown allocator name,
    :class:`~footforce.errors.ProblemError` for a malformed spec or an option the allocator
    does not take, :class:`~footforce.errors.MissingDependency` without mujoco.
    """
    options = options or SimOptions()
    _check_inputs(mu, cycles, dt_control, options)
    _check_push(push)
    check_controller(controller)
    if not isinstance(config, Config):
        config = dynamics.load_config(config, warn_unphysical=False, gait=gait)  # reported in model_report
    elif gait is not None:
        raise ConfigError(f"gait = {gait!r} picks a gait of a preset or file; config {config.name!r} is already built")
    plan_config = config if abs(config.gait.dt - dt_control) < 1e-15 else config.with_overrides({"gait.dt": dt_control}, config.name)
    trajectory = dynamics.walk(plan_config)
    alloc, alloc_name = _make_allocator(allocator, allocator_options)
    mujoco = import_mujoco()
    physics = dict(timestep=options.timestep, impratio=options.impratio, contact_timeconst=options.contact_timeconst,
                   noslip_iterations=options.noslip_iterations)
    if gains is not None:
        warnings.warn("simulate(gains=Gains(...)) tunes nothing since every robot, the paper's too, walks on the trunk "
                      "controller: give trunk_gains=footforce.control.trunk_controller.TrunkGains(...) "
                      "(gains goes in the next release)", DeprecationWarning, stacklevel=2)
    radius = options.foot_radius if options.foot_radius is not None else options.urdf_foot_radius
    built = build_model(config, mu, foot_radius=radius, warn_unphysical=False, **physics)  # reported in model_report
    model = built.compile(f"config {config.name!r}")
    data = mujoco.MjData(model)
    runner = _Runner(config, trajectory, built, model, data, mujoco, alloc, trunk_gains or TrunkGains(), options, mu,
                     dt_control)
    if controller == "mpc":
        runner.use_mpc()
        alloc_name = runner.mpc.name
    try:
        runner.start(np.random.default_rng(seed))
    except ProblemError as exc:
        runner.fail(0.0, f"allocation problem rejected while settling: {exc}")
    n_steps = int(round(cycles * config.gait.cycle_time / dt_control))
    if push:
        start = 0.5 * n_steps * dt_control
        runner.push_window, runner.push_force = (start, start + PUSH_DURATION), np.array([0.0, float(push), 0.0])
    wall = time.perf_counter()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_steps, desc=f"simulate {alloc_name} mu={mu:g}", unit="step", leave=False, mininterval=0.5)
    interrupted = False
    try:
        for k in range(n_steps if runner.fell_at is None else 0):
            try:
                runner.step(k)
            except ProblemError as exc:  # e.g. a stretched (singular) leg: the controller failed
                runner.fail(k * dt_control, f"allocation problem rejected: {exc}")
            if bar is not None and k % 200 == 199:
                bar.update(200)
            if runner.fell_at is not None:
                break
    except KeyboardInterrupt:  # Ctrl-C: the steps made so far are the result (``interrupted``)
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - wall
    steps = runner.steps_frame()
    summary = runner.summary(steps, alloc_name, cycles, seed, wall) | {"controller": controller}
    return SimulationResult(steps, summary, config, built.report, interrupted)


class _Runner:
    """The trunk controller (:class:`~footforce.control.trunk_controller.TrunkController`) on
    the model of :func:`~footforce.control.mujoco_model.build_model` (``built``), feet and
    joints by the robot's own names, and the run's measurement log."""

    def __init__(self, config, trajectory, built, model, data, mujoco, allocator, trunk_gains, options, mu, dt_control):
        self.controller = TrunkController(trajectory, trunk_gains)
        self.config, self.traj, self.model, self.data, self.mj = config, trajectory, model, data, mujoco
        self.allocator, self.options, self.mu, self.dt = allocator, options, float(mu), dt_control
        self.mu_allocation = options.friction_margin * self.mu  # what the problems are told
        # the problems' fz bounds and torque limits (the robot's own for "robot"), once
        robot = config.robot
        self.bounds = options.bounds.problem_options(robot_limits=robot.torque_limits)
        self.h = config.gait.body_height
        self.mass = robot.total_mass if config.wrench.weight == "total" else robot.trunk_mass
        self.g = config.wrench.gravity
        self.n_sub = int(round(dt_control / options.timestep))
        self.N = len(trajectory)
        gait = config.gait
        plan = schedule(trajectory.t, gait.cycle_time, gait.duty_factor, gait.liftoff_phases)
        self.swing_times = plan.swing_time  # (N, 4) [s] since lift-off, 0 in stance
        # (N, 4) [s]: the shorter of the time since touch-down and the time to lift-off
        self.stance_margin = np.minimum(plan.stance_time, gait.duty_factor * gait.cycle_time - plan.stance_time)
        # the foot geoms and sites are named by the robot's foot frames (LF RF LH RH), the joints by its joint names
        self.leg_of_geom = {model.geom(n).id: leg for leg, n in enumerate(robot.feet)}
        self.foot_sites = np.array([model.site(n).id for n in robot.feet])
        self.floor = model.geom("floor").id
        self.sole_offset = np.array([0.0, 0.0, -built.foot_radius])  # foot centre -> lowest point [m]
        joints = [[model.joint(str(n)) for n in leg] for leg in robot.joint_names]
        self.q_adr = np.array([[j.qposadr[0] for j in leg] for leg in joints])  # (4, 3) into qpos
        self.v_adr = np.array([[j.dofadr[0] for j in leg] for leg in joints])  # (4, 3) into qvel
        self.trunk_body = 1  # the free-floating trunk: MuJoCo's first body after the world
        self.push_window = (math.inf, math.inf)  # [s] start, end of the push
        self.push_force = np.zeros(3)  # [N], world axes
        self.fall_angle = math.radians(options.fall_angle_deg)  # [rad]
        self.trunk_rotation: Rotation | None = None  # trunk rotation of the current state, see _trunk
        self.fell_at: float | None = None
        self.failure = ""
        self.origin = np.zeros(2)
        self.stance_slip = np.zeros(4)  # slip of the current stance per leg [m]
        self.stance_slips: list[float] = []  # slip of each finished stance [m]
        self.records: list[tuple] = []  # one STEP_RECORD per control step
        self.alloc_fallback = 0
        self.asked_wrench = np.zeros(6)  # the controller's wrench of the step [N, N m]
        limited = model.actuator_ctrllimited.astype(bool)
        self.ctrl_low = np.where(limited, model.actuator_ctrlrange[:, 0], -np.inf)  # [N m]
        self.ctrl_high = np.where(limited, model.actuator_ctrlrange[:, 1], np.inf)
        self.joule_weights = np.asarray(robot.joule_weights, dtype=float).ravel()  # [W/(N m)^2]
        self.torque_hits = 0  # steps with a commanded torque at or beyond its motor's limit
        self.energy = np.zeros(2)  # [J] mechanical sum |tau qd| dt, Joule sum w tau^2 dt
        self.mpc: MPCController | None = None  # the stance legs' controller where not the allocator's
        self.templates: dict[bytes, AllocationProblem] = {}  # the allocation problem of each stance set, see _control

    def use_mpc(self) -> None:
        """Drive the stance legs by the convex MPC (``SimOptions.mpc``) once settled."""
        self.mpc = MPCController(self.controller, self.options.mpc, mu=self.mu_allocation,
                                 fz_min=self.bounds["fz_min"], fz_max=self.bounds["fz_max"], dt_control=self.dt)

    # ------------------------------------------------------------------ state
    def _trunk(self) -> Rotation:
        """World<-trunk rotation of the free joint's quaternion ``qpos[3:7]`` (MuJoCo's order
        w, x, y, z), built once per state: the log after a step and the next step's
        measurement share it (:meth:`_advance` clears it)."""
        if self.trunk_rotation is None:
            self.trunk_rotation = Rotation.from_quat(self.data.qpos[3:7], scalar_first=True)
        return self.trunk_rotation

    def _contact_forces(self):
        """Per leg: in contact with the floor, world-frame force on the foot (4, 3) [N]."""
        d, mj = self.data, self.mj
        forces = np.zeros((4, 3))
        contact = np.zeros(4, bool)
        f6 = np.zeros(6)
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            leg = self.leg_of_geom.get(g2 if g1 == self.floor else g1 if g2 == self.floor else -1)
            if leg is None:  # not a foot on the floor
                continue
            mj.mj_contactForce(self.model, d, c, f6)
            frame = con.frame.reshape(3, 3)  # rows: normal, tangent 1, tangent 2 (world)
            f = frame.T @ f6[:3]  # force of geom1 on geom2 ... sign below
            forces[leg] += f if g1 == self.floor else -f
            contact[leg] = contact[leg] or f6[0] > 0
        return contact, forces

    # ------------------------------------------------------------------ start
    def start(self, rng: np.random.Generator) -> None:
        mj, d, m = self.mj, self.data, self.model
        noise = np.asarray(self.options.init_noise, dtype=float) * rng.standard_normal(5)
        roll, pitch, yaw = noise[2:]
        d.qpos[:3] = [noise[0], noise[1], self.h]
        d.qpos[3:7] = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat(scalar_first=True)
        d.qpos[self.q_adr] = self.traj.q[0]
        d.qvel[:] = 0.0
        mj.mj_forward(m, d)
        # settle on four feet holding the t = 0 posture
        n_settle = int(round(self.options.settle_time / self.dt))
        self.origin = np.array([d.qpos[0], d.qpos[1]])
        settle = self._settle_command()
        for _ in range(n_settle):
            settle()
            self._advance()
            if self._diverged():
                self.fail(0.0, "the simulation diverged while settling (MuJoCo: bad qacc)")
                return
        pos = d.qpos[:3]
        self.origin = np.array([pos[0], pos[1]])
        self.sole = self._soles()
        self.prev_stance = self.traj.stance[0].copy()

    def _advance(self) -> None:
        """One control period of MuJoCo steps (a new state: the cached trunk rotation goes)."""
        for _ in range(self.n_sub):
            self.mj.mj_step(self.model, self.data)
        self.trunk_rotation = None

    # ------------------------------------------------------------------ control
    def _problem_bounds(self, i: int | None, idx: np.ndarray) -> dict:
        """The fz bounds [N] and torque limits [N m] of the problem over the stance legs
        ``idx`` at planned sample ``i`` (None: settling on four feet): ``SimOptions.bounds``,
        per-joint limits picked for the stance legs, and the load ramp
        (``SimOptions.load_ramp``) on each foot's ``fz_max``."""
        bounds = dict(self.bounds)
        if np.ndim(bounds["torque_limits"]) == 2:  # per joint (4, 3): the stance legs'
            bounds["torque_limits"] = np.asarray(bounds["torque_limits"])[idx]
        ramp = self.options.load_ramp
        if ramp > 0.0 and i is not None:
            share = np.clip(self.stance_margin[i, idx] / ramp, 0.0, 1.0)
            if share.min() < 1.0:
                low, high = bounds["fz_min"], bounds["fz_max"]
                ramped = low + share * (max(min(high, self.mass * self.g), low) - low)
                bounds["fz_max"] = np.where(share < 1.0, ramped, high)
        return bounds

    def step(self, k: int) -> None:
        t = k * self.dt
        i = k % self.N
        traj = self.traj
        stance = traj.stance[i]
        status, solve_us, shortfall, solved = (self._command if self.mpc is None else self._mpc_command)(t, i)
        self.alloc_fallback += bool(solved and status.is_fallback)
        ctrl = self.data.ctrl
        self.torque_hits += bool(np.any((ctrl >= self.ctrl_high) | (ctrl <= self.ctrl_low)))
        tau = np.clip(ctrl, self.ctrl_low, self.ctrl_high)  # what MuJoCo's motors apply
        power = float(np.abs(tau * self.data.qvel[self.v_adr].ravel()).sum())
        self.energy += np.array([power, float(self.joule_weights @ tau**2)]) * self.dt
        sole_local = self._sole_points_local()
        pushed = self.push_window[0] <= t < self.push_window[1]
        self.data.xfrc_applied[self.trunk_body, :3] = self.push_force if pushed else 0.0
        self._advance()
        # measurements after the step
        contact, forces = self._contact_forces()
        # slip: horizontal travel of the foot's material point that touched the floor at the
        # start of the step (a rolling sphere's centre moves, its contact point does not)
        moved = self.data.site_xpos[self.foot_sites] + np.einsum("lij,lj->li", self._site_rotations(), sole_local)
        travel = np.hypot(*(moved[:, :2] - self.sole[:, :2]).T)
        self.sole = self._soles()
        counted = stance & contact & self.prev_stance
        slip = np.where(counted, travel, 0.0)
        # per-stance accumulation: a stance ends when the plan leaves stance
        ended = self.prev_stance & ~stance
        self.stance_slips.extend(self.stance_slip[ended].tolist())
        self.stance_slip[ended] = 0.0
        self.stance_slip += slip
        self.prev_stance = stance.copy()
        pos = self.data.qpos[:3]
        yaw, pitch, roll = self._trunk().as_euler("ZYX")
        self.records.append((t + self.dt, pos.copy(), (roll, pitch, yaw), power, stance, contact, forces, slip,
                             self.data.qpos[self.q_adr], status.ok, solve_us, shortfall))
        if self._diverged():
            self.fail(t + self.dt, "the simulation diverged (MuJoCo: bad qacc)")
        elif pos[2] < self.options.fall_height * self.h:
            self.fail(t + self.dt, f"trunk height {pos[2]:.4f} m below {self.options.fall_height:g} h")
        elif abs(roll) > self.fall_angle or abs(pitch) > self.fall_angle:
            self.fail(t + self.dt, f"|roll| or |pitch| above {self.options.fall_angle_deg:g} deg")

    def _site_rotations(self) -> np.ndarray:
        return self.data.site_xmat[self.foot_sites].reshape(4, 3, 3)

    def _soles(self) -> np.ndarray:
        """World position of the lowest point of each spherical foot, (4, 3) [m]."""
        return self.data.site_xpos[self.foot_sites] + self.sole_offset

    def _sole_points_local(self) -> np.ndarray:
        """The lowest foot points in their link frames (material points), (4, 3) [m]."""
        return np.einsum("lji,j->li", self._site_rotations(), self.sole_offset)

    def _diverged(self) -> bool:
        d = self.data
        return not np.all(np.isfinite(d.qpos)) or d.warning[self.mj.mjtWarning.mjWARN_BADQACC].number > 0

    def fail(self, t: float, reason: str) -> None:
        """Stop the run: the robot fell (or the controller could not go on)."""
        if self.fell_at is None:
            self.fell_at, self.failure = t, reason

    # ------------------------------------------------------------------ output
    def steps_frame(self) -> pd.DataFrame:
        log = np.array(self.records, dtype=STEP_RECORD)
        x, y, z = log["position"].T
        roll, pitch, yaw = np.degrees(log["rpy"]).T
        cols: dict[str, Any] = {"t_s": log["t"], "x_m": x, "y_m": y, "z_m": z,
                                "roll_deg": roll, "pitch_deg": pitch, "yaw_deg": yaw}
        for leg, name in enumerate(LEG_NAMES):
            cols[f"{name}_stance"] = log["stance"][:, leg]
            cols[f"{name}_contact"] = log["contact"][:, leg]
            for a, axis in enumerate("xyz"):
                cols[f"{name}_f{axis}_N"] = log["forces"][:, leg, a]
            cols[f"{name}_slip_m"] = log["slip"][:, leg]
            for j in range(3):
                cols[f"{name}_q{j + 1}_rad"] = log["q"][:, leg, j]
        cols["power_W"] = log["power"]
        cols["alloc_ok"] = log["alloc_ok"]
        cols["alloc_us"] = log["alloc_us"]
        for a, (axis, unit) in enumerate(WRENCH_AXES):
            cols[f"shortfall_{axis}_{unit}"] = log["shortfall"][:, a]
        return pd.DataFrame(cols)

    @staticmethod
    def shortfalls(steps: pd.DataFrame) -> dict[str, float]:
        """Largest and mean |C F - W| per wrench axis over the run's steps [N or N m]
        (NaN without steps): how far the allocations met their problems' wrenches."""
        out = {}
        for stat in ("max", "mean"):
            for axis, unit in WRENCH_AXES:
                column = steps[f"shortfall_{axis}_{unit}"]
                out[f"shortfall_{stat}_{axis}_{unit}"] = float(getattr(column, stat)()) if len(steps) else float("nan")
        return out

    def summary(self, steps: pd.DataFrame, name: str, cycles: int, seed: int, wall: float) -> dict[str, Any]:
        planned = self.planned_distance(cycles)
        nan = float("nan")

        def peak(values) -> float:
            values = np.asarray(values, dtype=float)
            return float(np.nanmax(values)) if values.size else nan

        x = steps["x_m"].to_numpy() if len(steps) else np.array([self.data.qpos[0]])
        distance = float(x[-1] - self.origin[0])
        height_error = np.abs(steps["z_m"].to_numpy() - self.h)
        forces = steps[[f"{n}_f{a}_N" for n in LEG_NAMES for a in "xyz"]].to_numpy().reshape(-1, 4, 3)
        contact = steps[[f"{n}_contact" for n in LEG_NAMES]].to_numpy(dtype=bool)
        fn, ft = forces[..., 2], np.hypot(forces[..., 0], forces[..., 1])
        loaded = contact & (fn > 0.05 * self.mass * self.g / 4)
        slips = self.stance_slips + [s for s in self.stance_slip if s > 0]
        return {
            "config": self.config.name,
            "allocator": name,
            "mu": self.mu,
            "mu_allocation": self.mu_allocation,
            **self.options.bounds.columns(),
            "cycles": int(cycles),
            "seed": int(seed),
            "dt_control_s": self.dt,
            "timestep_s": self.options.timestep,
            "planned_distance_m": planned,
            "distance_m": distance,
            "distance_ratio": distance / planned if planned > 0 else nan,
            "lateral_drift_m": peak(np.abs(steps["y_m"].to_numpy() - self.origin[1])),
            "height_error_mean_m": float(height_error.mean()) if height_error.size else nan,
            "height_error_max_m": peak(height_error),
            "roll_max_deg": peak(steps["roll_deg"].abs()),
            "pitch_max_deg": peak(steps["pitch_deg"].abs()),
            "yaw_max_deg": peak(steps["yaw_deg"].abs()),
            "slip_total_m": float(steps[[f"{n}_slip_m" for n in LEG_NAMES]].to_numpy().sum()),
            "slip_max_per_stance_m": float(max(slips)) if slips else 0.0,
            "peak_contact_force_N": peak(np.linalg.norm(forces, axis=-1)),
            "peak_normal_force_N": peak(fn),
            "max_friction_ratio": peak(ft[loaded] / fn[loaded]) if loaded.any() else 0.0,
            "power_mean_W": float(steps["power_W"].mean()) if len(steps) else nan,
            "energy_mech_J": float(self.energy[0]),
            "energy_joule_J": float(self.energy[1]),
            "cost_of_transport": float(self.energy[0] / (self.config.robot.total_mass * self.g * distance))
            if distance > 0 else nan,
            "torque_limit_hits": int(self.torque_hits),
            "push_N": float(self.push_force[1]),
            "push_recovered": push_recovered(float(self.push_force[1]), self.fell_at is not None,
                                             distance / planned if planned > 0 else nan),
            "fell": self.fell_at is not None,
            "fell_at_s": float(self.fell_at) if self.fell_at is not None else nan,
            "failure": self.failure,
            "alloc_not_optimal": int((~steps["alloc_ok"].to_numpy(dtype=bool)).sum()),
            "alloc_fallbacks": int(self.alloc_fallback),
            "alloc_median_us": float(steps["alloc_us"].median()) if len(steps) else nan,
            **self.shortfalls(steps),
            "steps": int(len(steps)),
            "wall_time_s": wall,
        }

    def planned_distance(self, cycles: int) -> float:
        """How far the reference takes the trunk in ``cycles`` cycles [m]: the plan's
        distance, less the lag of its start from rest."""
        return float(self.controller.reference(cycles * self.traj.cycle_time, 0, np.zeros(2))[0][0])

    # ------------------------------------------------------------------ commands
    def _settle_command(self):
        """The command that holds the t = 0 posture on four feet while settling (a callable)."""
        wrench, free = self.controller.static_plan(self.traj.q[0])
        target = np.array([self.origin[0], self.origin[1], self.h])
        stance, zero = np.ones(4, bool), np.zeros((4, 3))
        return lambda: self._control(stance, self.traj.feet[0], zero, free, wrench, target, np.zeros(3), None)

    def _command(self, t: float, i: int):
        """Control step at time t [s] on planned sample i on the allocator: its status, solve
        time [us], shortfall |C F - W| (6,) and True (it solved)."""
        traj = self.traj
        base, base_velocity = self.controller.reference(t, i, self.origin)
        feedforward, planned_feet, attitude = self.controller.planned(i)
        allocation = self._control(traj.stance[i], planned_feet, traj.qd[i], traj.free_torques[i],
                                   feedforward, base, base_velocity, i, attitude)
        shortfall = np.abs(allocation.problem.equilibrium_matrix() @ allocation.forces.ravel() - self.asked_wrench)
        return allocation.status, allocation.solve_time * 1e6, shortfall, True

    def _mpc_command(self, t: float, i: int):
        """Control step at time t [s] on planned sample i on the MPC: the status of the plan
        its forces come from, the solve time [us] (NaN where none was due), no shortfall (no
        wrench is asked: NaN) and whether it solved."""
        traj, ctl, robot = self.traj, self.controller, self.config.robot
        rotation = self._trunk()
        q, v = to_pinocchio(robot, self.data.qpos, self.data.qvel, self.q_adr, self.v_adr, rotation)
        feet, J = ctl.kinematics(q)
        stance = traj.stance[i]
        forces, solved = self.mpc.forces(t, q, v, feet, stance, self.origin)
        tau = self.mpc.joint_torques(traj.free_torques[i], J, forces, stance)
        R = rotation.as_matrix()
        base_velocity = ctl.reference(t, i, self.origin)[1]
        self._drive(tau, stance, feet, J, v[robot.v_index], ctl.planned(i)[1], traj.qd[i], i,
                    R @ v[:3] - base_velocity)
        result = self.mpc.result
        return result.status, math.nan if solved is None else result.solve_time * 1e6, np.full(6, math.nan), \
            solved is not None

    def _control(self, stance, planned_feet, qd_ref, free, feedforward, base, base_velocity, i, attitude=None):
        """One control step towards planned sample ``i`` (None: settling on four feet), the
        trunk's orientation towards ``attitude`` (None: level)."""
        robot, ctl = self.config.robot, self.controller
        rotation = self._trunk()  # the state's one Rotation: the measurement, the wrench and the log share it
        q, v = to_pinocchio(robot, self.data.qpos, self.data.qvel, self.q_adr, self.v_adr, rotation)
        feet, J = ctl.kinematics(q)
        W = ctl.wrench(q, v, base, base_velocity, feedforward, 0.0 if i is None else self.dt, attitude, rotation)
        qd_legs = v[robot.v_index]
        idx = np.flatnonzero(stance)
        R = rotation.as_matrix()
        # the allocation frame: world axes ("level"), or trunk axes ("body": feet, wrench and
        # Jacobians turned by R^T, so J_b^T F_b = J^T F and the torques are the same)
        feet_s, J_s = feet[idx], J[idx]
        if self.options.frame != "level":
            feet_s, J_s, W = feet_s @ R, R.T @ J_s, np.concatenate([R.T @ W[:3], R.T @ W[3:]])
        self.asked_wrench = W
        W = ctl.reachable(feet_s, W)
        # a problem per stance set, its numbers updated each tick (AllocationProblem.update, the
        # hot path's way); a load ramp changes the bounds too: then a new problem each tick
        template = self.templates.get(stance.tobytes()) if self.options.load_ramp == 0.0 else None
        if template is None:
            problem = AllocationProblem(feet_s, W, jacobians=J_s, joint_rates=qd_legs[idx], free_torques=free[idx],
                                        mu=self.mu_allocation, **self._problem_bounds(i, idx))
            if self.options.load_ramp == 0.0:
                self.templates[stance.tobytes()] = problem
        else:
            problem = template.update(feet_s, W, jacobians=J_s, joint_rates=qd_legs[idx], free_torques=free[idx])
        allocation = self.allocator.allocate(problem)
        tau = np.array(free, dtype=float, copy=True)
        tau[idx] = allocation.joint_torques()  # eq. (10): free - J^T F
        if i is not None and allocation.status is Status.INADMISSIBLE:  # forces the feet cannot carry
            tau[idx] += ctl.stance_hold(q[robot.q_index], qd_legs, self.traj.q[i], qd_ref)[idx]
        self._drive(tau, stance, feet, J, qd_legs, planned_feet, qd_ref, i, R @ v[:3] - base_velocity)
        return allocation

    def _drive(self, tau, stance, feet, J, qd_legs, planned_feet, qd_ref, i, velocity_error) -> None:
        """Command the stance legs' torques ``tau`` (4, 3) [N m], the swing legs' plus the
        trunk controller's swing law at planned sample ``i`` (None: settling)."""
        swing = ~stance
        if swing.any():
            tau[swing] += self.controller.swing_torques(swing, feet[swing], J[swing], qd_legs[swing], planned_feet[swing],
                                                        qd_ref[swing], self.swing_times[i, swing], velocity_error)
        self.data.ctrl[:] = tau.ravel()
