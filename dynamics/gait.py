"""Periodic gait schedules: which feet are on the ground when, and for how long.

Leg i lifts off at ``φ_i T`` and swings for ``Ts = (1 - β) T``, then stands for ``β T``
(docs/conventions.md, "Gait schedule"). With the paper's wave gait (β = 3/4,
φ = 0.25, 0.75, 0, 0.5 for LF, RF, LH, RH) exactly three feet are on the ground at every
instant; a trot (β = 1/2, diagonal pairs sharing a phase) has two.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Schedule:
    """Contact state of every leg at every sample, arrays of shape (N, 4).

    ``stance``: on the ground; ``stance_time``: time since touch-down [s] (stance samples);
    ``swing_time``: time since lift-off [s] (swing samples). The other entries are 0.
    """

    t: np.ndarray
    stance: np.ndarray
    stance_time: np.ndarray
    swing_time: np.ndarray


def sample_times(cycle_time: float, dt: float) -> np.ndarray:
    """Midpoint samples ``t_k = (k + 1/2) dt``, k = 0..N-1 [s]: never on a contact switch
    that falls on a whole number of dt (every switch of the paper's gait, and of any gait
    at 1 ms with the cycle a whole number of 0.1 s). A switch at (k + 1/2) dt falls on
    sample k (HyQ's derived wave walk at 4 ms: T / 4 = 162.5 dt), whose
    contact state is then floating point's: consistent everywhere it is read (one
    :func:`schedule`), but a sample of either side."""
    n = int(round(cycle_time / dt))
    return (np.arange(n) + 0.5) * dt


def schedule(t: np.ndarray, cycle_time: float, duty_factor: float, liftoff_phases) -> Schedule:
    """The contact schedule at times ``t`` [s] for lift-off phases (fractions of the cycle)."""
    phases = np.asarray(liftoff_phases, dtype=float)
    since_liftoff = np.mod(t[:, None] / cycle_time - phases[None, :], 1.0) * cycle_time  # (N, 4) [s]
    swing_duration = (1.0 - duty_factor) * cycle_time
    stance = since_liftoff >= swing_duration
    return Schedule(
        t=t,
        stance=stance,
        stance_time=np.where(stance, since_liftoff - swing_duration, 0.0),
        swing_time=np.where(stance, 0.0, since_liftoff),
    )
