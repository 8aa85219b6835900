"""The paper's DH robot as a Pinocchio model: the DH builder of :class:`~dynamics.robot.Robot`.

Built in memory from the tables, nothing written to disk (docs/conventions.md, "One robot
type"):

- **Trunk**: the free flyer's body, ``trunk_mass`` at the body origin with the inertia of a
  uniform box ``Lx x Ly x`` :data:`TRUNK_THICKNESS` (the paper gives none; a level trunk's
  dynamics do not depend on it). Its box is the trunk's collision shape.
- **Legs** LF, RF, LH, RH: joint 1 at the hip ``(±Lx/2, ±Ly/2, 0)`` with the leg->body
  rotation Rz(±90°) (the leg frame {0}: z0 up, x0 sideways outward), each joint revolute
  about z of DH frame {i-1}, the next joint placed at the fixed part of the DH row,
  ``Tz(d_i) Tx(a_i) Rx(α_i)``, so that Pinocchio's joint angle is the DH θ_i exactly.
- **Inertials**: link i's mass, centre of mass and inertia (Table 2, in DH frame {i})
  appended to joint i at ``Tz(d_i) Tx(a_i) Rx(α_i)``, the tensor about the centre of mass
  (:attr:`LegModel.com_inertias`) set as given, physical or not (the paper's link 3 is
  not: a physics engine gets the nearest physical tensor, see the MuJoCo builder).
- **Feet**: frame ``<LEG>_foot`` at the origin of DH frame {3}, with a contact sphere of
  :data:`FOOT_RADIUS`.
- **Joints** ``<LEG>_q1`` .. ``<LEG>_q3``, unlimited, no effort limit (the paper gives none).

The leg's inverse kinematics stays the closed form of the paper's RRR leg
(:meth:`LegModel.inverse_kinematics`, knee branch ``knee``) where the twists are the paper's
(90°, 0, 0); another DH leg takes damped Newton like a URDF leg, started with its knee bent
towards ``knee``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footforce.dynamics.leg import LegModel
from footforce.dynamics.motors import Motors
from footforce.dynamics.robot import LEG_NAMES, Robot, Shape, pinocchio
from footforce.errors import ConfigError

TRUNK_THICKNESS = 0.03  # [m], not in the config
FOOT_RADIUS = 0.005  # [m]


def leg_rotations(sides) -> np.ndarray:
    """Leg->body rotations Rz(+90°) for left legs (side +1), Rz(-90°) for right ones, (4, 3, 3)."""
    out = np.zeros((len(sides), 3, 3))
    for i, side in enumerate(sides):
        out[i] = [[0.0, -side, 0.0], [side, 0.0, 0.0], [0.0, 0.0, 1.0]]
    return out


def _dh_placement(pin, a: float, alpha: float, d: float):
    """``Tz(d) Tx(a) Rx(α)``: DH frame {i} in the (rotated) frame of joint i."""
    c, s = np.cos(alpha), np.sin(alpha)
    return pin.SE3(np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]), np.array([a, 0.0, d]))


def _inertia(pin, mass: float, com, inertia_com):
    """``pin.Inertia(m, c, I_com)``; the tensor is set after construction because
    Pinocchio's constructor refuses a non-physical one (the paper's link 3) and its
    algorithms take any."""
    inertia = pin.Inertia(float(mass), np.array(com, float), np.eye(3))
    inertia.inertia = np.array(inertia_com, float)
    return inertia


def _box_inertia(mass: float, size) -> np.ndarray:
    lx, ly, lz = size
    return mass / 12.0 * np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])


@dataclass(frozen=True, eq=False)
class ClosedFormIK:
    """The paper leg's closed-form inverse kinematics for body-frame foot targets: leg ``i``'s
    joint angles (n, 3) [rad] for targets (n, 3) [m] (a picklable callable, so a config
    crosses to worker processes)."""

    leg: LegModel
    hips: np.ndarray  # (4, 3) [m]
    rotations: np.ndarray  # (4, 3, 3) leg -> body
    knee: str

    def __call__(self, i: int, targets: np.ndarray) -> np.ndarray:
        p_leg = (np.asarray(targets, float) - self.hips[i]) @ self.rotations[i]  # R_i^T (p - hip)
        return self.leg.inverse_kinematics(p_leg, self.knee)


def has_closed_form(leg: LegModel) -> bool:
    """Whether the leg is the paper's kind, whose inverse kinematics has a closed form:
    link twists (90°, 0, 0) (:func:`~dynamics.kinematics.inverse_kinematics`)."""
    return bool(np.allclose(leg.link_twists, [np.pi / 2, 0.0, 0.0], atol=1e-12))


def dh_robot(leg: LegModel, trunk_mass: float, hip_spacing, mounting: str = "lateral", knee: str = "up",
             motors: Motors | None = None) -> Robot:
    """The :class:`~dynamics.robot.Robot` of four identical DH legs ``leg`` on a trunk of
    ``trunk_mass`` [kg] with hips at ``(±Lx/2, ±Ly/2, 0)`` (``hip_spacing`` = (Lx, Ly) [m]),
    mounted ``mounting`` ("lateral"), knee branch ``knee`` (module docstring)."""
    if mounting != "lateral":
        raise ConfigError(f"robot.mounting = {mounting!r} is not one of ['lateral']")
    pin = pinocchio()
    lx, ly = (float(x) for x in hip_spacing)
    sides = np.array([1.0, -1.0, 1.0, -1.0])
    hips = np.array([[lx / 2, ly / 2, 0.0], [lx / 2, -ly / 2, 0.0], [-lx / 2, ly / 2, 0.0], [-lx / 2, -ly / 2, 0.0]])
    rotations = leg_rotations(sides)
    model = pin.Model()
    model.name = "dh-robot"
    trunk_size = (lx, ly, TRUNK_THICKNESS)
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
    model.appendBodyToJoint(root, _inertia(pin, trunk_mass, np.zeros(3), _box_inertia(trunk_mass, trunk_size)),
                            pin.SE3.Identity())
    trunk_frame = model.addBodyFrame("trunk", root, pin.SE3.Identity(), 0)
    inf = np.full(1, np.inf)
    shapes: dict[str, tuple[Shape, ...]] = {"trunk": (Shape("box", np.zeros(3), np.eye(3), np.array(trunk_size) / 2),)}
    for name, hip, R in zip(LEG_NAMES, hips, rotations):
        parent, placement, frame = root, pin.SE3(R, hip), trunk_frame
        for i in range(3):
            joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"{name}_q{i + 1}", inf, inf, -inf, inf)
            X = _dh_placement(pin, leg.link_lengths[i], leg.link_twists[i], leg.link_offsets[i])
            model.appendBodyToJoint(joint, _inertia(pin, leg.link_masses[i], leg.link_coms[i], leg.com_inertias[i]), X)
            frame = model.addBodyFrame(f"{name}_link{i + 1}", joint, pin.SE3.Identity(), frame)
            parent, placement = joint, X
        model.addFrame(pin.Frame(f"{name}_foot", parent, frame, placement, pin.FrameType.OP_FRAME))
        shapes[f"{name}_foot"] = (Shape("sphere", np.zeros(3), np.eye(3), np.array([FOOT_RADIUS])),)

    return Robot(model, tuple(f"{n}_foot" for n in LEG_NAMES), motors or Motors(), rotations=rotations,
                 collision_shapes=shapes, leg=leg, knee=knee, mounting=mounting,
                 closed_form_ik=ClosedFormIK(leg, hips, rotations, knee) if has_closed_form(leg) else None)
