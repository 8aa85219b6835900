"""Where the gait plans the stance feet and the trunk, for every robot (docs/conventions.md,
"Stance foot path" and "Real robots")."""

from __future__ import annotations

import numpy as np

from footforce.dynamics.config import Config


def stance_offsets(config: Config, stance_time: np.ndarray, legs: np.ndarray) -> np.ndarray:
    """Stance foot of leg ``legs`` (indices 0..3) at ``stance_time`` [s] since its
    touch-down, relative to the leg's first joint, body frame (..., 3) [m]: x_off + S/2 - v ts
    along x, R0 outward, and the foot at z = -h below the body origin."""
    robot, gait = config.robot, config.gait
    x = gait.stroke_offset + gait.stroke / 2 - gait.body_speed * stance_time
    y = robot.sides[legs] * gait.foot_lateral_offset
    return np.stack(np.broadcast_arrays(x, y, -gait.body_height - robot.hips[legs, 2]), -1)


def planned_base(config: Config, t: np.ndarray) -> dict[str, np.ndarray]:
    """The planned trunk: level, at height h, moving at v along x from the world origin at
    t = 0; ``base_position``, ``base_velocity``, ``base_acceleration`` (N, 3) world frame,
    ``base_orientation`` (N, 3, 3) identities, ``base_angular_velocity`` and
    ``base_angular_acceleration`` (N, 3) zeros."""
    gait, n = config.gait, len(t)
    position = np.zeros((n, 3))
    position[:, 0], position[:, 2] = gait.body_speed * t, gait.body_height
    return dict(base_position=position, base_velocity=np.tile([gait.body_speed, 0.0, 0.0], (n, 1)),
                base_acceleration=np.zeros((n, 3)), base_orientation=np.tile(np.eye(3), (n, 1, 1)),
                base_angular_velocity=np.zeros((n, 3)), base_angular_acceleration=np.zeros((n, 3)))
