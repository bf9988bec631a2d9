"""The course-change reference: a turn the hull can make, limited in yaw rate and yaw acceleration.

A course controller handed a step of the target (a ground station's new course) answers it with whatever its
gains make of a large error: hard over, and for a loop tuned on course keeping in a sea, an overshoot. A real
autopilot turns the boat on a reference it can follow instead (ArduPilot Rover: the heading error becomes a
desired turn rate through a square-root controller, limited by ATC_STR_RAT_MAX and ATC_STR_ACC_MAX; the
steering controllers then track it). This is that reference, on its own, for every course controller alike:
the reference course psi_r turns toward the target at most ``rate_max`` and accelerates and brakes at most
``accel_max``, braking so that it arrives without passing it, and within ``accel_max / gain^2`` of the target
it closes in exponentially at ``gain``. The autopilot (usv_mav.autopilot.core) sets the limits from the
boat's model: a share of the steady turn rate and of the yaw acceleration its rudder produces.

Pure: no clock (the step h is the caller's), radians inside.
"""

from __future__ import annotations

import math

from ..common.units import wrap_pi


def sqrt_controller(error: float, gain: float, accel_max: float) -> float:
    """The rate that brings ``error`` to zero braking at ``accel_max``: ``gain * error`` near zero, and the
    braking curve sqrt(2 accel_max |error|), shifted to meet the line with the same slope, beyond
    ``accel_max / gain^2`` (the form of ArduPilot's ``sqrt_controller``, AP_Math/control.cpp)."""
    if accel_max <= 0.0:
        return gain * error
    a = abs(error)
    linear = accel_max / (gain * gain)
    if a <= linear:
        return gain * error
    return math.copysign(math.sqrt(2.0 * accel_max * (a - 0.5 * linear)), error)


def turn_step(course_ref_rad: float, rate_ref_rad_s: float, target_rad: float, h_s: float,
              rate_max_rad_s: float, accel_max_rad_s2: float, gain_per_s: float) -> tuple[float, float]:
    """One step of the reference toward ``target_rad`` (the short way round): the desired rate from
    :func:`sqrt_controller`, held to ``rate_max_rad_s``; the reference rate moves toward it by at most
    ``accel_max_rad_s2 * h_s``; the reference course integrates it. Returns (course_ref_rad, rate_ref_rad_s)."""
    if h_s <= 0.0:
        return course_ref_rad, rate_ref_rad_s
    want = sqrt_controller(wrap_pi(target_rad - course_ref_rad), gain_per_s, accel_max_rad_s2)
    want = max(-rate_max_rad_s, min(rate_max_rad_s, want))
    dv = accel_max_rad_s2 * h_s
    rate = rate_ref_rad_s + max(-dv, min(dv, want - rate_ref_rad_s))
    return wrap_pi(course_ref_rad + rate * h_s), rate
