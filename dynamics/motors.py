"""The motor behind each joint of a leg, for Joule losses: gear ratio, torque constant,
winding resistance.

Joint torque τ = G k_t i (G the gear ratio, k_t the motor's torque constant, i its
current), so the copper loss R i² of a joint is ``w τ²`` with the Joule weight
``w = R / (k_t G)²`` [W/(N m)²]. Values are per joint of a leg (trunk to foot), the same
for all four legs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from footforce.errors import ConfigError

class MotorDataWarning(UserWarning):
    """A robot comes without motor data: its Joule losses use the defaults below."""


#: illustrative defaults of a small hobby-servo class motor (the paper gives none)
DEFAULT_GEAR_RATIO, DEFAULT_TORQUE_CONSTANT, DEFAULT_WINDING_RESISTANCE = 100.0, 0.02, 2.0


@dataclass(frozen=True, eq=False)
class Motors:
    """``gear_ratios`` G [-], ``torque_constants`` k_t [N m/A] (motor side),
    ``winding_resistances`` R [Ω], each (3,) per joint of a leg."""

    gear_ratios: np.ndarray = field(default_factory=lambda: np.full(3, DEFAULT_GEAR_RATIO))
    torque_constants: np.ndarray = field(default_factory=lambda: np.full(3, DEFAULT_TORQUE_CONSTANT))
    winding_resistances: np.ndarray = field(default_factory=lambda: np.full(3, DEFAULT_WINDING_RESISTANCE))

    def __post_init__(self):
        for name in ("gear_ratios", "torque_constants", "winding_resistances"):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value) & (value > 0)):
                raise ConfigError(f"robot.{name} must be three positive numbers (one per joint), got {value.tolist()}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def joule_weights(self) -> np.ndarray:
        """``R / (k_t G)²`` per joint of every leg, (4, 3) [W/(N m)²]."""
        w = self.winding_resistances / (self.torque_constants * self.gear_ratios) ** 2
        return np.broadcast_to(w, (4, 3)).copy()
