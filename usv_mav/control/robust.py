"""Adaptive robust term, eqs. (23)-(24)."""

from __future__ import annotations

import math


def smooth_sign(theta2: float, width: float) -> float:
    """sgn(Theta_2) of eq. (23), smoothed as tanh(Theta_2 / width) so the rudder does not chatter.

    The width is not in the paper and changes ITAE several-fold (docs/paper-fidelity.md).
    """
    return math.tanh(theta2 / width)


def robust_control(omega_hat: float, theta2: float, width: float, delta: float, K_per_s: float,
                   T_s: float) -> float:
    """u_r = g5 omega^ sgn(Theta_2), g5 = Delta T / K (eq. 23)."""
    return (delta * T_s / K_per_s) * omega_hat * smooth_sign(theta2, width)


def robust_gain_derivative(omega_hat: float, theta2: float, gamma: float, iota: float) -> float:
    """omega^' = gamma |Theta_2| - gamma iota omega^ (eq. 24, with the |.| and leakage sign the proof needs).

    As printed, omega^' = gamma Theta_2 + gamma iota omega^ grows exponentially (docs/paper-fidelity.md, defect 6).
    """
    return gamma * abs(theta2) - gamma * iota * omega_hat
