"""Figures of merit of a course-keeping run, all at the edge (degrees, seconds).

ITAE = integral of t |x1 - x1_bar| dt (Section 5, [40]) with the course error in degrees: deg*s^2.
"""

from __future__ import annotations

import numpy as np

STEADY_WINDOW_S = 20.0
SATURATION_SHARE = 0.98


def itae_deg_s2(t_s: np.ndarray, err_deg: np.ndarray) -> float:
    """Trapezoidal ITAE over the samples."""
    y = t_s * np.abs(err_deg)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t_s)))


def overshoot_deg(course_deg: np.ndarray, target_deg: float, initial_deg: float) -> float:
    """How far the course went past the target in the direction of the step (0 if it never did)."""
    direction = 1.0 if target_deg >= initial_deg else -1.0
    return float(max(0.0, np.max(direction * (course_deg - target_deg))))


def summarize(t_s: np.ndarray, err_deg: np.ndarray, course_deg: np.ndarray, rudder_cmd_deg: np.ndarray,
              rudder_deg: np.ndarray, target_deg: float, initial_deg: float, rudder_max_deg: float,
              rudder_rate_max_deg_s: float = 0.0) -> dict:
    duration = float(t_s[-1] - t_s[0])
    late = t_s >= t_s[-1] - STEADY_WINDOW_S
    after20 = t_s >= 20.0
    sat = np.abs(rudder_cmd_deg) >= SATURATION_SHARE * rudder_max_deg
    dt = np.diff(t_s)
    rate = np.abs(np.diff(rudder_deg)) / np.where(dt > 0, dt, np.inf)
    out = {
        "itae_deg_s2": itae_deg_s2(t_s, err_deg),
        "max_abs_rudder_deg": float(np.max(np.abs(rudder_cmd_deg))),
        "saturated_fraction": float(np.mean(sat)),
        "saturated_fraction_after_20s": float(np.mean(sat[after20])) if np.any(after20) else 0.0,
        "steady_error_deg": float(np.max(np.abs(err_deg[late]))),
        "overshoot_deg": overshoot_deg(course_deg, target_deg, initial_deg),
        "rudder_tv_deg": float(np.sum(np.abs(np.diff(rudder_deg)))),
        "rudder_rate_rms_deg_s": float(np.sqrt(np.mean(rate ** 2))) if rate.size else 0.0,
        "duration_s": duration,
    }
    if rudder_rate_max_deg_s > 0 and rate.size:
        out["rate_limited_fraction"] = float(np.mean(rate >= 0.98 * rudder_rate_max_deg_s))
    return out
