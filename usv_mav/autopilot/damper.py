"""A yaw damper: rudder against the yaw rate, so that every hull shows its controller the damping of the hull
its gains were stated for.

Gains relative to the hull (usv_mav.autopilot.scaling) carry two scales, the time scale tau and the rudder
scale. A hull has a third number no scaling removes: its own damping time T against tau. On lanxin, the hull
every preset is stated for, tau = T. A hull whose rudder turns it faster than its damping settles it (the
Otter: T 1 s, tau 0.52 s; the Mariner: T 107 s, tau 17 s) is, in units of tau, nearly a double integrator,
and a preset tuned on lanxin's nearly first-order yaw loop overshoots or limit-cycles on it (docs/hulls.md).

The damper adds u_d = -k_d r_f to the controller's rudder, r_f the measured yaw rate through a first-order
low-pass of time constant ``YDMP_TF`` x tau (the yaw-rate sensor's noise is white: k_d passes it to the rudder
as chatter in proportion, and k_d is large where T >> tau). Up to that filter's lag, eq. (1) then reads

    T r' + (1 + K k_d) r + alpha r^3 = K u,   i.e.   T_d r' + r + alpha_d r^3 = K_d u

with K_d = K / g, T_d = T / g, alpha_d = alpha / g, g = 1 + K k_d: the same K / T (the same yaw acceleration
from the same rudder, so the same tau and rudder scale) and T_d = tau when k_d = (T / tau - 1) / K. ``YDMP_SHARE``
is the share of that k_d applied (0, the default: off; 1: T_d = tau). Where tau = T already (lanxin) k_d is 0
for any share. The controller and the course-change reference are told the damped model. It acts only where
a controller steers (not in MANOEUVRE, not disarmed), and the sum is held to the rudder limit.

Classical as a yaw damper (rate feedback inside the heading loop: Fossen 2011, Handbook of Marine Craft
Hydrodynamics and Motion Control, Sec. 12.2 on PID heading autopilots, whose D term is this feedback; the
aircraft yaw damper); not in the paper.
"""

from __future__ import annotations

import math

from ..common.params import Param, ParamSet, ParamTable
from .scaling import hull_scales

DAMPER_PARAMS = ParamTable("damper", [
    Param("share", "YDMP_SHARE", 0.0, 0.0, 1.0, "-",
          "Share of the yaw damping that makes the hull's time constant its time scale tau (k_d = share (T / tau "
          "- 1) / K, from VEH_K, VEH_T and the rudder limit; 0 = off; nothing on a hull with tau = T)."),
    Param("filter_share", "YDMP_TF", 0.1, 0.0, 10.0, "-",
          "Time constant of the low-pass on the yaw rate the damper feeds back, as a share of the hull's time "
          "scale tau (0 = the raw measurement). It keeps the yaw-rate sensor's noise off the rudder; the "
          "filter's lag is small beside the damping it adds at a share well under 1."),
], doc="Yaw damper (usv_mav.autopilot.damper, docs/hulls.md): rudder against the yaw rate so that the hull's "
       "time constant is its time scale; the controller is told the damped model.")


def damper_gain(ps: ParamSet, vehicle: ParamSet) -> float:
    """k_d [rad of rudder per rad/s of yaw rate] for this model: share x (T / tau - 1) / K, >= 0."""
    if ps.share <= 0.0:
        return 0.0
    tau = hull_scales(vehicle)[0]
    return ps.share * max(0.0, vehicle.T_s / tau - 1.0) / vehicle.K_per_s


def damper_filter_s(ps: ParamSet, vehicle: ParamSet) -> float:
    """The time constant [s] of the damper's yaw-rate low-pass for this model: YDMP_TF x tau."""
    return ps.filter_share * hull_scales(vehicle)[0]


def filtered_rate(rate_f_rad_s: float, yaw_rate_rad_s: float, dt_s: float, filter_s: float) -> float:
    """One step of the damper's first-order low-pass, exact for a rate held over ``dt_s`` (the time between two
    measurements, from their own clock): r_f + (1 - exp(-dt / T_f)) (r - r_f); the raw rate for T_f <= 0."""
    if filter_s <= 0.0:
        return yaw_rate_rad_s
    a = 1.0 - math.exp(-max(dt_s, 0.0) / filter_s)
    return rate_f_rad_s + a * (yaw_rate_rad_s - rate_f_rad_s)


def damped_model(vehicle: ParamSet, k_d: float) -> ParamSet:
    """Eq. (1) with u_d = -k_d r folded in: K, T and alpha divided by 1 + K k_d (the vehicle itself at 0)."""
    if k_d <= 0.0:
        return vehicle
    g = 1.0 + vehicle.K_per_s * k_d
    return vehicle.replace(f"<the told model with the yaw damper k_d {k_d:.4g} s folded in>",
                           K_per_s=vehicle.K_per_s / g, T_s=vehicle.T_s / g, alpha_s2_rad2=vehicle.alpha_s2_rad2 / g)


def damped_rudder(rudder_rad: float, yaw_rate_rad_s: float, k_d: float, rudder_max_rad: float) -> float:
    """The controller's rudder plus u_d = -k_d r (r: the filtered rate), held to +-rudder_max_rad."""
    u = rudder_rad - k_d * yaw_rate_rad_s
    return rudder_max_rad if u > rudder_max_rad else (-rudder_max_rad if u < -rudder_max_rad else u)
