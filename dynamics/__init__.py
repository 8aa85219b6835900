"""Robot model, leg kinematics, gait and trajectories, Lagrange-Euler dynamics.

>>> import dynamics
>>> config = dynamics.load_config("paper")
>>> trajectory = dynamics.walk(config)
"""

from dynamics.config import LEG_NAMES, Config, Gait, Robot, WrenchSpec, available_presets, known_keys, load_config
from dynamics.gait import Schedule, sample_times, schedule
from dynamics.leg import LegModel, PhysicalConsistencyWarning
from dynamics.trajectory import Trajectory, walk

__all__ = [
    "LEG_NAMES",
    "Config",
    "Gait",
    "LegModel",
    "PhysicalConsistencyWarning",
    "Robot",
    "Schedule",
    "Trajectory",
    "WrenchSpec",
    "available_presets",
    "known_keys",
    "load_config",
    "sample_times",
    "schedule",
    "walk",
]
