"""The swing-leg joint trajectory: one degree-6 polynomial per joint (the paper's eq. 4).

Seven conditions fix its seven coefficients: θ at lift-off, mid-swing and touch-down, θ̇
and θ̈ at both ends. The polynomial is written in normalised time s = τ / Ts ∈ [0, 1]
(well conditioned for any Ts); derivatives are scaled back to seconds.
"""

from __future__ import annotations

import numpy as np

DEGREE = 6


def _condition_matrix() -> np.ndarray:
    powers = np.arange(DEGREE + 1)

    def row(s: float, derivative: int) -> np.ndarray:
        coef = np.ones(DEGREE + 1)
        for d in range(derivative):
            coef = coef * (powers - d)
        exps = np.maximum(powers - derivative, 0)
        return np.where(powers >= derivative, coef * s**exps, 0.0)

    return np.array([row(0, 0), row(0, 1), row(0, 2), row(0.5, 0), row(1, 0), row(1, 1), row(1, 2)])


_CONDITIONS = _condition_matrix()


def swing_coefficients(q0, qd0, qdd0, q_mid, q1, qd1, qdd1, duration: float) -> np.ndarray:
    """Coefficients (..., 7) in s (lowest power first) meeting the seven conditions.

    Angles [rad], rates [rad/s], accelerations [rad/s^2], each of shape (...,);
    ``duration`` = Ts [s].
    """
    T = duration
    rhs = np.stack([q0, qd0 * T, qdd0 * T**2, q_mid, q1, qd1 * T, qdd1 * T**2], axis=-1)
    return np.linalg.solve(_CONDITIONS, rhs[..., None])[..., 0]


def evaluate(coefficients: np.ndarray, tau: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """θ, θ̇, θ̈ at times ``tau`` [s] since lift-off; ``coefficients`` broadcast against tau."""
    s = tau / duration
    c = coefficients
    powers = s[..., None] ** np.arange(DEGREE + 1)
    k = np.arange(DEGREE + 1)
    q = np.sum(c * powers, axis=-1)
    qd = np.sum((c * k)[..., 1:] * powers[..., :-1], axis=-1) / duration
    qdd = np.sum((c * k * (k - 1))[..., 2:] * powers[..., :-2], axis=-1) / duration**2
    return q, qd, qdd
