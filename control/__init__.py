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

__all__ = ["ConvexMPC", "HorizonProblem", "MPCResult", "MujocoProblemBuilder", "PinocchioProblemBuilder",
           "plan_horizon", "problem_from_mujoco", "problem_from_pinocchio"]
