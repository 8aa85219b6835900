"""Any robot as a MuJoCo model (MJCF), written from its Pinocchio model: one builder.

There is no hand-kept second model: :func:`build_model` writes the MJCF text from the
robot's own Pinocchio model (``config.robot.model``, free-flyer root: a URDF's, or the one
the paper's DH tables build), one MuJoCo body per Pinocchio joint, so the two models have
the same bodies, placements, axes and inertials by construction (links fixed to each other
are already merged by Pinocchio); ``tests/test_mujoco_model.py`` checks MuJoCo's mass
matrix and bias forces against Pinocchio's at random states, and a DH leg's inverse
dynamics against eq. (10).

Model
-----
- **Trunk**: the root link (with everything fixed to it) on a free joint, its origin the
  body origin of docs/conventions.md, at ``trunk_height`` (default the gait's body height
  h). ``weld_trunk=True`` fixes the trunk to the world instead (no free joint), e.g. to
  check the legs' dynamics.
- **Legs**: each actuated joint a MuJoCo ``hinge`` (or ``slide``) named as the robot's
  joint, at its Pinocchio placement, about its axis (the motion subspace), range the
  joint limits where finite. No armature, damping or friction loss (none is part of
  Pinocchio's rigid-body dynamics either).
- **Inertials**: each Pinocchio body's mass, centre of mass and inertia about it. An
  inertia no rigid body can have (the paper's link 3, two principal moments ≈ -0.05e-4
  kg m^2 about its COM) is replaced by the nearest physical tensor
  (:func:`physical_inertia`, :func:`dynamics.leg.nearest_physical_inertia`), with a line
  in :attr:`MujocoModel.report` (and a :class:`~dynamics.leg.PhysicalConsistencyWarning`
  unless ``warn_unphysical=False``); :func:`sim_inertials` gives a DH leg with exactly
  those inertials (for like-for-like comparisons with eq. 10).
- **Collision geometry**: the robot's ``collision_shapes`` (boxes, cylinders, spheres, on
  the body of their frame: a URDF's ``<collision>`` elements, the DH robot's trunk box),
  colliding with the floor only (not with each other). A URDF's mesh collision geometry is
  left out (:attr:`MujocoModel.dropped_meshes` counts it): the feet carry the contacts.
- **Feet**: a contact sphere centred on each foot frame (a site of the frame's name), of
  :func:`robot_foot_radius`: the largest sphere among the foot's collision shapes where there is
  one, else 5 % of the leg's reach (the distance from its first joint to the foot in the
  zero posture). The foot's own collision shapes are replaced by it. The floor (friction
  ``mu``) lies at ``z = -radius``, so foot frames on the ground are at world z = 0 and the
  trunk standing at body height h is at world z = h, as in the body frame.
- **Motors**: one per leg joint (gear 1, ``ctrl`` = joint torque [N m]), control range
  ``±config.robot.torque_limits`` where finite (a URDF's effort limits; the paper's robot
  has none), and within ``±torque_limit`` when that is given.
- **Physics**: timestep ``timestep`` (default 0.5 ms), ``implicitfast`` integrator,
  elliptic friction cones (Coulomb's circle, not MuJoCo's pyramid) with ``impratio``
  (default 10, little creep of sticking feet), contact ``solref`` time constant
  ``contact_timeconst`` (default 4 ms, ~0.1 mm penetration; MuJoCo's 20 ms sinks the feet
  ~2 mm), optional no-slip iterations, gravity ``(0, 0, -wrench.gravity)``.

MuJoCo's free joint differs from Pinocchio's free flyer: ``qpos[3:7]`` is (w, x, y, z)
where Pinocchio has (x, y, z, w), and ``qvel[:3]`` is the trunk origin's velocity in
*world* axes where Pinocchio's ``v[:3]`` is in trunk axes (both have the angular velocity
in trunk axes). :func:`to_pinocchio` converts a MuJoCo state.

``mujoco`` (a core dependency) is imported only by :meth:`MujocoModel.compile`, so building
the XML needs numpy and Pinocchio alone. The names of earlier releases stay:
:func:`build_mjcf` (the text), :func:`load_model` (the compiled model),
:func:`build_urdf_mjcf` / :func:`load_urdf_model` and :class:`UrdfMjcf` (the same builder).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from footforce._optional import require
from footforce.dynamics.config import LEG_NAMES, Config
from footforce.dynamics.leg import (
    LegModel,
    PhysicalConsistencyWarning,
    inertia_defects,
    nearest_physical_inertia,
    shift_inertia,
)
from footforce.dynamics.dh_model import FOOT_RADIUS, TRUNK_THICKNESS  # noqa: F401 (the paper robot's, named here before)
from footforce.dynamics.robot import pinocchio
from footforce.dynamics.urdf import dropped_meshes
from footforce.errors import ConfigError

TIMESTEP = 5e-4  # [s]
CONTACT_TIMECONST = 4e-3  # [s]
IMPRATIO = 10.0  # MuJoCo's frictional-to-normal impedance ratio
#: share of a leg's reach used as its foot radius where the robot has no foot sphere
FOOT_RADIUS_SHARE = 0.05
#: the smallest principal moment of a replaced inertia [kg m^2]
INERTIA_FLOOR = 1e-7


def import_mujoco():
    """Import and return :mod:`mujoco`, or raise :class:`~footforce.errors.MissingDependency`
    naming it and its install command."""
    return require("mujoco", "the MuJoCo simulation")


# ---------------------------------------------------------------------------- inertials
def physical_inertia(inertia_com: np.ndarray, floor: float = INERTIA_FLOOR) -> tuple[np.ndarray, str | None]:
    """A COM inertia a physics engine accepts, and why the given one was not (None if it
    is, the tensor then returned unchanged): :func:`~dynamics.leg.nearest_physical_inertia`
    (``floor`` [kg m^2] the smallest principal moment), the triangle inequality kept strictly
    (MuJoCo checks it with round-off)."""
    defect = inertia_defects(inertia_com)
    if defect is None:
        return inertia_com, None
    eig, vec = np.linalg.eigh(nearest_physical_inertia(inertia_com, floor))
    eig[2] = min(eig[2], (eig[0] + eig[1]) * (1.0 - 1e-9))
    return vec @ np.diag(eig) @ vec.T, defect


def _replacement_line(what: str, defect: str, original: np.ndarray, fixed: np.ndarray) -> str:
    change = float(np.abs(fixed - original).max())
    return (f"{what}: {defect}; the simulation uses the nearest physical tensor, principal moments "
            f"{np.linalg.eigvalsh(fixed).tolist()} [kg m^2] (largest entry change {change:.3g} kg m^2)")


def physical_model(model, floor: float = INERTIA_FLOOR):
    """A copy of the Pinocchio ``model`` whose body inertias a physics engine accepts (each
    through :func:`physical_inertia`), and one report line per inertia replaced: the robot
    MuJoCo simulates (:func:`build_model`), whose joint inertias the trunk controller's
    swing gains use."""
    pin = pinocchio()
    out = model.copy()
    report = []
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        if inertia.mass <= 0:
            continue
        fixed, defect = physical_inertia(np.array(inertia.inertia), floor)
        if defect is not None:
            report.append(_replacement_line(f"body of joint {model.names[j]}", defect, inertia.inertia, fixed))
            out.inertias[j] = pin.Inertia(inertia.mass, inertia.lever, fixed)
    return out, tuple(report)


@dataclass(frozen=True, eq=False)
class SimInertials:
    """The link inertials a simulation model uses (DH frame {i} axes, row i = link i).

    ``com_inertias`` (3, 3, 3) about each link's COM [kg m^2]; ``link_inertias`` the same
    about the origin of frame {i} (the Table 2 reading); ``substituted`` the 0-based link
    indices whose inertia was replaced by the nearest physical tensor; ``report`` one line
    per substitution (empty if none); ``leg`` a :class:`LegModel` with these inertials.
    """

    com_inertias: np.ndarray
    link_inertias: np.ndarray
    substituted: tuple[int, ...]
    report: tuple[str, ...]
    leg: LegModel


def sim_inertials(leg: LegModel, floor: float = INERTIA_FLOOR) -> SimInertials:
    """The DH leg ``leg`` with the inertials :func:`build_model` gives its links: a link's
    COM inertia unchanged where it is physical, else :func:`physical_inertia`."""
    com, frame, substituted, report = [], [], [], []
    for i, (I_com, m, c) in enumerate(zip(leg.com_inertias, leg.link_masses, leg.link_coms)):
        fixed, defect = physical_inertia(I_com, floor)
        if defect is not None:
            substituted.append(i)
            report.append(_replacement_line(f"link {i + 1}", defect, I_com, fixed))
        com.append(fixed)
        frame.append(shift_inertia(fixed, m, c))
    com_a, frame_a = np.array(com), np.array(frame)
    sim_leg = LegModel(
        leg.link_lengths, leg.link_twists, leg.link_offsets, leg.link_masses, leg.link_coms, frame_a,
        warn_unphysical=False,
    )
    for a in (com_a, frame_a):
        a.setflags(write=False)
    return SimInertials(com_a, frame_a, tuple(substituted), tuple(report), sim_leg)


# ---------------------------------------------------------------------------- helpers
def _num(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def _vec(v) -> str:
    return " ".join(_num(x) for x in np.ravel(v))


def _quat(R: np.ndarray) -> str:
    from scipy.spatial.transform import Rotation

    return _vec(Rotation.from_matrix(R).as_quat(scalar_first=True))


def _inertial(mass: float, pos, I: np.ndarray) -> str:
    six = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return f'<inertial mass="{_num(mass)}" pos="{_vec(pos)}" fullinertia="{_vec(six)}"/>'


def _check_options(mu, foot_radius, timestep, impratio, contact_timeconst, torque_limit, trunk_thickness) -> None:
    for name, value in (("mu", mu), ("foot_radius", foot_radius), ("timestep", timestep), ("impratio", impratio),
                        ("contact_timeconst", contact_timeconst), ("trunk_thickness", trunk_thickness)):
        if name == "trunk_thickness" and value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    if contact_timeconst < 2 * timestep:
        raise ConfigError(f"contact_timeconst = {contact_timeconst!r} s must be >= 2 x timestep = {2 * timestep!r} s")
    if torque_limit is not None and (not math.isfinite(torque_limit) or torque_limit <= 0):
        raise ConfigError(f"torque_limit must be None or a finite number > 0 [N m], got {torque_limit!r}")


def preamble(config: Config, mu: float, *, foot_radius: float, timestep: float, impratio: float,
             contact_timeconst: float, noslip_iterations: int) -> list[str]:
    """The MJCF lines a model starts with, up to and including the floor: compiler, physics
    options, defaults (geoms visual only unless a model says otherwise, torque motors of
    gear 1), the floor at ``z = -foot_radius`` [m] with friction ``mu``, gravity
    ``(0, 0, -wrench.gravity)``. The caller continues inside ``<worldbody>``."""
    g = config.wrench.gravity
    out: list[str] = []
    w = out.append
    w(f'<mujoco model="footforce-{config.name}">')
    w('  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>')
    w(f'  <option timestep="{_num(timestep)}" gravity="0 0 {_num(-g)}" integrator="implicitfast" '
      f'cone="elliptic" impratio="{_num(impratio)}" noslip_iterations="{int(noslip_iterations)}"/>')
    w('  <default>')
    w('    <joint type="hinge" armature="0" damping="0" frictionloss="0" limited="false"/>')
    w(f'    <geom contype="0" conaffinity="0" condim="3" group="1" rgba="0.55 0.6 0.7 1" solref="{_num(contact_timeconst)} 1"/>')
    w('    <motor gear="1" ctrllimited="false"/>')
    w('  </default>')
    w('  <visual><global offwidth="960" offheight="540"/></visual>')
    w('  <asset>')
    w('    <texture name="grid" type="2d" builtin="checker" width="256" height="256" rgb1="0.82 0.84 0.86" rgb2="0.7 0.72 0.75"/>')
    w('    <material name="grid" texture="grid" texrepeat="20 20" reflectance="0.05"/>')
    w('  </asset>')
    w('  <worldbody>')
    w('    <light name="sun" pos="0 -1 2" dir="0 0.5 -1" directional="true"/>')
    w(f'    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 {_num(-foot_radius)}" material="grid" '
      f'contype="0" conaffinity="1" friction="{_num(mu)} 0.005 0.0001" group="0"/>')
    return out


# ---------------------------------------------------------------------------- the robot's geometry
def robot_foot_radius(robot) -> tuple[float, str]:
    """The contact sphere radius of the feet [m] and where it came from (see the module
    docstring): ``"urdf"``, the largest sphere among the foot frames' collision shapes
    (``robot.collision_shapes``: a URDF's, the DH robot's 5 mm), else ``"reach"``,
    :data:`FOOT_RADIUS_SHARE` of the mean leg reach."""
    shapes = robot.collision_shapes
    radii = [float(s.size[0]) for foot in robot.feet for s in shapes.get(foot, ()) if s.kind == "sphere"]
    if radii:
        return max(radii), "urdf"
    pin = pinocchio()
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    reach = [np.linalg.norm(data.oMf[f].translation - hip) for f, hip in zip(robot.foot_frames, robot.hips)]
    return FOOT_RADIUS_SHARE * float(np.mean(reach)), "reach"


#: the name of earlier releases
foot_radius = robot_foot_radius


# ---------------------------------------------------------------------------- MJCF
@dataclass(frozen=True)
class MujocoModel:
    """The MJCF text of a robot and what the conversion decided.

    ``xml``: the model; ``foot_radius`` [m]; ``foot_radius_source``: ``"urdf"`` (the
    largest sphere among the foot's collision shapes), ``"reach"`` (:data:`FOOT_RADIUS_SHARE`
    of the leg's reach) or ``"option"`` (given); ``dropped_meshes``: mesh collision elements
    left out; ``joint_names`` the MuJoCo joints of the legs, (4, 3) as
    ``config.robot.joint_names``; ``report``: one line per inertia replaced by the nearest
    physical tensor.
    """

    xml: str
    foot_radius: float
    foot_radius_source: str
    dropped_meshes: int
    joint_names: np.ndarray
    report: tuple[str, ...] = field(default=())

    def compile(self, name: str = "the robot"):
        """The ``mujoco.MjModel`` of :attr:`xml` (needs ``mujoco``); ConfigError naming
        ``name`` if MuJoCo rejects it."""
        mujoco = import_mujoco()
        try:
            return mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as exc:
            raise ConfigError(f"MuJoCo rejected the model built from {name}: {exc}") from exc


#: the name earlier releases gave the builder's result for a URDF robot
UrdfMjcf = MujocoModel


def _axis(pin, model, data, joint: int) -> tuple[str, np.ndarray]:
    """MuJoCo joint type and axis of a 1-DoF Pinocchio joint (its motion subspace)."""
    S = np.array(data.joints[joint].S).ravel()
    if np.linalg.norm(S[:3]) > 1e-12:
        return "slide", S[:3] / np.linalg.norm(S[:3])
    return "hinge", S[3:] / np.linalg.norm(S[3:])


def _root_link(model) -> str:
    """The name of the root link: the first body frame on the free flyer."""
    return next(f.name for f in model.frames if f.parentJoint == 1 and str(f.type) == "BODY")


def build_model(
    config: Config,
    mu: float = 0.6,
    *,
    foot_radius: float | None = None,
    weld_trunk: bool = False,
    timestep: float = TIMESTEP,
    impratio: float = IMPRATIO,
    contact_timeconst: float = CONTACT_TIMECONST,
    noslip_iterations: int = 0,
    torque_limit: float | None = None,
    trunk_height: float | None = None,
    trunk_thickness: float | None = None,
    warn_unphysical: bool = True,
) -> MujocoModel:
    """The MuJoCo model of ``config``'s robot on a floor of friction ``mu`` (module docstring).

    Parameters
    ----------
    config:
        The scenario; the robot's Pinocchio model, collision shapes, feet, torque limits,
        the gait's body height and ``wrench.gravity`` are used.
    mu:
        Coulomb friction coefficient of feet and floor (> 0).
    foot_radius:
        Radius of the spherical feet [m]; None: :func:`robot_foot_radius` of the robot.
    weld_trunk:
        Fix the trunk to the world (no free joint), e.g. to check leg dynamics.
    timestep:
        MuJoCo time step [s].
    impratio:
        MuJoCo's frictional-to-normal impedance ratio (elliptic cones).
    contact_timeconst:
        Time constant [s] of the foot-floor contact (MuJoCo ``solref``, critically damped);
        at least twice ``timestep``. The default 4 ms gives ~0.1 mm static penetration.
    noslip_iterations:
        MuJoCo's no-slip post-solver iterations (0 = off).
    torque_limit:
        A symmetric actuator limit [N m] on every motor on top of the robot's own; None: the robot's.
    trunk_height:
        Initial (or, welded, fixed) height of the trunk origin [m]; default the body height h.
    trunk_thickness:
        Height [m] of the root link's collision boxes (the paper robot's trunk box); None: as the robot gives them.
    warn_unphysical:
        Emit a :class:`~dynamics.leg.PhysicalConsistencyWarning` per inertia replaced (False
        for callers that report :attr:`MujocoModel.report` otherwise).

    Raises :class:`~footforce.errors.ConfigError` for a non-positive ``mu`` or size or a bad setting.
    """
    robot = config.robot
    shapes = robot.collision_shapes
    dropped = dropped_meshes(robot.path, skip=tuple(robot.feet)) if robot.path is not None else 0
    if foot_radius is None:
        radius, source = robot_foot_radius(robot)
    else:
        radius, source = foot_radius, "option"
    _check_options(mu, radius, timestep, impratio, contact_timeconst, torque_limit, trunk_thickness)
    radius = float(radius)
    pin = pinocchio()
    model, report = physical_model(robot.model)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    height = config.gait.body_height if trunk_height is None else float(trunk_height)
    friction = f'friction="{_num(mu)} 0.005 0.0001"'
    root = _root_link(model)
    # geoms and sites per Pinocchio joint, in its frame
    extras: dict[int, list[str]] = {j: [] for j in range(1, model.njoints)}
    for frame in model.frames:
        if str(frame.type) != "BODY" or frame.name not in shapes or frame.name in robot.feet:
            continue
        for n, shape in enumerate(shapes[frame.name]):
            size = np.array(shape.size, dtype=float)
            if trunk_thickness is not None and shape.kind == "box" and frame.name == root:
                size[2] = trunk_thickness / 2
            p = frame.placement.translation + frame.placement.rotation @ shape.position
            R = frame.placement.rotation @ shape.rotation
            extras[frame.parentJoint].append(
                f'<geom name="{frame.name}_collision{n}" type="{shape.kind}" size="{_vec(size)}" pos="{_vec(p)}" '
                f'quat="{_quat(R)}" contype="1" conaffinity="0" {friction}/>')
    for frame_id, name in zip(robot.foot_frames, robot.feet):
        frame = model.frames[frame_id]
        p = _vec(frame.placement.translation)
        extras[frame.parentJoint].append(
            f'<geom name="{name}" type="sphere" size="{_num(radius)}" pos="{p}" contype="1" conaffinity="0" '
            f'{friction} rgba="0.15 0.15 0.15 1"/>')
        extras[frame.parentJoint].append(f'<site name="{name}" pos="{p}" size="0.004"/>')

    out = preamble(config, mu, foot_radius=radius, timestep=timestep, impratio=impratio,
                   contact_timeconst=contact_timeconst, noslip_iterations=noslip_iterations)
    w = out.append
    children: dict[int, list[int]] = {}
    for j in range(2, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    def body(j: int, indent: str) -> None:
        if j == 1:
            w(f'{indent}<body name="{root}" pos="0 0 {_num(height)}">')
            if not weld_trunk:
                w(f'{indent}  <freejoint name="{model.names[1]}"/>')
        else:
            M = model.jointPlacements[j]
            kind, axis = _axis(pin, model, data, j)
            lower, upper = model.lowerPositionLimit[model.joints[j].idx_q], model.upperPositionLimit[model.joints[j].idx_q]
            limits = f' range="{_num(lower)} {_num(upper)}"' if np.isfinite(lower) and np.isfinite(upper) and lower < upper else ""
            w(f'{indent}<body name="{model.names[j]}_body" pos="{_vec(M.translation)}" quat="{_quat(M.rotation)}">')
            w(f'{indent}  <joint name="{model.names[j]}" type="{kind}" axis="{_vec(axis)}"{limits}/>')
        inertia = model.inertias[j]
        if inertia.mass > 0:
            w(f"{indent}  " + _inertial(inertia.mass, inertia.lever, inertia.inertia))
        for line in extras[j]:
            w(f"{indent}  {line}")
        if j == 1:
            w(f'{indent}  <site name="imu" pos="0 0 0" size="0.005"/>')
        for child in children.get(j, ()):
            body(child, indent + "  ")
        w(f"{indent}</body>")

    body(1, "    ")
    w("  </worldbody>")
    w("  <actuator>")
    for name, limit in zip(robot.joint_names.ravel(), robot.torque_limits.ravel()):
        limit = min(float(limit), torque_limit) if torque_limit is not None else float(limit)
        ctrl = f' ctrllimited="true" ctrlrange="{_num(-limit)} {_num(limit)}"' if np.isfinite(limit) and limit > 0 else ""
        w(f'    <motor name="{name}" joint="{name}"{ctrl}/>')
    w("  </actuator>")
    w("</mujoco>")
    if warn_unphysical:
        for line in report:
            warnings.warn(f"MuJoCo model of {config.name!r}: {line}", PhysicalConsistencyWarning, stacklevel=2)
    return MujocoModel("\n".join(out) + "\n", radius, source, dropped, robot.joint_names.copy(), report)


def build_mjcf(config: Config, mu: float = 0.6, **options) -> str:
    """The MJCF text of :func:`build_model` (the name of earlier releases)."""
    return build_model(config, mu, **options).xml


def load_model(config: Config, mu: float = 0.6, **options):
    """Compile :func:`build_model` into a ``mujoco.MjModel`` (needs ``mujoco``)."""
    return build_model(config, mu, **options).compile(f"config {config.name!r}")


def build_urdf_mjcf(config: Config, mu: float = 0.6, *, foot_radius_m: float | None = None, **options) -> MujocoModel:
    """:func:`build_model` as earlier releases named it for a URDF robot (``foot_radius_m``: its ``foot_radius``)."""
    return build_model(config, mu, foot_radius=foot_radius_m, **options)


def load_urdf_model(config: Config, mu: float = 0.6, **options):
    """(``mujoco.MjModel``, :class:`MujocoModel`) of :func:`build_urdf_mjcf`."""
    built = build_urdf_mjcf(config, mu, **options)
    return built.compile(f"config {config.name!r}"), built


def to_pinocchio(robot, qpos: np.ndarray, qvel: np.ndarray, qpos_index: np.ndarray,
                 qvel_index: np.ndarray, rotation=None) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's (q, v) of a MuJoCo free-joint state: quaternion (w, x, y, z) -> (x, y, z, w),
    world linear velocity -> trunk axes; leg joints taken from MuJoCo addresses
    ``qpos_index``/``qvel_index`` (4, 3) into Pinocchio's ``robot.q_index``/``v_index``;
    ``rotation``: the trunk's scipy Rotation of that quaternion where the caller has it."""
    from scipy.spatial.transform import Rotation

    model = robot.model
    q, v = np.zeros(model.nq), np.zeros(model.nv)
    q[:3] = qpos[:3]
    q[3:7] = np.r_[qpos[4:7], qpos[3]]
    R = (rotation if rotation is not None else Rotation.from_quat(qpos[3:7], scalar_first=True)).as_matrix()
    v[:3] = R.T @ qvel[:3]
    v[3:6] = qvel[3:6]
    q[robot.q_index] = qpos[qpos_index]
    v[robot.v_index] = qvel[qvel_index]
    return q, v


#: Names in the paper robot's model (its Pinocchio joints and foot frames), for users of :func:`load_model`.
JOINT_NAMES = tuple(f"{leg}_q{j + 1}" for leg in LEG_NAMES for j in range(3))
FOOT_GEOMS = tuple(f"{leg}_foot" for leg in LEG_NAMES)
FOOT_SITES = FOOT_GEOMS
