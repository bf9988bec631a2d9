"""Neural shunting filter, eq. (10) (Grossberg's shunting model), replacing the derivative of the virtual law.

beta' = -A beta + (B - beta) f(alpha) - (D + beta) g(alpha), f = max(alpha, 0), g = max(-alpha, 0).

The equation is not unit-free: f and g enter the rate. ``unit_rad`` says in which unit alpha and beta are
read (the paper's rudder is in degrees: unit = 1 deg). With B = D = b0 + f + g and A = b0 the equilibrium
is exactly beta = alpha and the filter is a lag of bandwidth A + |alpha| (in that unit).
"""

from __future__ import annotations

import math


def shunting_rate_and_target(alpha: float, a_gain: float, b0: float) -> tuple[float, float]:
    """For eq. (10) with B = D = b0 + f + g, in the filter's own unit: beta' = -lam (beta - beta_eq).

    Returns (lam, beta_eq) with lam = A + f + g and beta_eq = (B f - D g) / lam.
    """
    f = alpha if alpha > 0.0 else 0.0
    g = -alpha if alpha < 0.0 else 0.0
    bd = b0 + f + g
    lam = a_gain + f + g
    return lam, (bd * f - bd * g) / lam


def shunting_derivative(beta: float, alpha: float, a_gain: float, b0: float) -> float:
    """beta' of eq. (10) with B = D = b0 + f(alpha) + g(alpha) (Section 5 uses A = 1, b0 = 1)."""
    f = alpha if alpha > 0.0 else 0.0
    g = -alpha if alpha < 0.0 else 0.0
    bd = b0 + f + g
    return -a_gain * beta + (bd - beta) * f - (bd + beta) * g


def shunting_step(beta: float, alpha: float, a_gain: float, b0: float, h_s: float) -> float:
    """Exact solution of eq. (10) over h_s with alpha held (eq. 10 is linear in beta for fixed alpha)."""
    lam, beq = shunting_rate_and_target(alpha, a_gain, b0)
    return beq + (beta - beq) * math.exp(-lam * h_s)
