"""Control: what drives a robot with the allocators -- the trunk controller, the convex MPC,
problem builders from MuJoCo and Pinocchio models, the MuJoCo closed loop.

Layer: uses :mod:`footforce.allocation` and :mod:`footforce.dynamics`; used by
:mod:`footforce.benchmarks`; imports nothing upward.
"""

from footforce.control.builders import (
    MujocoProblemBuilder,
    PinocchioProblemBuilder,
    problem_from_mujoco,
    problem_from_pinocchio,
)
from footforce.control.mpc import ConvexMPC, HorizonProblem, MPCResult
from footforce.control.mpc_reference import plan_horizon

#: the closed loop's names, imported on first use (they load MuJoCo and Pinocchio's models)
_LAZY = {
    "TrunkController": "footforce.control.trunk_controller",
    "TrunkGains": "footforce.control.trunk_controller",
    "MPCController": "footforce.control.mpc_controller",
    "MPCSettings": "footforce.control.mpc_controller",
    "simulate": "footforce.control.simulation",
    "SimOptions": "footforce.control.simulation",
    "SimulationResult": "footforce.control.simulation",
    "build_model": "footforce.control.mujoco_model",
}

__all__ = ["ConvexMPC", "HorizonProblem", "MPCController", "MPCResult", "MPCSettings", "MujocoProblemBuilder",
           "PinocchioProblemBuilder", "SimOptions", "SimulationResult", "TrunkController", "TrunkGains", "build_model",
           "plan_horizon", "problem_from_mujoco", "problem_from_pinocchio", "simulate"]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
