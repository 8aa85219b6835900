"""A robot read from a URDF through Pinocchio: the URDF builder of :class:`~dynamics.robot.Robot`.

``[robot] urdf`` is a robot example-robot-data ships, by name (``"go1"``, the stem of its
``.urdf`` file; ``"anymal_c_simple_description/anymal"`` where two packages share a stem),
or a path to a ``.urdf`` file. ``[robot] feet`` names the four foot frames in LF RF LH RH
order. Each leg is the three actuated joints on the path from the root link to its foot
frame, trunk to foot, with whatever axes, offsets and mirroring the URDF gives them.

The model is Pinocchio's, with a free-flyer root joint: the body frame is the URDF's root
link frame (docs/conventions.md, "Real robots"). Joints on no leg (an arm on the trunk, as
example-robot-data's ``b1-z1``) are locked at their neutral posture, clipped into their
limits (Pinocchio's ``buildReducedModel``): their links ride on the trunk, their masses
with it, and a :class:`LockedJointsWarning` names them. The URDF's ``<collision>`` boxes, cylinders
and spheres become the robot's :attr:`~dynamics.robot.Robot.collision_shapes` (meshes are
left out and counted). Nothing here special-cases a robot.
"""

from __future__ import annotations

import difflib
import importlib.metadata
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from footforce.dynamics.centroidal import rotation
from footforce.dynamics.motors import Motors
from footforce.dynamics.robot import LEG_NAMES, Robot, Shape, pinocchio
from footforce.errors import ConfigError, MissingDependency

#: where example-robot-data installs its robots, inside its distribution
ROBOTS_PREFIX = "cmeel.prefix/share/example-robot-data/robots"

__all__ = ["LEG_NAMES", "ROBOTS_PREFIX", "LockedJointsWarning", "dropped_meshes", "pinocchio", "resolve_urdf",
           "shipped_urdfs", "urdf_robot"]


class LockedJointsWarning(UserWarning):
    """A URDF's joints on no leg were locked: their links ride on the trunk (:func:`urdf_robot`)."""

def _shipped_by_name() -> dict[str, list[Path]]:
    """Every URDF example-robot-data ships, under each name it goes by: its file's stem and
    ``<package>/<stem>`` (the package folder under ``robots/``); a stem two packages share
    lists both files."""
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


def _full_names(by_name: dict[str, list[Path]], files: list[Path]) -> list[str]:
    """The ``<package>/<stem>`` names of ``files``."""
    return sorted(name for name, found in by_name.items() if "/" in name and found[0] in files)


def shipped_urdfs() -> dict[str, Path]:
    """Every URDF example-robot-data ships, by name: the file's stem where it is unique,
    and always ``<package>/<stem>`` (the package folder under ``robots/``)."""
    return {name: found[0] for name, found in _shipped_by_name().items() if len(found) == 1}


def resolve_urdf(value: str) -> Path:
    """The file ``robot.urdf`` names: an existing path, or a shipped robot by name."""
    path = Path(value).expanduser()
    if value.endswith(".urdf") or path.is_file():
        if not path.is_file():
            raise ConfigError(f"robot.urdf = {value!r}: no such file")
        return path
    by_name = _shipped_by_name()
    found = by_name.get(value, [])
    if len(found) == 1:
        return found[0]
    if found:
        names = _full_names(by_name, found)
        raise ConfigError(f"robot.urdf = {value!r} is ambiguous: example-robot-data ships {len(found)} robots of that "
                          f"name; give one of {names}")
    close = []  # a close name two robots share stands for both of their full names
    for name in difflib.get_close_matches(value, by_name, n=5, cutoff=0.5):
        close += [name] if len(by_name[name]) == 1 else _full_names(by_name, by_name[name])
    raise ConfigError(
        f"robot.urdf = {value!r} is neither a .urdf file nor a robot example-robot-data ships"
        + (f"; closest: {close}" if close else "")
    )


def _origin(element) -> tuple[np.ndarray, np.ndarray]:
    origin = element.find("origin")
    xyz = np.fromstring(origin.get("xyz", "0 0 0"), sep=" ") if origin is not None else np.zeros(3)
    rpy = np.fromstring(origin.get("rpy", "0 0 0"), sep=" ") if origin is not None else np.zeros(3)
    return xyz, rotation(rpy)


