"""A URDF robot as a MuJoCo model (MJCF), written from its Pinocchio model.

One MuJoCo body per Pinocchio joint, so the two models have the same bodies, placements,
axes and inertials by construction (links fixed to each other are already merged by
Pinocchio's URDF reader); ``tests/test_mujoco_model.py`` checks MuJoCo's mass matrix and
bias forces against Pinocchio's at random states.

Model
-----
- **Trunk**: the root link (with everything fixed to it) on a free joint, its origin the
  body origin of docs/conventions.md ("Real robots"), at ``trunk_height`` (default the
  gait's body height h).
- **Legs**: each actuated joint a MuJoCo ``hinge`` (or ``slide``) named as in the URDF, at
  its Pinocchio placement, about its axis (the motion subspace), range the URDF's joint
  limits. No armature, damping or friction loss: the URDF's ``<dynamics>`` values are not
  part of Pinocchio's rigid-body dynamics either.
- **Collision geometry**: the URDF's ``<collision>`` boxes, cylinders and spheres, on the
  body of their link, colliding with the floor only (not with each other). Mesh collision
  geometry is left out (:attr:`UrdfMjcf.dropped_meshes` counts it): the feet carry the
  contacts, and a trunk box or cylinder the URDF gives is kept.
- **Feet**: a contact sphere centred on each foot frame (site of the frame's name), of
  :func:`foot_radius`: the radius of the URDF's sphere on the foot link where there is
  one, else 5 % of the leg's reach (the distance from its first joint to the foot in the
  URDF's zero posture). The foot link's own collision geometry is replaced by it. The
  floor lies at ``z = -radius``, so foot frames on the ground are at world z = 0.
- **Motors**: one per leg joint (gear 1, ``ctrl`` = joint torque [N m]), control range
  ``±config.robot.torque_limits`` (the URDF's effort limits).
- **Physics**: as :func:`dynamics.mujoco_model.preamble` (timestep, elliptic cones,
  ``impratio``, contact time constant, gravity).

MuJoCo's free joint differs from Pinocchio's free flyer: ``qpos[3:7]`` is (w, x, y, z)
where Pinocchio has (x, y, z, w), and ``qvel[:3]`` is the trunk origin's velocity in
*world* axes where Pinocchio's ``v[:3]`` is in trunk axes (both have the angular velocity
in trunk axes). :func:`to_pinocchio` converts a MuJoCo state.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from footforce.dynamics.config import Config
from footforce.dynamics.mujoco_model import (CONTACT_TIMECONST, IMPRATIO, TIMESTEP, _check_options,
                                            _inertial, _num, _vec, import_mujoco, preamble)
from footforce.dynamics.robot import Robot, pinocchio
from footforce.errors import ConfigError

#: share of a leg's reach used as its foot radius where the URDF has no foot sphere
FOOT_RADIUS_SHARE = 0.05


@dataclass(frozen=True)
class UrdfMjcf:
    """The MJCF text of a URDF robot and what the conversion decided.

    ``xml``: the model; ``foot_radius`` [m]; ``foot_radius_source``: ``"urdf"`` (the foot
    link's sphere) or ``"reach"`` (:data:`FOOT_RADIUS_SHARE` of the leg's reach);
    ``dropped_meshes``: mesh collision elements left out; ``joint_names`` the MuJoCo
    joints of the legs, (4, 3) as ``config.robot.joint_names``.
    """

    xml: str
    foot_radius: float
    foot_radius_source: str
    dropped_meshes: int
    joint_names: np.ndarray


# ---------------------------------------------------------------------------- URDF reading
def _rpy(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _origin(element) -> tuple[np.ndarray, np.ndarray]:
    origin = element.find("origin")
    xyz = np.fromstring(origin.get("xyz", "0 0 0"), sep=" ") if origin is not None else np.zeros(3)
    rpy = np.fromstring(origin.get("rpy", "0 0 0"), sep=" ") if origin is not None else np.zeros(3)
    return xyz, _rpy(rpy)


def _collisions(robot: Robot) -> dict[str, list[tuple[str, np.ndarray, np.ndarray, ET.Element]]]:
    """Each link's collision shapes: (kind, position, rotation in the link frame, element)."""
    try:
        root = ET.parse(robot.path).getroot()
    except ET.ParseError as exc:
        raise ConfigError(f"robot.urdf = {str(robot.path)!r} is not valid XML: {exc}") from exc
    out: dict[str, list] = {}
    for link in root.iter("link"):
        for collision in link.iter("collision"):
            geometry = collision.find("geometry")
            shape = next(iter(geometry), None) if geometry is not None else None
            if shape is not None:
                out.setdefault(link.get("name"), []).append((shape.tag, *_origin(collision), shape))
    return out


