"""footforce: optimal foot-force distribution for legged robots.

The distribution ships three top-level packages -- :mod:`dynamics` (robot model,
kinematics, gait, Lagrange-Euler dynamics), :mod:`allocation` (allocators over plain
arrays) and :mod:`benchmarks` (energy and timing harness, the ``footforce`` command) --
and this small package, which holds only what all three share: the exception tree
(:mod:`footforce.errors`). It lives here, not in :mod:`dynamics`, so that
:mod:`allocation` depends on nothing of the gait engine.
"""

from footforce.errors import (
    AllocatorNotFound,
    ConfigError,
    FootforceError,
    ModelError,
    NoSolution,
    ProblemError,
    SolverNotFound,
    UnreachableError,
)

__version__ = "0.1.0"

__all__ = [
    "AllocatorNotFound",
    "ConfigError",
    "FootforceError",
    "ModelError",
    "NoSolution",
    "ProblemError",
    "SolverNotFound",
    "UnreachableError",
    "__version__",
]
