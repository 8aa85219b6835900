"""A convex MPC's horizon from a planned gait cycle: the reference states, the stance
schedule and the feet over the next N steps, from arrays shaped like a
:class:`footforce.dynamics.Trajectory`'s (one cycle in T samples at t_j = (j + 1/2) dt_plan,
dt_plan = cycle_time / T: ``base_position``, ``base_velocity``, ``stance``, ``feet``).

The plan is level and does not turn (roll, pitch, yaw and omega 0, as the gait engine
plans its trunk), so body axes are world axes; it repeats every ``cycle_time``, the trunk
moving on by the cycle's mean velocity times ``cycle_time`` per cycle. A time t reads
the sample whose interval [j dt_plan, (j + 1) dt_plan) holds t modulo the cycle.
:class:`~footforce.control.mpc.ConvexMPC` does not need this: any reference will do.
"""

from __future__ import annotations

import numpy as np

from footforce.allocation.arrays import as_array, as_scalar
from footforce.errors import ProblemError


def plan_horizon(t0: float, steps: int, dt: float, base_position, base_velocity, stance,
                 feet, *, cycle_time: float, com_offset=(0.0, 0.0, 0.0)
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(reference (N, 12), schedule (N, L), feet (N, L, 3)) for the ``steps`` N steps of
    ``dt`` [s] from time ``t0`` [s] of a plan of one cycle (``cycle_time`` [s]) in T
    samples of equal length: ``base_position``, ``base_velocity`` (T, 3) the planned trunk origin,
    world [m, m/s]; ``stance`` (T, L) bool; ``feet`` (T, L, 3) relative to the trunk
    origin [m]. ``com_offset`` (3,) [m] is the centre of mass relative to the trunk
    origin (body axes).

    The reference at the end of step k (t0 + (k + 1) dt) holds the planned centre of mass
    and its velocity; the schedule and feet of step k are the plan's at its middle (t0 +
    (k + 1/2) dt), the feet relative to the planned centre of mass. Raises
    :class:`ProblemError` naming a bad value."""
    position = as_array("base_position", base_position, (None, 3))
    T = len(position)
    if T < 1:
        raise ProblemError("base_position must hold at least one sample of the plan")
    velocity = as_array("base_velocity", base_velocity, (T, 3))
    stance = np.asarray(stance)
    if stance.dtype != bool or stance.ndim != 2 or len(stance) != T:
        raise ProblemError(f"stance must be a bool array of shape ({T}, L), got "
                           f"{stance.dtype} {stance.shape}")
    feet = as_array("feet", feet, (T, stance.shape[1], 3))
    offset = as_array("com_offset", com_offset, (3,))
    cycle = as_scalar("cycle_time", cycle_time, above=0.0)
    dt = as_scalar("dt", dt, above=0.0)
    t0 = as_scalar("t0", t0)
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ProblemError(f"steps must be an integer >= 1, got {steps!r}")
    advance = velocity.mean(axis=0) * cycle  # the trunk's progress per cycle [m]

    def at(times):  # sample indices and whole cycles of times
        cycles = np.floor(times / cycle)
        return np.minimum((times - cycles * cycle) / cycle * T, T - 1).astype(int), cycles

    ends, cycles = at(t0 + dt * np.arange(1, steps + 1))
    reference = np.zeros((steps, 12))
    reference[:, 3:6] = position[ends] + cycles[:, None] * advance + offset
    reference[:, 9:12] = velocity[ends]
    middles, _ = at(t0 + dt * (np.arange(steps) + 0.5))
    return reference, stance[middles].copy(), feet[middles] - offset
