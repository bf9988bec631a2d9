"""The rudder servo the controller believes in: a first-order lag toward the command, then a slew-rate limit
(the same model as the simulated boat's servo, sim_vehicle/env.py), so that the observer and the adaptive laws
see the rudder the boat actually has rather than the one commanded.

Not in the paper, whose rudder follows the command at once (Section 2.1 only bounds its magnitude). With
``rate_max = 0`` and ``lag = 0`` the model is the identity and the paper's design is unchanged.
"""

from __future__ import annotations

import math


def servo_constants(lag_s: float, rate_max_rad_s: float, h_s: float) -> tuple[float, float]:
    """(lag_a, rate_step) of one step h of the servo: lag_a = 1 - exp(-h/lag) (1 with no lag), rate_step =
    rate_max h (inf with no rate limit)."""
    lag_a = 1.0 - math.exp(-h_s / lag_s) if lag_s > 0.0 else 1.0
    rate_step = rate_max_rad_s * h_s if rate_max_rad_s > 0.0 else math.inf
    return lag_a, rate_step


def servo_step(rudder_rad: float, command_rad: float, lag_a: float, rate_step: float) -> tuple[float, bool]:
    """One step of the servo model: (new rudder, rate-limited). Lag toward the command, then the slew limit.
    With no lag (lag_a = 1) and no rate limit it is the command itself, exactly (not rudder + (command - rudder),
    which can differ in the last bit): an ideal servo changes nothing, bit for bit."""
    if lag_a == 1.0 and rate_step == math.inf:
        return command_rad, False
    du = (command_rad - rudder_rad) * lag_a
    if du > rate_step:
        return rudder_rad + rate_step, True
    if du < -rate_step:
        return rudder_rad - rate_step, True
    return rudder_rad + du, False


# Below this modelled rudder rate [rad/s] (1 deg/s) the lag adaptation's regressor is too weak to say much:
# its normalisation is floored here.
ADAPT_RATE_FLOOR_RAD_S = math.radians(1.0)
UNSET_SRV = (0.0, 0.0, 0.0, 0.0, 0.0)


def lag_adaptation_step(srv: tuple, d_rad_s2: float, dt_s: float, tau_s: float, K_per_s: float, T_s: float,
                        extra_max_s: float) -> tuple:
    """One call of the servo-lag adaptation (not in the paper; docs/paper-fidelity.md section 15): the extra lag
    of the steering gear over the told one, learnt while the servo model is on its rate limit.

    ``srv = (extra_s, s_xy, s_xx, phi, gate)``. A gear slower than its model (the rudder u = u_s - dtau u_s' to
    first order) leaves d = -(K/T) dtau u_s' in the yaw acceleration, which the filter's (or the observer's)
    disturbance estimate d^ takes up. With the regressor phi = -(K/T) u_s' (the servo model's rate over the last
    call) the averages s_xy = <d^ phi>, s_xx = <phi^2> over about tau give the least-squares estimate
    s_xy / s_xx of the lag the model still lacks, and the extra lag integrates it,
    extra' = (s_xy / (s_xx + phi_floor^2)) / tau, held in [0, extra_max]: it stops where d^ no longer correlates
    with the model's rudder rate, where the model's lag is the gear's (Ljung 1999, System Identification,
    sec. 11.2; Astrom and Wittenmark 1995, Adaptive Control, ch. 5, the certainty-equivalence adaptive law).
    The averages take only calls on which the servo model reached its rate limit (``gate`` 1), where a gear
    slower than told does its harm and the rudder's rate is the command's, not the noise's: in closed loop the
    law moves the rudder with d^ (u_dob), so at small rudder rates the noise in d^ correlates with phi and an
    ungated estimate drifts to its bound (measured in section 15). ``phi`` and ``gate`` are set by
    :func:`lag_regressor` at the end of each call."""
    extra, sxy, sxx, phi, gate = srv
    if not (tau_s > 0.0 and dt_s > 0.0 and gate > 0.0):
        return srv
    a = dt_s / tau_s if dt_s < tau_s else 1.0
    sxy += a * (d_rad_s2 * phi - sxy)
    sxx += a * (phi * phi - sxx)
    floor = K_per_s / T_s * ADAPT_RATE_FLOOR_RAD_S
    extra += a * sxy / (sxx + floor * floor)
    extra = 0.0 if extra < 0.0 else (extra_max_s if extra > extra_max_s else extra)
    return (extra, sxy, sxx, phi, gate)


def lag_regressor(srv: tuple, us_before_rad: float, us_after_rad: float, dt_s: float, K_per_s: float,
                  T_s: float, limited: bool) -> tuple:
    """``srv`` with phi = -(K/T) (u_s after - u_s before) / dt and the gate (whether the servo model was on its
    rate limit in the call) of :func:`lag_adaptation_step`."""
    phi = -(K_per_s / T_s) * (us_after_rad - us_before_rad) / dt_s if dt_s > 0.0 else 0.0
    return (srv[0], srv[1], srv[2], phi, 1.0 if limited else 0.0)
