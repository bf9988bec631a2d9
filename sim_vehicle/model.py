"""Norrbin nonlinear course model, eq. (1) of the paper.

    x1' = x2
    x2' = (1 + Delta) * (-(1/T) x2 - (alpha/T) x2^3) + (K/T) u + d

x1 course [rad], x2 yaw rate [rad/s], u rudder [rad], d yaw disturbance [rad/s^2] (g2 = [0 1]^T),
Delta the modelling error (g3 = [0 Delta]^T acting on f(x)).

Constants of the "Lanxin" USV (7.02 m x 2.6 m, Dalian Maritime University) are in the paper's reference [41]
(Mu et al., Sensors 2018, 18(6):1889), which we could not read. The defaults below are *representative, not
identified*: K = 0.4 1/s, T = 0.6 s, alpha = 1.0 s^2/rad^2, which reproduce the paper's PID figures
(steady turn of about 13 deg/s at full 35 deg rudder). See docs/paper-fidelity.md.
"""

from __future__ import annotations

from usv_mav.params import Param, ParamTable, deg

VEHICLE_PARAMS = ParamTable("vehicle", [
    Param("K_per_s", "VEH_K", 0.4, 1e-3, 100.0, "1/s",
          "Norrbin gain K (eq. 1): steady yaw rate per rudder angle. Representative, not identified [41]."),
    Param("T_s", "VEH_T", 0.6, 1e-3, 1000.0, "s",
          "Norrbin time constant T (eq. 1). Representative, not identified [41]."),
    Param("alpha_s2_rad2", "VEH_ALPHA", 1.0, 0.0, 1e4, "s^2/rad^2",
          "Norrbin cubic coefficient alpha (eq. 1). Representative, not identified [41]."),
    deg("rudder_max_deg", "VEH_RUD_MAX", 35.0, 1.0, 90.0, "deg",
        "Mechanical rudder limit u_M (Section 2.1: -35 deg <= u <= 35 deg)."),
], doc="The boat: Norrbin course model (eq. 1). The nominal values are what the controllers are told; "
       "the true plant adds the scenario's modelling error Delta.")


def norrbin_rhs(x2_rad_s: float, rudder_rad: float, d_rad_s2: float, K_per_s: float, T_s: float,
                alpha_s2_rad2: float, delta: float) -> float:
    """Yaw acceleration x2' [rad/s^2] of eq. (1): (1+Delta) f2(x) + (K/T) u + d."""
    f2 = -(x2_rad_s + alpha_s2_rad2 * x2_rad_s * x2_rad_s * x2_rad_s) / T_s
    return (1.0 + delta) * f2 + (K_per_s / T_s) * rudder_rad + d_rad_s2


def steady_turn_rate_rad_s(rudder_rad: float, K_per_s: float, alpha_s2_rad2: float) -> float:
    """Steady yaw rate r solving r + alpha r^3 = K u (eq. 1 with x2' = 0, Delta = 0, d = 0), by Newton."""
    target = K_per_s * rudder_rad
    r = target
    for _ in range(50):
        f = r + alpha_s2_rad2 * r ** 3 - target
        r -= f / (1.0 + 3.0 * alpha_s2_rad2 * r * r)
    return r
