"""What every run's allocation problems get unless told otherwise: the friction coefficient
:data:`MU` and the :class:`Bounds` (normal-force bounds, torque limits), shared by the
closed loop (:mod:`footforce.control`) and the harness (:mod:`footforce.benchmarks`).

Standard library only: the ``footforce`` command's parser imports this module, and must
not import numpy (``footforce --help`` stays fast).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from footforce.errors import ProblemError

#: friction coefficient of the QP allocators, of the friction-share columns and of the simulated floor
MU = 0.6
#: ``Bounds.torque_limit`` (``--torque-limit robot``) for each joint's own limit, the
#: robot's ``config.robot.torque_limits`` (a URDF's effort limits; none on the paper's robot)
ROBOT_TORQUE_LIMITS = "robot"
#: the report columns of :meth:`Bounds.columns`, with their dtypes
BOUND_COLUMNS = {"fz_min_N": "float64", "fz_max_N": "float64", "torque_limit_Nm": "float64"}


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and not math.isnan(value)


@dataclass(frozen=True)
class Bounds:
    """Bounds on every allocation problem of a run: ``fz_min <= fz <= fz_max`` [N] on each
    stance foot's normal force (``fz_max = inf``: none), ``|tau| <= torque_limit`` [N m] on
    every joint's full torque ``free - J^T R^T F`` (None: none; :data:`ROBOT_TORQUE_LIMITS`:
    each joint's own limit from the robot). The defaults are those of
    :class:`footforce.allocation.AllocationProblem`: no bound but a pushing foot.

    The friction-constrained allocators (``qp-*``, ``min-abs-power``) respect them; the
    closed forms ignore them, and a result that breaks them is not admissible.
    Raises :class:`~footforce.errors.ProblemError` naming a bad value.
    """

    fz_min: float = 0.0
    fz_max: float = math.inf
    torque_limit: float | str | None = None

    def __post_init__(self):
        if not (_is_number(self.fz_min) and math.isfinite(self.fz_min) and self.fz_min >= 0):
            raise ProblemError(f"fz_min must be a finite number >= 0 [N], got {self.fz_min!r}")
        if not (_is_number(self.fz_max) and self.fz_max > 0):
            raise ProblemError(f"fz_max must be a number > 0 [N] (inf: no bound), got {self.fz_max!r}")
        if self.fz_min > self.fz_max:
            raise ProblemError(f"fz_min = {self.fz_min:g} N is above fz_max = {self.fz_max:g} N")
        limit = self.torque_limit
        if limit is not None and limit != ROBOT_TORQUE_LIMITS and not (_is_number(limit) and limit > 0):
            raise ProblemError(f"torque_limit must be a number > 0 [N m], {ROBOT_TORQUE_LIMITS!r} or None, got {limit!r}")

    def problem_options(self, robot_limits=None) -> dict:
        """Keyword arguments of an AllocationProblem or BatchProblem; ``robot_limits``: the
        robot's per-joint limits [N m] (``config.robot.torque_limits``, (4, 3)), which
        :data:`ROBOT_TORQUE_LIMITS` needs (ProblemError without them); limits that are all
        inf (the paper's robot) are none."""
        limit = self.torque_limit
        if limit == ROBOT_TORQUE_LIMITS:
            if robot_limits is None:
                raise ProblemError(f"torque_limit = {ROBOT_TORQUE_LIMITS!r} needs the robot's limits "
                                   "(config.robot.torque_limits); give a number [N m] here")
            limit = None if all(math.isinf(x) for leg in robot_limits for x in leg) else robot_limits
        return {"fz_min": float(self.fz_min), "fz_max": float(self.fz_max), "torque_limits": limit}

    def columns(self) -> dict[str, float]:
        """The report columns of :data:`BOUND_COLUMNS` (no torque limit: inf; the robot's
        own limits: NaN, an empty cell)."""
        limit = (math.inf if self.torque_limit is None else
                 math.nan if self.torque_limit == ROBOT_TORQUE_LIMITS else float(self.torque_limit))
        return {"fz_min_N": float(self.fz_min), "fz_max_N": float(self.fz_max), "torque_limit_Nm": limit}
