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


def boundary_layer_width(width_min: float, omega_hat: float, p22: float, delta: float, K_per_s: float,
                         T_s: float, servo_lag_s: float, ratio: float) -> float:
    """Width of the robust term's boundary layer tied to the actuator's bandwidth (not in the paper).

    Inside the layer u_r = g5 omega^ Theta_2 / width is a linear gain on the yaw-rate error of
    k_r = g5 omega^ p22 / width [rad per rad/s], and the yaw-rate loop it closes crosses over at about
    k_r K / T. Keeping that crossover below ``ratio`` times the servo's bandwidth 1/lag (the classical
    boundary-layer rule of sliding-mode control with unmodelled actuator dynamics, Slotine and Li, Applied
    Nonlinear Control, 1991, Sec. 7.3) gives width >= g5 omega^ p22 K lag / (T ratio). With ``ratio`` = 0 or
    an ideal servo the layer is ``width_min`` (the paper's relay, smoothed).
    """
    if ratio <= 0.0 or servo_lag_s <= 0.0:
        return width_min
    w = (delta * T_s / K_per_s) * abs(omega_hat) * abs(p22) * K_per_s * servo_lag_s / (T_s * ratio)
    return w if w > width_min else width_min


def servo_time_constant(servo_lag_s: float, rate_max_rad_s: float, amplitude_rad: float) -> float:
    """The servo's effective time constant for a rudder swing of ``amplitude_rad``: its lag, or, where the
    slew-rate limit binds, the time the swing takes at that rate (a rate limiter's describing function falls
    off above rate_max / amplitude; Slotine and Li 1991, Sec. 7.3, bound the boundary layer by the unmodelled
    actuator's bandwidth). Not in the paper."""
    if rate_max_rad_s <= 0.0 or not math.isfinite(rate_max_rad_s):
        return servo_lag_s
    t_rate = abs(amplitude_rad) / rate_max_rad_s
    return t_rate if t_rate > servo_lag_s else servo_lag_s