def _shape_size(kind: str, shape: ET.Element) -> np.ndarray | None:
    """MuJoCo's size of a URDF geometry element (None: not a box, cylinder or sphere)."""
    if kind == "box":
        return np.fromstring(shape.get("size"), sep=" ") / 2
    if kind == "cylinder":
        return np.array([float(shape.get("radius")), float(shape.get("length")) / 2])
    if kind == "sphere":
        return np.array([float(shape.get("radius"))])
    return None


def _urdf_collisions(path: Path) -> tuple[dict[str, list[tuple[str, ET.Element, np.ndarray, np.ndarray]]], ET.Element]:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ConfigError(f"robot.urdf = {str(path)!r} is not valid XML: {exc}") from exc
    out: dict[str, list] = {}
    for link in root.iter("link"):
        for collision in link.iter("collision"):
            geometry = collision.find("geometry")
            shape = next(iter(geometry), None) if geometry is not None else None
            if shape is not None:
                out.setdefault(link.get("name"), []).append((shape.tag, shape, *_origin(collision)))
    return out, root


def collision_shapes(path: Path) -> dict[str, tuple[Shape, ...]]:
    """Each link's collision boxes, cylinders and spheres (:class:`~dynamics.robot.Shape`,
    in the link frame) from the URDF at ``path``; meshes are left out (:func:`dropped_meshes`)."""
    shapes = {}
    for link, found in _urdf_collisions(path)[0].items():
        kept = tuple(Shape(kind, pos, rot, size) for kind, element, pos, rot in found
                     if (size := _shape_size(kind, element)) is not None)
        if kept:
            shapes[link] = kept
    return shapes


def dropped_meshes(path: Path, skip: tuple[str, ...] = ()) -> int:
    """How many mesh collision elements the URDF at ``path`` has on links not in ``skip``."""
    return sum(kind == "mesh" for link, found in _urdf_collisions(path)[0].items() if link not in skip
               for kind, *_ in found)


def urdf_robot(path: str | Path, feet, motors: Motors | None = None) -> Robot:
    """The :class:`~dynamics.robot.Robot` of the URDF at ``path`` (a file; see
    :func:`resolve_urdf` for names) with foot frames ``feet`` (LF RF LH RH) and ``motors``
    (default :class:`~dynamics.motors.Motors`). Raises ConfigError naming what is wrong."""
    path = Path(path)
    pin = pinocchio()
    try:
        model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    except (ValueError, RuntimeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"robot.urdf = {str(path)!r}: Pinocchio cannot parse it: {first}") from exc
    model, locked = _lock_joints_off_the_legs(model, tuple(feet))
    if locked:
        warnings.warn(f"{path.name}: joints on no leg locked at their neutral posture (their links ride on the trunk): "
                      f"{locked}", LockedJointsWarning, stacklevel=2)
    return Robot(model, tuple(feet), motors or Motors(), collision_shapes=collision_shapes(path), path=path)


def _lock_joints_off_the_legs(model, feet: tuple[str, ...]):
    """``model`` with every joint that is on no foot's chain to the root locked at its
    neutral posture clipped into its limits, and the locked joints' names (none: the model
    itself). A foot frame the model lacks is left to :class:`~dynamics.robot.Robot` to name."""
    on_legs = set()
    for name in feet:
        if not model.existFrame(name):
            return model, []
        joint = model.frames[model.getFrameId(name)].parentJoint
        while joint > 1:  # 0 the universe, 1 the free flyer
            on_legs.add(joint)
            joint = model.parents[joint]
    off = [joint for joint in range(2, model.njoints) if joint not in on_legs]
    if not off:
        return model, []
    pin = pinocchio()
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    posture = np.clip(pin.neutral(model), np.where(np.isfinite(low), low, -np.inf), np.where(np.isfinite(high), high, np.inf))
    return pin.buildReducedModel(model, off, posture), [model.names[joint] for joint in off]


def __getattr__(name: str):
    """``UrdfRobot``, deprecated: every robot is a :class:`~dynamics.robot.Robot` now;
    ``UrdfRobot(path, feet, motors)`` builds one from a URDF (:func:`urdf_robot`)."""
    if name == "UrdfRobot":
        warnings.warn("footforce.dynamics.urdf.UrdfRobot is deprecated: every robot is a footforce.dynamics.Robot; "
                      "build one from a URDF with footforce.dynamics.urdf.urdf_robot(path, feet, motors)",
                      DeprecationWarning, stacklevel=2)
        return urdf_robot
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
