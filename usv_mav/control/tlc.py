"""Trajectory linearization control: nominal control (16) and time-varying feedback (17)-(18).

All angles in radians. K, T, alpha are the *nominal* Norrbin coefficients of eq. (1).
"""

from __future__ import annotations

import math


def nominal_control(x2d_rad_s: float, x2d_dot_rad_s2: float, K_per_s: float, T_s: float,
                    alpha_s2_rad2: float) -> float:
    """u_bar = (T x2d' + x2d + alpha x2d^3) / K, the open-loop inverse of eq. (1) with Delta = d = 0 (eq. 16)."""
    return (T_s * x2d_dot_rad_s2 + x2d_rad_s + alpha_s2_rad2 * x2d_rad_s ** 3.0) / K_per_s


WN_FLOOR_RATIO = 0.1  # the printed bandwidth never falls below this share of wn_max (a repair)


def bandwidth_printed(err_rad: float, err_rate_rad_s: float, wn_max_rad_s: float, e_switch_rad: float,
                      slope_per_s: float = 1.0) -> tuple[float, float]:
    """Variable bandwidth as printed under eq. (17): wn = 0.5 for |e| >= pi/18, wn = 0.5 - |e| below.

    Returns (wn, wn'). With e' = err_rate, d|e|/dt = sign(e) e'. Note the printed rule jumps at |e| = pi/18
    and rises back to wn_max at zero error, the opposite of Remark 1 (docs/paper-fidelity.md, defect 3).
    "0.5 - |e|" subtracts an angle from a rate: the unwritten coefficient of |e| is 1 1/s (``slope_per_s``), a
    rate that scales with the hull like wn_max (docs/paper-fidelity.md section 17); 1 is the paper's.
    """
    a = abs(err_rad)
    if a >= e_switch_rad:
        return wn_max_rad_s, 0.0
    wn = wn_max_rad_s - slope_per_s * a
    floor = WN_FLOOR_RATIO * wn_max_rad_s
    if wn < floor:  # wn_max below slope pi/18 would give wn <= 0, a rudder of the wrong sign: held at a floor
        return floor, 0.0
    return wn, -slope_per_s * math.copysign(1.0, err_rad) * err_rate_rad_s


def bandwidth_continuous(err_rad: float, err_rate_rad_s: float, wn_max_rad_s: float, wn_min_rad_s: float,
                         e_switch_rad: float) -> tuple[float, float]:
    """Variable bandwidth following Remark 1 (eq. 17): wn falls from wn_max at |e| >= e_sw to wn_min at e = 0.

    wn = wn_min + (wn_max - wn_min) min(|e| / e_sw, 1), continuous. With wn_min = 0.5 - pi/18 this is the
    printed rule mirrored so that it is continuous and does what Remark 1 says. Returns (wn, wn').
    """
    a = abs(err_rad)
    if a >= e_switch_rad:
        return wn_max_rad_s, 0.0
    slope = (wn_max_rad_s - wn_min_rad_s) / e_switch_rad
    return wn_min_rad_s + slope * a, slope * math.copysign(1.0, err_rad) * err_rate_rad_s


def closed_loop_coefficients(wn_rad_s: float, wn_dot_rad_s2: float, zeta: float) -> tuple[float, float]:
    """(a, b) of the desired closed loop A_c = [[0, 1], [-a, -b]] of eq. (17): a = wn^2, b = 2 zeta wn - wn'/wn."""
    return wn_rad_s * wn_rad_s, 2.0 * zeta * wn_rad_s - wn_dot_rad_s2 / wn_rad_s


def feedback_gains(wn_rad_s: float, wn_dot_rad_s2: float, zeta: float, x2_rad_s: float, K_per_s: float,
                   T_s: float, alpha_s2_rad2: float) -> tuple[float, float]:
    """K(t) of eq. (18), using wn'/wn as eq. (17) implies (eq. 18 prints wn'):

    K(t) = (T/K) [ -wn^2,  -2 zeta wn + wn'/wn + 1/T + 3 alpha x2^2 / T ].
    """
    a, b = closed_loop_coefficients(wn_rad_s, wn_dot_rad_s2, zeta)
    s = T_s / K_per_s
    return -s * a, s * (-b + 1.0 / T_s + 3.0 * alpha_s2_rad2 * x2_rad_s * x2_rad_s / T_s)


def steady_turn_rate(K_per_s: float, alpha_s2_rad2: float, u_rad: float) -> float:
    """The steady yaw rate r of eq. (1) under a held rudder u: r + alpha r^3 = K u (r' = 0), by Cardano's
    formula for the one real root (alpha >= 0)."""
    c = K_per_s * u_rad
    if alpha_s2_rad2 <= 0.0:
        return c
    p, q = 1.0 / alpha_s2_rad2, -c / alpha_s2_rad2
    d = math.sqrt(0.25 * q * q + p * p * p / 27.0)
    return math.copysign(abs(-0.5 * q + d) ** (1.0 / 3.0), -0.5 * q + d) + \
        math.copysign(abs(-0.5 * q - d) ** (1.0 / 3.0), -0.5 * q - d)


def cubic_damping_share(K_per_s: float, alpha_s2_rad2: float, u_max_rad: float) -> float:
    """alpha r_M^2: the cubic yaw damping of eq. (1) against the linear one at r_M, the steady turn rate at full
    rudder. At 1 the two are equal; lanxin 0.054, the Otter 3.1, the Mariner 5.7."""
    r = steady_turn_rate(K_per_s, alpha_s2_rad2, u_max_rad)
    return alpha_s2_rad2 * r * r


def feedback_control(k_row: tuple[float, float], e11_rad: float, e12_rad_s: float) -> float:
    """u_lc = K(t) e1 (eq. 6 with eq. 18), e1 = x - x_d."""
    return k_row[0] * e11_rad + k_row[1] * e12_rad_s


def lyapunov_p(a: float, b: float, q2_s2: float = 1.0) -> tuple[float, float, float]:
    """Pointwise solution P = [[p11, p12], [p12, p22]] of A_c^T P + P A_c = -Q for A_c = [[0,1],[-a,-b]] (eq. 8).

    Eq. (8) is the differential Lyapunov equation; we use its frozen-time solution (P' neglected), which is
    positive definite for a, b > 0: p12 = 1/(2a), p22 = (1/a + q2)/(2b), p11 = b/(2a) + (1 + a q2)/(2b). The
    paper's Q is the identity, which weighs a course error (rad) against a yaw-rate error (rad/s) with an
    unwritten q2 = 1 s^2; ``q2_s2`` makes that weight a time squared that scales with the hull (1 s^2 is the
    paper's, docs/paper-fidelity.md section 17).
    """
    p12 = 0.5 / a
    p22 = (1.0 / a + q2_s2) / (2.0 * b)
    p11 = b / (2.0 * a) + (1.0 + a * q2_s2) / (2.0 * b)
    return p11, p12, p22


def theta2(p12: float, p22: float, e11_rad: float, e12_rad_s: float) -> float:
    """Theta_2 = e1^T P g2 with g2 = [0, 1]^T (Section 3, Step 3)."""
    return p12 * e11_rad + p22 * e12_rad_s