def foot_radius(robot: Robot, collisions=None) -> tuple[float, str]:
    """The contact sphere radius of the feet [m] and where it came from (see the module
    docstring): the largest URDF sphere on a foot link, else :data:`FOOT_RADIUS_SHARE` of
    the mean leg reach."""
    collisions = _collisions(robot) if collisions is None else collisions
    radii = [float(shape.get("radius")) for foot in robot.feet for kind, _, _, shape in collisions.get(foot, ())
             if kind == "sphere"]
    if radii:
        return max(radii), "urdf"
    pin = pinocchio()
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    reach = [np.linalg.norm(data.oMf[f].translation - hip) for f, hip in zip(robot.foot_frames, robot.hips)]
    return FOOT_RADIUS_SHARE * float(np.mean(reach)), "reach"


# ---------------------------------------------------------------------------- MJCF
def _quat(R: np.ndarray) -> str:
    from scipy.spatial.transform import Rotation

    return _vec(Rotation.from_matrix(R).as_quat(scalar_first=True))


def _axis(pin, model, data, joint: int) -> tuple[str, np.ndarray]:
    """MuJoCo joint type and axis of a 1-DoF Pinocchio joint (its motion subspace)."""
    S = np.array(data.joints[joint].S).ravel()
    if np.linalg.norm(S[:3]) > 1e-12:
        return "slide", S[:3] / np.linalg.norm(S[:3])
    return "hinge", S[3:] / np.linalg.norm(S[3:])


