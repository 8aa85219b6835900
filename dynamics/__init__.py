"""Robot model (one :class:`Robot` type: the paper's DH robot or any four-legged URDF, through Pinocchio), leg kinematics, gait and trajectories, Lagrange-Euler dynamics.

>>> from footforce import dynamics
>>> config = dynamics.load_config("paper")
>>> trajectory = dynamics.walk(config)
"""

from footforce.dynamics.config import LEG_NAMES, Config, Gait, WrenchSpec, available_presets, known_keys, load_config
from footforce.dynamics.dh_model import dh_robot
from footforce.dynamics.gait import Schedule, sample_times, schedule
from footforce.dynamics.leg import LegModel, PhysicalConsistencyWarning
from footforce.dynamics.motors import MotorDataWarning, Motors
from footforce.dynamics.robot import Robot
from footforce.dynamics.trajectory import Trajectory, walk
from footforce.dynamics.urdf import urdf_robot

__all__ = [
    "LEG_NAMES",
    "Config",
    "Gait",
    "LegModel",
    "MotorDataWarning",
    "Motors",
    "PhysicalConsistencyWarning",
    "Robot",
    "Schedule",
    "Trajectory",
    "WrenchSpec",
    "available_presets",
    "dh_robot",
    "known_keys",
    "load_config",
    "sample_times",
    "schedule",
    "urdf_robot",
    "walk",
]


def __getattr__(name: str):
    """``UrdfRobot``, deprecated: every robot is a :class:`Robot` (:func:`urdf_robot` builds
    one from a URDF)."""
    if name == "UrdfRobot":
        from footforce.dynamics import urdf

        return urdf.__getattr__(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
