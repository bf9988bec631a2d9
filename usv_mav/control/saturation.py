"""Input saturation: tanh approximation (12)-(13), auxiliary system (26)-(27) and Nussbaum gain (28)."""

from __future__ import annotations

import math


def sat(v: float, u_max: float) -> float:
    """Hard saturation, eq. (11)."""
    return max(-u_max, min(u_max, v))


def g_tanh(v: float, u_max: float) -> float:
    """g(v) = u_M tanh(v / u_M), eq. (12): smooth, |g(v)| < u_M."""
    return u_max * math.tanh(v / u_max)


def approx_error_bound(u_max: float) -> float:
    """E = u_M (1 - tanh 1), the bound (13) of |sat(v) - g(v)|."""
    return u_max * (1.0 - math.tanh(1.0))


def g_slope(v: float, u_max: float) -> float:
    """varsigma = dg/dv = 4 / (e^{v/u_M} + e^{-v/u_M})^2 = sech^2(v/u_M) > 0 (eq. 27; the square is lost in print)."""
    x = abs(v / u_max)
    if x > 300.0:  # cosh would overflow; the slope is 0 to double precision
        return 0.0
    c = math.cosh(x)
    return 1.0 / (c * c)


def nussbaum(eps: float) -> float:
    """N(eps) = eps^2 cos(eps), the Nussbaum function of eq. (28)."""
    return eps * eps * math.cos(eps)


def nussbaum_root(target: float = -1.0, lo: float = 1.6, hi: float = 2.2) -> float:
    """eps0 with N(eps0) = target on [lo, hi] by bisection (N is monotone decreasing there): about 1.87 for -1."""
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if nussbaum(mid) > target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def aux_w_bar(e2: float, v: float, varsigma: float, beta_dot: float, k_ue: float, c: float) -> float:
    """w_bar = k_ue e2 - c v varsigma - beta' (eq. 28).

    The paper prints ``- e2'``, which contains w itself (e2' = varsigma(-c v + w) - beta', eq. 27): not causal.
    We use the known beta' of eq. (10) instead (docs/paper-fidelity.md, defect 5).
    """
    return k_ue * e2 - c * v * varsigma - beta_dot


def aux_derivatives(v: float, w_bar: float, e2: float, eps: float, c: float, lam_eps: float,
                    eps_frozen: bool) -> tuple[float, float]:
    """(v', eps') of eqs. (26) and (28): v' = -c v + N(eps) w_bar, eps' = lambda_eps w_bar e2 (0 when frozen)."""
    return -c * v + nussbaum(eps) * w_bar, (0.0 if eps_frozen else lam_eps * w_bar * e2)
