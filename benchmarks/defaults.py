"""What the harness uses unless told otherwise, stated once for its functions and for the
``footforce`` command's ``--help``; the bounds every allocation problem of a run gets
(:mod:`footforce.problem_defaults`).

Standard library only: building the command's parser imports this module, and must not
import numpy (``footforce --help`` stays fast).
"""

from __future__ import annotations

# MU and the bounds live in footforce.problem_defaults (the closed loop uses them too); here for
# the harness's imports
from footforce.problem_defaults import BOUND_COLUMNS, MU, ROBOT_TORQUE_LIMITS, Bounds

__all__ = ["BOUND_COLUMNS", "CLOSED_LOOP_ALLOCATORS", "ENERGY_ALLOCATORS", "MU", "ROBOT_TORQUE_LIMITS", "SCENARIOS",
           "TIMING_SCENARIOS", "Bounds"]

#: the allocators of ``bench energy`` (every registered one)
ENERGY_ALLOCATORS = ("min-force", "min-torque", "min-power", "min-joule", "min-abs-power", "qp-force", "qp-torque", "qp-power",
                     "qp-joule")
#: the allocators of ``bench closed-loop``
CLOSED_LOOP_ALLOCATORS = ("min-force", "qp-force")
#: the problem sets of ``bench timing`` (see :func:`footforce.benchmarks.timing.make_scenario`), and its default ones
SCENARIOS = ("paper", "random", "infeasible")
TIMING_SCENARIOS = ("paper", "random")
