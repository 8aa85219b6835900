"""The robot: one type for every quadruped, a Pinocchio free-flyer model and its four legs.

A :class:`Robot` is built one of two ways, and nothing after that knows which:

- from the paper's DH tables (:func:`footforce.dynamics.dh_model.dh_robot`): joint
  placements ``Tz(d) Tx(a) Rx(α)`` and link inertials straight from the DH rows, each leg
  mounted at its hip with the leg->body rotation Rz(±90°); its leg keeps the closed-form
  inverse kinematics of the paper's RRR leg (:attr:`Robot.closed_form_ik`);
- from a URDF read by Pinocchio (:func:`footforce.dynamics.urdf.urdf_robot`).

Every algorithm -- kinematics, Jacobians, inverse kinematics (damped Newton where a leg has
no closed form), floating-base inverse dynamics -- is written once against the Pinocchio
model (:class:`~footforce.dynamics.floating_base.Evaluator`). The paper's Lagrange-Euler
dynamics (eq. 10, :mod:`footforce.dynamics.lagrange_euler`) stay as the paper's method on
:attr:`Robot.leg`, tested equal to this path (docs/conventions.md, "One robot type").

Each leg is the three actuated joints on the path from the root link to its foot frame,
trunk to foot. The body frame is the root link's frame; feet are the foot frames' origins
in it. :attr:`Robot.rotations` are the leg frames of the Jacobians in a
:class:`~footforce.dynamics.trajectory.Trajectory`: the paper's leg frames {0} for the DH
robot, the body frame (identities) for a URDF robot.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from footforce._optional import require
from footforce.dynamics.leg import LegModel
from footforce.dynamics.motors import Motors
from footforce.errors import ConfigError

LEG_NAMES = ("LF", "RF", "LH", "RH")
#: the quadrant (sign of x, sign of y) each leg's first joint must sit in, body frame
QUADRANTS = ((1, 1), (1, -1), (-1, 1), (-1, -1))


def pinocchio():
    """The ``pinocchio`` module, or MissingDependency naming ``pip install pin``."""
    return require("pinocchio", "the robot model", "pin")


@dataclass(frozen=True)
class Shape:
    """A collision shape on a body frame: ``kind`` "box" | "cylinder" | "sphere", its
    ``position`` (3,) [m] and ``rotation`` (3, 3) in the frame, and ``size`` as MuJoCo
    takes it (box half-sizes, cylinder radius and half-length, sphere radius) [m]."""

    kind: str
    position: np.ndarray
    rotation: np.ndarray
    size: np.ndarray


@dataclass(frozen=True, eq=False)
class Robot:
    """The trunk and four legs of a quadruped, with a Pinocchio free-flyer model.

    ``model``: the Pinocchio model (joint 1 the free flyer); ``feet``: the four foot frame
    names (LF RF LH RH); ``motors``: the joints' motors (:class:`~dynamics.motors.Motors`);
    ``rotations``: leg->body rotations (4, 3, 3), the frames leg Jacobians are given in;
    ``collision_shapes``: the shapes a physics engine collides, per body frame name, and
    the feet's contact spheres where the model has them (:class:`Shape`);
    ``path``: the URDF file it was read from (None: built from DH tables);
    ``leg``: the paper's :class:`~dynamics.leg.LegModel` of a DH robot (None otherwise);
    ``knee``: the DH leg's knee branch ("up" | "down"; None for a URDF robot, whose start
    posture picks it, :meth:`~dynamics.floating_base.Evaluator.ik_start`);
    ``mounting``: "lateral" for the DH robot, None otherwise;
    ``closed_form_ik``: ``f(leg, targets)`` -> joint angles (n, 3) [rad] for body-frame
    foot targets (n, 3) [m], where the leg has a closed form (the paper's leg); None: damped
    Newton.
    """

    model: Any
    feet: tuple[str, ...]
    motors: Motors = field(default_factory=Motors)
    rotations: np.ndarray = field(default_factory=lambda: np.broadcast_to(np.eye(3), (4, 3, 3)).copy())
    collision_shapes: Mapping[str, tuple[Shape, ...]] = field(default_factory=dict)
    path: Path | None = None
    leg: LegModel | None = None
    knee: str | None = None
    mounting: str | None = None
    closed_form_ik: Callable[[int, np.ndarray], np.ndarray] | None = field(default=None, repr=False)

    def __post_init__(self):
        model = self.model
        source = self.path.name if self.path is not None else "the robot"
        if len(self.feet) != 4:
            raise ConfigError(f"robot.feet needs four foot frames (LF RF LH RH), got {len(self.feet)}: {list(self.feet)}")
        ids, joints = [], []
        for slot, name in zip(LEG_NAMES, self.feet):
            if not model.existFrame(name):
                close = _closest_frames(name, [f.name for f in model.frames])
                raise ConfigError(f"robot.feet: frame {name!r} ({slot}) is not in {source}; "
                                  + (f"closest frames: {close}; " if close else "")
                                  + f"the frames at the end of each leg: {_leg_end_frames(model)}")
            ids.append(model.getFrameId(name))
            joints.append(self._leg_joints(name, ids[-1]))
        used = {j for leg in joints for j in leg}
        extra = [model.names[j] for j in range(2, model.njoints) if j not in used]
        if extra:
            raise ConfigError(f"{source} has actuated joints on no leg: {extra}")
        object.__setattr__(self, "foot_frames", tuple(ids))
        object.__setattr__(self, "leg_joints", tuple(tuple(int(j) for j in leg) for leg in joints))
        self._check_quadrants()

    def _leg_joints(self, foot: str, frame_id: int) -> list[int]:
        model = self.model
        chain, j = [], model.frames[frame_id].parentJoint
        while j > 1:  # 0 the universe, 1 the free flyer
            chain.append(j)
            j = model.parents[j]
        chain.reverse()
        names = [model.names[j] for j in chain]
        if len(chain) != 3:
            raise ConfigError(f"robot.feet: the leg of {foot!r} has {len(chain)} actuated joints {names}, not 3")
        for j in chain:
            if model.joints[j].nq != 1 or model.joints[j].nv != 1:
                raise ConfigError(f"robot.feet: joint {model.names[j]!r} on the leg of {foot!r} is not a 1-DoF revolute "
                                  f"or prismatic joint ({model.joints[j].shortname()})")
        return chain

    def _check_quadrants(self) -> None:
        for slot, name, hip, (sx, sy) in zip(LEG_NAMES, self.feet, self.hips, QUADRANTS):
            if np.sign(hip[0]) != sx or np.sign(hip[1]) != sy:
                raise ConfigError(
                    f"robot.feet: {name!r} is given as {slot} but its leg starts at {np.round(hip, 4).tolist()} m in the "
                    f"body frame; feet go in LF RF LH RH order (x forward, y left)"
                )

    # ------------------------------------------------------------------ indices and names
    @cached_property
    def q_index(self) -> np.ndarray:
        """Index of each leg joint in Pinocchio's configuration vector, (4, 3)."""
        return np.array([[self.model.joints[j].idx_q for j in leg] for leg in self.leg_joints])

    @cached_property
    def v_index(self) -> np.ndarray:
        """Index of each leg joint in Pinocchio's velocity vector, (4, 3)."""
        return np.array([[self.model.joints[j].idx_v for j in leg] for leg in self.leg_joints])

    @cached_property
    def joint_names(self) -> np.ndarray:
        """The joints' names, (4, 3), legs LF RF LH RH, trunk to foot (``LF_q1`` .. for the
        DH robot, the URDF's names otherwise)."""
        return np.array([[self.model.names[j] for j in leg] for leg in self.leg_joints])

    # ------------------------------------------------------------------ geometry and masses
    @cached_property
    def hips(self) -> np.ndarray:
        """Each leg's first joint origin in the body frame, (4, 3) [m] (fixed: nothing
        actuated sits between it and the trunk)."""
        return np.array([self.model.jointPlacements[leg[0]].translation for leg in self.leg_joints])

    @cached_property
    def hip_spacing(self) -> np.ndarray:
        """(Lx, Ly) [m]: the mean front-hind and left-right distances of the hips."""
        h = self.hips
        return np.array([0.5 * (h[0, 0] - h[2, 0] + h[1, 0] - h[3, 0]), 0.5 * (h[0, 1] - h[1, 1] + h[2, 1] - h[3, 1])])

    @cached_property
    def sides(self) -> np.ndarray:
        """+1 for left legs, -1 for right legs, (4,)."""
        return np.array([1.0, -1.0, 1.0, -1.0])

    @property
    def total_mass(self) -> float:
        """Every link [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias[1:]))

    @property
    def trunk_mass(self) -> float:
        """The root link and the links fixed to it [kg]."""
        return float(self.model.inertias[1].mass)

    @cached_property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint positions, (4, 3) each [rad] (±inf where none)."""
        return self.model.lowerPositionLimit[self.q_index], self.model.upperPositionLimit[self.q_index]

    @cached_property
    def torque_limits(self) -> np.ndarray:
        """|τ| bounds per joint, (4, 3) [N m]: the URDF's effort limits (inf where none;
        the paper gives none)."""
        return np.array(self.model.effortLimit[self.v_index], dtype=float)

    @property
    def joule_weights(self) -> np.ndarray:
        """R / (k_t G)^2 per joint: copper losses per squared joint torque, (4, 3) [W/(N m)^2]."""
        return self.motors.joule_weights


def _tokens(name: str) -> set[str]:
    """The lower-case words of a frame name: split at non-alphanumerics and at lower-to-upper
    case changes ("LF_FOOT", "lfFoot" -> {"lf", "foot"})."""
    spaced = "".join(f" {c}" if c.isupper() and i and name[i - 1].islower() else c for i, c in enumerate(name))
    return {word for word in "".join(c if c.isalnum() else " " for c in spaced).lower().split()}


def _closest_frames(name: str, frames: list[str], n: int = 8) -> list[str]:
    """Up to ``n`` frames like ``name``: close spellings ignoring case, then the frames sharing
    the most of its words (:func:`_tokens`), the closer spelt first."""
    lower = {frame.lower(): frame for frame in frames}
    close = [lower[c] for c in difflib.get_close_matches(name.lower(), lower, n=n, cutoff=0.6)]
    words = _tokens(name)

    def rank(frame):
        return (-len(words & _tokens(frame)), -difflib.SequenceMatcher(None, name.lower(), frame.lower()).ratio())

    sharing = sorted((frame for frame in frames if words & _tokens(frame)), key=rank)
    return list(dict.fromkeys(close + sharing))[:n]


def _leg_end_frames(model) -> list[str]:
    """The last frame on each joint without child joints (a leg chain's end: its foot, on the
    robots example-robot-data ships), in model order."""
    leaves = set(range(2, model.njoints)) - {int(p) for p in model.parents[2:]}
    last = {int(frame.parentJoint): frame.name for frame in model.frames if frame.parentJoint in leaves}
    return [last[j] for j in sorted(last)]
