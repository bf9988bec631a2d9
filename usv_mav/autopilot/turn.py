"""Course changes on a turn the hull can make (usv_mav.guidance.turn), with the limits from the boat's model.

``TRN_RATE`` is the share of the steady turn rate the rudder holds at full deflection (eq. 1 with r' = 0:
r + alpha r^3 = K u_M) that a course change may ask for; ``TRN_ACC`` the share of the yaw acceleration full
rudder gives from rest (K u_M / T); the rest is left for the sea and the model's error. The reference closes
in on the target at 1/tau, the hull's time scale (usv_mav.autopilot.scaling). So the same two shares are right
on a 1 s survey USV and on a 100 s ship, and every course controller gets the same reference.

``TRN_RATE`` 0 (the default) hands the target to the controller as it is, a step, as in the paper's runs and
every bundled scenario and campaign; configs/autopilot-boat.yaml turns it on. The operator's target is what a
run is scored against; the reference is telemetry (signal ``turn_ref``).
"""

from __future__ import annotations

from ..common.params import Param, ParamSet, ParamTable
from ..control.tlc import steady_turn_rate
from ..guidance.turn import turn_step
from .scaling import hull_scales

TURN_PARAMS = ParamTable("turn", [
    Param("rate_share", "TRN_RATE", 0.0, 0.0, 1.0, "-",
          "Share of the hull's steady full-rudder turn rate (from VEH_K, VEH_ALPHA, the rudder limit) a course "
          "change turns at, at most; 0 = off: a new target goes to the controller as a step."),
    Param("accel_share", "TRN_ACC", 0.5, 0.01, 1.0, "-",
          "Share of the yaw acceleration full rudder gives from rest (VEH_K x rudder limit / VEH_T) a course "
          "change accelerates and brakes at, at most."),
], doc="Course changes on a turn the hull can make (usv_mav.autopilot.turn, docs/hulls.md): limits from the "
       "vehicle model.")


def turn_limits(ps: ParamSet, vehicle: ParamSet) -> tuple[float, float, float]:
    """(rate_max [rad/s], accel_max [rad/s^2], gain [1/s]) of the course-change reference for this model."""
    u_m = vehicle.rudder_max_rad
    rate = ps.rate_share * steady_turn_rate(vehicle.K_per_s, vehicle.alpha_s2_rad2, u_m)
    accel = ps.accel_share * vehicle.K_per_s * u_m / vehicle.T_s
    return rate, accel, 1.0 / hull_scales(vehicle)[0]


class CourseTurn:
    """The reference's state: started from the measured course and yaw rate at the first step after a
    ``restart`` (a mode change, arming, a controller restart), then advanced on the measurements' time."""

    __slots__ = ("course_ref_rad", "rate_ref_rad_s", "t_s")

    def __init__(self) -> None:
        self.restart()

    def restart(self) -> None:
        self.course_ref_rad: float | None = None
        self.rate_ref_rad_s = 0.0
        self.t_s = 0.0

    def reference(self, t_s: float, course_rad: float, yaw_rate_rad_s: float, target_rad: float,
                  ps: ParamSet, vehicle: ParamSet) -> float:
        """The course the controller steers to at ``t_s`` on the way to ``target_rad``."""
        rate_max, accel_max, gain = turn_limits(ps, vehicle)
        if self.course_ref_rad is None:
            self.course_ref_rad = course_rad
            self.rate_ref_rad_s = max(-rate_max, min(rate_max, yaw_rate_rad_s))
            self.t_s = t_s
        self.course_ref_rad, self.rate_ref_rad_s = turn_step(
            self.course_ref_rad, self.rate_ref_rad_s, target_rad, t_s - self.t_s, rate_max, accel_max, gain)
        self.t_s = t_s
        return self.course_ref_rad
