"""The robot as a MuJoCo model (MJCF), generated from a :class:`~dynamics.config.Config`.

There is no hand-kept second model: :func:`build_mjcf` writes the MJCF text from the same
DH rows, Table 2 inertials, hip positions and leg rotations that the Lagrange-Euler
dynamics use, so the two cannot drift apart (``tests/test_mujoco_model.py`` checks that
MuJoCo's inverse dynamics of a leg equals eq. (10)).

Model
-----
- **Trunk**: a free-floating box of ``robot.trunk_mass``, ``Lx x Ly x trunk_thickness``
  (the hip spacing gives its length and width, so the hips sit on its four side corners;
  the thickness is not in the config, default 0.03 m), centre of mass and geometric centre
  at the body origin (hip height), inertia of a uniform box. ``weld_trunk=True`` fixes the
  trunk to the world instead (no free joint) for verification.
- **Legs** LF, RF, LH, RH, each mounted at its hip ``Robot.hips[i]`` with the leg->body
  rotation ``Robot.rotations[i]`` (the same leg rotated, not mirrored). Leg link i is a
  MuJoCo body whose frame is DH frame {i-1} turned by θ_i about z_{i-1}: its hinge sits at
  the body origin about the body z axis, and the fixed rest of the DH row
  ``Tz(d_i) Tx(a_i) Rx(α_i)`` places the next body. MuJoCo's joint angle is therefore
  exactly the DH θ_i (no offsets).
- **Inertials**: Table 2 gives each link's COM and inertia in DH frame {i}, the inertia
  about the origin of frame {i}; MuJoCo wants it about the COM, so the parallel-axis shift
  of :attr:`LegModel.com_inertias` is used, rotated into the link body's axes. A COM
  inertia that is not physical (the paper's link 3, two principal moments ≈ -0.05e-4
  kg m^2) is replaced by :func:`dynamics.leg.nearest_physical_inertia`, with a
  :class:`~dynamics.leg.PhysicalConsistencyWarning`; :func:`sim_inertials` returns the
  tensors the model uses and the report, and ``SimInertials.leg`` a :class:`LegModel`
  with exactly those inertials (for like-for-like comparisons).
- **Actuators**: one torque motor per hinge (gear 1, ``ctrl`` = joint torque [N m]), no
  control limits unless ``torque_limit`` is given. Joint armature, damping and friction
  loss are 0, joints unlimited.
- **Feet**: a small sphere (``foot_radius``, default 5 mm, condim 3, friction ``mu``)
  centred on the foot point (the origin of DH frame {3}). The floor plane (friction
  ``mu``) lies at ``z = -foot_radius`` so that foot *centres* on the ground are at world
  z = 0 and the trunk standing at body height h is at world z = h, as in the body frame.
  Only feet (and the trunk box) collide with the floor; links are visual only.
- **Physics**: timestep ``timestep`` (default 0.5 ms), ``implicitfast`` integrator,
  elliptic friction cones (Coulomb's circle, not MuJoCo's pyramid) with ``impratio``
  (default 10, little creep of sticking feet), contact ``solref`` time constant
  ``contact_timeconst`` (default 4 ms, ~0.1 mm penetration; MuJoCo's 20 ms sinks the feet
  ~2 mm), optional no-slip iterations, gravity ``(0, 0, -wrench.gravity)``.

``mujoco`` (a core dependency) is imported only by :func:`load_model`, so building the
XML needs nothing beyond numpy.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from footforce.dynamics.config import LEG_NAMES, Config
from footforce.dynamics.leg import (
    LegModel,
    PhysicalConsistencyWarning,
    inertia_defects,
    nearest_physical_inertia,
    shift_inertia,
)
from footforce._optional import require
from footforce.errors import ConfigError

TRUNK_THICKNESS = 0.03  # [m], not in the config
FOOT_RADIUS = 0.005  # [m]
TIMESTEP = 5e-4  # [s]
CONTACT_TIMECONST = 4e-3  # [s]
IMPRATIO = 10.0  # MuJoCo's frictional-to-normal impedance ratio


def import_mujoco():
    """Import and return :mod:`mujoco`, or raise :class:`~footforce.errors.MissingDependency`
    naming it and its install command."""
    return require("mujoco", "the MuJoCo simulation")


# ---------------------------------------------------------------------------- inertials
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


def sim_inertials(leg: LegModel, floor: float = 1e-7) -> SimInertials:
    """Physical link inertials for a physics engine: a link's COM inertia unchanged where
    it is physical, else :func:`~dynamics.leg.nearest_physical_inertia` (``floor`` [kg m^2]
    the smallest principal moment)."""
    com, frame, substituted, report = [], [], [], []
    for i, (I_com, m, c) in enumerate(zip(leg.com_inertias, leg.link_masses, leg.link_coms)):
        defect = inertia_defects(I_com)
        if defect is not None:
            # keep the triangle inequality strictly (MuJoCo checks it with round-off)
            fixed = nearest_physical_inertia(I_com, floor)
            eig, vec = np.linalg.eigh(fixed)
            eig[2] = min(eig[2], (eig[0] + eig[1]) * (1.0 - 1e-9))
            fixed = vec @ np.diag(eig) @ vec.T
            change = float(np.abs(fixed - I_com).max())
            substituted.append(i)
            report.append(
                f"link {i + 1}: {defect}; the simulation uses the nearest physical tensor, principal "
                f"moments {np.linalg.eigvalsh(fixed).tolist()} [kg m^2] (largest entry change {change:.3g} kg m^2)"
            )
            I_com = fixed
        com.append(I_com)
        frame.append(shift_inertia(I_com, m, c))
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


def _xyaxes(R: np.ndarray) -> str:
    """MJCF ``xyaxes`` of a child->parent rotation: its x and y axes in parent coordinates
    (the first two columns of ``R``); MuJoCo derives the orientation from them."""
    return _vec(np.asarray(R)[:, :2].T)


def _box_inertia(mass: float, size) -> np.ndarray:
    lx, ly, lz = size
    return mass / 12.0 * np.array([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])


def _inertial(mass: float, pos, I: np.ndarray) -> str:
    six = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return f'<inertial mass="{_num(mass)}" pos="{_vec(pos)}" fullinertia="{_vec(six)}"/>'


# ---------------------------------------------------------------------------- MJCF
def _check_options(mu, foot_radius, trunk_thickness, timestep, impratio, contact_timeconst, torque_limit) -> None:
    for name, value in (("mu", mu), ("foot_radius", foot_radius), ("trunk_thickness", trunk_thickness),
                        ("timestep", timestep), ("impratio", impratio), ("contact_timeconst", contact_timeconst)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    if contact_timeconst < 2 * timestep:
        raise ConfigError(f"contact_timeconst = {contact_timeconst!r} s must be >= 2 x timestep = {2 * timestep!r} s")
    if torque_limit is not None and (not math.isfinite(torque_limit) or torque_limit <= 0):
        raise ConfigError(f"torque_limit must be None or a finite number > 0 [N m], got {torque_limit!r}")


def preamble(config: Config, mu: float, *, foot_radius: float, timestep: float, impratio: float,
             contact_timeconst: float, noslip_iterations: int, torque_limit: float | None) -> list[str]:
    """The MJCF lines every generated model starts with, up to and including the floor:
    compiler, physics options, defaults (geoms visual only unless a model says otherwise,
    torque motors of gear 1 limited to ``torque_limit`` [N m] when given), the floor at
    ``z = -foot_radius`` [m] with friction ``mu``, gravity ``(0, 0, -wrench.gravity)``.
    The caller continues inside ``<worldbody>``."""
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
    ctrl = f' ctrllimited="true" ctrlrange="{_num(-torque_limit)} {_num(torque_limit)}"' if torque_limit else ' ctrllimited="false"'
    w(f'    <motor gear="1"{ctrl}/>')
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


def build_mjcf(
    config: Config,
    mu: float = 0.6,
    *,
    weld_trunk: bool = False,
    foot_radius: float = FOOT_RADIUS,
    trunk_thickness: float = TRUNK_THICKNESS,
    timestep: float = TIMESTEP,
    impratio: float = IMPRATIO,
    contact_timeconst: float = CONTACT_TIMECONST,
    noslip_iterations: int = 0,
    torque_limit: float | None = None,
    trunk_height: float | None = None,
    warn_unphysical: bool = True,
) -> str:
    """MJCF text of the robot of ``config`` standing on a floor (see the module docstring).

    Parameters
    ----------
    config:
        The scenario; robot geometry, inertials, mounting and ``wrench.gravity`` are used.
    mu:
        Coulomb friction coefficient of feet and floor (> 0).
    weld_trunk:
        Fix the trunk to the world (no free joint), e.g. to check leg dynamics.
    foot_radius:
        Radius of the spherical feet [m]; the floor lies at ``z = -foot_radius``.
    trunk_thickness:
        Height of the trunk box [m] (length and width are the hip spacing).
    timestep:
        MuJoCo time step [s].
    impratio:
        MuJoCo's frictional-to-normal impedance ratio (elliptic cones).
    contact_timeconst:
        Time constant [s] of the foot-floor contact (MuJoCo ``solref``, critically damped);
        at least twice ``timestep``. The default 4 ms gives ~0.1 mm static penetration
        (MuJoCo's default 20 ms sinks the feet ~2 mm, a third of the step height).
    noslip_iterations:
        MuJoCo's no-slip post-solver iterations (0 = off): removes the creep of soft
        friction constraints, so that a foot inside its friction cone does not slide.
    torque_limit:
        Symmetric actuator control limit [N m]; None = unlimited.
    trunk_height:
        Initial (or, welded, fixed) height of the trunk origin [m]; default the body
        height h, i.e. standing with foot centres at world z = 0.
    warn_unphysical:
        Emit a :class:`~dynamics.leg.PhysicalConsistencyWarning` for each link inertia
        replaced (False for callers that report ``sim_inertials(leg).report`` otherwise).

    A link inertia that no rigid body can have is replaced by the nearest physical tensor
    (see :func:`sim_inertials`).
    Raises :class:`~footforce.errors.ConfigError` for a non-positive ``mu`` or size.
    """
    _check_options(mu, foot_radius, trunk_thickness, timestep, impratio, contact_timeconst, torque_limit)
    robot, gait = config.robot, config.gait
    leg = robot.leg
    inertials = sim_inertials(leg)
    if warn_unphysical:
        for line in inertials.report:
            warnings.warn(f"MuJoCo model of {config.name!r}: {line}", PhysicalConsistencyWarning, stacklevel=2)
    height = gait.body_height if trunk_height is None else float(trunk_height)
    lx, ly = (float(x) for x in robot.hip_spacing)
    trunk_size = (lx, ly, float(trunk_thickness))
    fixed = leg.link_transforms(np.zeros(3))  # ^{j-1}T_j at θ = 0: the fixed Tz(d) Tx(a) Rx(α) of each DH row

    out = preamble(config, mu, foot_radius=foot_radius, timestep=timestep, impratio=impratio,
                   contact_timeconst=contact_timeconst, noslip_iterations=noslip_iterations, torque_limit=torque_limit)
    w = out.append
    w(f'    <body name="trunk" pos="0 0 {_num(height)}">')
    if not weld_trunk:
        w('      <freejoint name="trunk"/>')
    w('      ' + _inertial(robot.trunk_mass, (0, 0, 0), np.diag(_box_inertia(robot.trunk_mass, trunk_size))))
    w(f'      <geom name="trunk" type="box" size="{_vec(np.array(trunk_size) / 2)}" contype="1" conaffinity="0" '
      f'friction="{_num(mu)} 0.005 0.0001" rgba="0.25 0.35 0.6 1"/>')
    w('      <site name="imu" pos="0 0 0" size="0.005"/>')
    for i, name in enumerate(LEG_NAMES):
        w(f'      <body name="{name}_hip" pos="{_vec(robot.hips[i])}" xyaxes="{_xyaxes(robot.rotations[i])}">')
        indent = "        "
        parent_pos, parent_rot = np.zeros(3), np.eye(3)  # pose of frame {j-1} in the parent body
        for j in range(3):
            # body frame = DH frame {j} turned by θ_{j+1}; fixed part of row j+1 -> frame {j+1}
            fixed_rot, fixed_pos = fixed[j, :3, :3], fixed[j, :3, 3]
            w(f'{indent}<body name="{name}_link{j + 1}" pos="{_vec(parent_pos)}" xyaxes="{_xyaxes(parent_rot)}">')
            w(f'{indent}  <joint name="{name}_q{j + 1}" pos="0 0 0" axis="0 0 1"/>')
            com = fixed_pos + fixed_rot @ leg.link_coms[j]
            I_body = fixed_rot @ inertials.com_inertias[j] @ fixed_rot.T
            w(f'{indent}  ' + _inertial(leg.link_masses[j], com, I_body))
            radius = 0.004 if j else 0.006
            if np.linalg.norm(fixed_pos) > 1e-9:
                w(f'{indent}  <geom name="{name}_link{j + 1}" type="capsule" fromto="0 0 0 {_vec(fixed_pos)}" size="{_num(radius)}"/>')
            if j == 2:
                w(f'{indent}  <geom name="{name}_foot" type="sphere" pos="{_vec(fixed_pos)}" size="{_num(foot_radius)}" '
                  f'contype="1" conaffinity="0" condim="3" friction="{_num(mu)} 0.005 0.0001" rgba="0.15 0.15 0.15 1"/>')
                w(f'{indent}  <site name="{name}_foot" pos="{_vec(fixed_pos)}" size="0.002"/>')
            indent += "  "
            parent_pos, parent_rot = fixed_pos, fixed_rot
        for j in reversed(range(3)):
            indent = indent[:-2]
            w(f"{indent}</body>")
        w("      </body>")
    w("    </body>")
    w("  </worldbody>")
    w("  <actuator>")
    for name in LEG_NAMES:
        for j in range(3):
            w(f'    <motor name="{name}_tau{j + 1}" joint="{name}_q{j + 1}"/>')
    w("  </actuator>")
    w("</mujoco>")
    return "\n".join(out) + "\n"


def load_model(config: Config, mu: float = 0.6, **options):
    """Compile :func:`build_mjcf` into a ``mujoco.MjModel`` (needs ``mujoco``)."""
    mujoco = import_mujoco()
    xml = build_mjcf(config, mu, **options)
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise ConfigError(f"MuJoCo rejected the model built from config {config.name!r}: {exc}") from exc


#: Names in the generated model, for users of :func:`load_model`.
JOINT_NAMES = tuple(f"{leg}_q{j + 1}" for leg in LEG_NAMES for j in range(3))
FOOT_GEOMS = tuple(f"{leg}_foot" for leg in LEG_NAMES)
FOOT_SITES = FOOT_GEOMS