def build_urdf_mjcf(
    config: Config,
    mu: float = 0.6,
    *,
    foot_radius_m: float | None = None,
    timestep: float = TIMESTEP,
    impratio: float = IMPRATIO,
    contact_timeconst: float = CONTACT_TIMECONST,
    noslip_iterations: int = 0,
    trunk_height: float | None = None,
) -> UrdfMjcf:
    """The MJCF of ``config``'s URDF robot on a floor of friction ``mu`` (module docstring).

    ``foot_radius_m`` [m] overrides :func:`foot_radius`; the physics settings and their
    defaults are those of :func:`dynamics.mujoco_model.build_mjcf`. Raises ConfigError for a bad setting."""
    robot = config.robot
    if not robot.leg is None:
        raise ConfigError(f"config {config.name!r} has no URDF robot (robot.urdf)")
    collisions = _collisions(robot)
    if foot_radius_m is None:
        radius, source = foot_radius(robot, collisions)
    else:
        radius, source = float(foot_radius_m), "option"
    _check_options(mu, radius, 1.0, timestep, impratio, contact_timeconst, None)
    pin = pinocchio()
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    height = config.gait.body_height if trunk_height is None else float(trunk_height)
    friction = f'friction="{_num(mu)} 0.005 0.0001"'
    feet = dict(zip(robot.foot_frames, robot.feet))
    foot_links = set(robot.feet)
    # geoms and sites per Pinocchio joint, in its frame
    extras: dict[int, list[str]] = {j: [] for j in range(1, model.njoints)}
    dropped = 0
    for frame in model.frames:
        if str(frame.type) != "BODY" or frame.name not in collisions or frame.name in foot_links:
            continue
        for n, (kind, pos, rot, shape) in enumerate(collisions[frame.name]):
            if kind == "mesh":
                dropped += 1
                continue
            if kind == "box":
                size = np.fromstring(shape.get("size"), sep=" ") / 2
            elif kind == "cylinder":
                size = np.array([float(shape.get("radius")), float(shape.get("length")) / 2])
            elif kind == "sphere":
                size = np.array([float(shape.get("radius"))])
            else:
                continue
            p = frame.placement.translation + frame.placement.rotation @ pos
            R = frame.placement.rotation @ rot
            extras[frame.parentJoint].append(
                f'<geom name="{frame.name}_collision{n}" type="{kind}" size="{_vec(size)}" pos="{_vec(p)}" '
                f'quat="{_quat(R)}" contype="1" conaffinity="0" {friction}/>')
    for frame_id, name in feet.items():
        frame = model.frames[frame_id]
        p = _vec(frame.placement.translation)
        extras[frame.parentJoint].append(
            f'<geom name="{name}" type="sphere" size="{_num(radius)}" pos="{p}" contype="1" conaffinity="0" '
            f'{friction} rgba="0.15 0.15 0.15 1"/>')
        extras[frame.parentJoint].append(f'<site name="{name}" pos="{p}" size="0.004"/>')

    out = preamble(config, mu, foot_radius=radius, timestep=timestep, impratio=impratio,
                   contact_timeconst=contact_timeconst, noslip_iterations=noslip_iterations, torque_limit=None)
    w = out.append
    children: dict[int, list[int]] = {}
    for j in range(2, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    def body(j: int, indent: str) -> None:
        inertia = model.inertias[j]
        if j == 1:
            w(f'{indent}<body name="{_root_link(model)}" pos="0 0 {_num(height)}">')
            w(f'{indent}  <freejoint name="{model.names[1]}"/>')
        else:
            M = model.jointPlacements[j]
            kind, axis = _axis(pin, model, data, j)
            lower, upper = model.lowerPositionLimit[model.joints[j].idx_q], model.upperPositionLimit[model.joints[j].idx_q]
            limits = f' range="{_num(lower)} {_num(upper)}"' if np.isfinite(lower) and np.isfinite(upper) and lower < upper else ""
            w(f'{indent}<body name="{model.names[j]}_body" pos="{_vec(M.translation)}" quat="{_quat(M.rotation)}">')
            w(f'{indent}  <joint name="{model.names[j]}" type="{kind}" axis="{_vec(axis)}"{limits}/>')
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
        ctrl = f' ctrllimited="true" ctrlrange="{_num(-limit)} {_num(limit)}"' if np.isfinite(limit) and limit > 0 else ""
        w(f'    <motor name="{name}" joint="{name}"{ctrl}/>')
    w("  </actuator>")
    w("</mujoco>")
    return UrdfMjcf("\n".join(out) + "\n", radius, source, dropped, robot.joint_names.copy())


def load_urdf_model(config: Config, mu: float = 0.6, **options):
    """Compile :func:`build_urdf_mjcf` into a ``mujoco.MjModel``; returns (model, UrdfMjcf)."""
    mujoco = import_mujoco()
    built = build_urdf_mjcf(config, mu, **options)
    try:
        return mujoco.MjModel.from_xml_string(built.xml), built
    except ValueError as exc:
        raise ConfigError(f"MuJoCo rejected the model built from config {config.name!r}: {exc}") from exc


def _root_link(model) -> str:
    """The name of the root link: the first body frame on the free flyer."""
    return next(f.name for f in model.frames if f.parentJoint == 1 and str(f.type) == "BODY")


def to_pinocchio(robot: Robot, qpos: np.ndarray, qvel: np.ndarray, qpos_index: np.ndarray,
                 qvel_index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's (q, v) of a MuJoCo free-joint state: quaternion (w, x, y, z) -> (x, y, z, w),
    world linear velocity -> trunk axes; leg joints taken from MuJoCo addresses
    ``qpos_index``/``qvel_index`` (4, 3) into Pinocchio's ``robot.q_index``/``v_index``."""
    from scipy.spatial.transform import Rotation

    model = robot.model
    q, v = np.zeros(model.nq), np.zeros(model.nv)
    q[:3] = qpos[:3]
    q[3:7] = np.r_[qpos[4:7], qpos[3]]
    R = Rotation.from_quat(qpos[3:7], scalar_first=True).as_matrix()
    v[:3] = R.T @ qvel[:3]
    v[3:6] = qvel[3:6]
    q[robot.q_index] = qpos[qpos_index]
    v[robot.v_index] = qvel[qvel_index]
    return q, v
