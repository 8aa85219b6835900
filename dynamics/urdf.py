"""A quadruped read from a URDF through Pinocchio: its four legs, masses, limits and motors.

``[robot] urdf`` is a robot example-robot-data ships, by name (``"go1"``, the stem of its
``.urdf`` file; ``"anymal_c_simple_description/anymal"`` where two packages share a stem),
or a path to a ``.urdf`` file. ``[robot] feet`` names the four foot frames in LF RF LH RH
order. Each leg is the three actuated joints on the path from the root link to its foot
frame, trunk to foot, with whatever axes, offsets and mirroring the URDF gives them.

The model is Pinocchio's, with a free-flyer root joint: the body frame is the URDF's root
link frame (docs/conventions.md, "Real robots"). Nothing here special-cases a robot.
"""

from __future__ import annotations

import difflib
import importlib.metadata
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from footforce._optional import require
from footforce.dynamics.motors import Motors
from footforce.errors import ConfigError, MissingDependency

#: where example-robot-data installs its robots, inside its distribution
ROBOTS_PREFIX = "cmeel.prefix/share/example-robot-data/robots"
LEG_NAMES = ("LF", "RF", "LH", "RH")
#: the quadrant (sign of x, sign of y) each leg's first joint must sit in, body frame
QUADRANTS = ((1, 1), (1, -1), (-1, 1), (-1, -1))


def pinocchio():
    """The ``pinocchio`` module, or MissingDependency naming ``pip install pin``."""
    return require("pinocchio", "a robot from a URDF", "pin")


def shipped_urdfs() -> dict[str, Path]:
    """Every URDF example-robot-data ships, by name: the file's stem where it is unique,
    and always ``<package>/<stem>`` (the package folder under ``robots/``)."""
    return {name: found[0] for name, found in _shipped_by_name().items() if len(found) == 1}


def _shipped_by_name() -> dict[str, list[Path]]:
    """Each name of :func:`shipped_urdfs` -> the files it names (more than one: a stem
    two packages share)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise MissingDependency(
            "a URDF robot by name needs the robot data of example-robot-data, which is not installed; "
            "install it with `pip install example-robot-data`"
        ) from exc
    paths = [Path(str(f)) for f in dist.files or () if str(f).startswith(ROBOTS_PREFIX) and str(f).endswith(".urdf")]
    by_name: dict[str, list[Path]] = {}
    for rel in paths:
        package = rel.relative_to(ROBOTS_PREFIX).parts[0]
        full = Path(dist.locate_file(rel))
        by_name.setdefault(rel.stem, []).append(full)
        by_name.setdefault(f"{package}/{rel.stem}", []).append(full)
    return by_name


def resolve_urdf(value: str) -> Path:
    """The file ``robot.urdf`` names: an existing path, or a shipped robot by name."""
    path = Path(value).expanduser()
    if value.endswith(".urdf") or path.is_file():
        if not path.is_file():
            raise ConfigError(f"robot.urdf = {value!r}: no such file")
        return path
    by_name = _shipped_by_name()
    if len(by_name.get(value, ())) > 1:
        names = sorted(name for name in by_name if name.endswith(f"/{value}"))
        raise ConfigError(f"robot.urdf = {value!r} is ambiguous: example-robot-data ships "
                          f"{len(by_name[value])} robots of that name; give one of {names}")
    shipped = shipped_urdfs()
    if value not in shipped:
        close = difflib.get_close_matches(value, shipped, n=5, cutoff=0.5)
        raise ConfigError(
            f"robot.urdf = {value!r} is neither a .urdf file nor a robot example-robot-data ships"
            + (f"; closest: {close}" if close else "")
        )
    return shipped[value]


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


@dataclass(frozen=True, eq=False)
class UrdfRobot:
    """The trunk and four legs of a URDF quadruped, with a Pinocchio free-flyer model.

    ``path``: the URDF file; ``feet``: the four foot frame names (LF RF LH RH);
    ``motors``: the joints' motors (:class:`~dynamics.motors.Motors`). Legs are not the same leg
    rotated: each has its own joints, axes and offsets, and body-frame Jacobians, so
    :attr:`rotations` are identities (docs/conventions.md, "Real robots").
    """

    path: Path
    feet: tuple[str, ...]
    motors: Motors = field(default_factory=Motors)

    def __post_init__(self):
        pin = pinocchio()
        try:
            model = pin.buildModelFromUrdf(str(self.path), pin.JointModelFreeFlyer())
        except (ValueError, RuntimeError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(f"robot.urdf = {str(self.path)!r}: Pinocchio cannot parse it: {first}") from exc
        object.__setattr__(self, "model", model)
        if len(self.feet) != 4:
            raise ConfigError(f"robot.feet needs four foot frames (LF RF LH RH), got {len(self.feet)}: {list(self.feet)}")
        frames = [f.name for f in model.frames]
        ids, joints = [], []
        for slot, name in zip(LEG_NAMES, self.feet):
            if not model.existFrame(name):
                close = _closest_frames(name, frames)
                raise ConfigError(f"robot.feet: frame {name!r} ({slot}) is not in {self.path.name}; "
                                  + (f"closest frames: {close}; " if close else "")
                                  + f"the frames at the end of each leg: {_leg_end_frames(model)}")
            ids.append(model.getFrameId(name))
            joints.append(self._leg_joints(name, ids[-1]))
        used = {j for leg in joints for j in leg}
        extra = [model.names[j] for j in range(2, model.njoints) if j not in used]
        if extra:
            raise ConfigError(f"robot.urdf = {self.path.name!r} has actuated joints on no leg: {extra}")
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
        """The URDF's joint names, (4, 3), legs LF RF LH RH, trunk to foot."""
        return np.array([[self.model.names[j] for j in leg] for leg in self.leg_joints])

    # ------------------------------------------------------------------ geometry and masses
    @cached_property
    def hips(self) -> np.ndarray:
        """Each leg's first joint origin in the body frame, (4, 3) [m] (fixed: nothing
        actuated sits between it and the trunk)."""
        return np.array([self.model.jointPlacements[leg[0]].translation for leg in self.leg_joints])

    @cached_property
    def sides(self) -> np.ndarray:
        """+1 for left legs, -1 for right legs, (4,)."""
        return np.array([1.0, -1.0, 1.0, -1.0])

    @cached_property
    def rotations(self) -> np.ndarray:
        """Leg->body rotations: identities, the legs' Jacobians being body-frame ones, (4, 3, 3)."""
        return np.broadcast_to(np.eye(3), (4, 3, 3)).copy()

    @property
    def total_mass(self) -> float:
        """Every link of the URDF [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias[1:]))

    @property
    def trunk_mass(self) -> float:
        """The root link and the links fixed to it [kg]."""
        return float(self.model.inertias[1].mass)

    @cached_property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint positions, (4, 3) each [rad]."""
        return self.model.lowerPositionLimit[self.q_index], self.model.upperPositionLimit[self.q_index]

    # ------------------------------------------------------------------ motors
    @cached_property
    def torque_limits(self) -> np.ndarray:
        """|τ| bounds from the URDF's effort limits, (4, 3) [N m]."""
        return np.array(self.model.effortLimit[self.v_index], dtype=float)

    @property
    def joule_weights(self) -> np.ndarray:
        """R / (k_t G)^2 per joint: copper losses per squared joint torque, (4, 3) [W/(N m)^2]."""
        return self.motors.joule_weights
