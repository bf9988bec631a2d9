"""Classical course PID, the paper's baseline (Section 5): derivative on the measured yaw rate.

rudder = sat(Kp e + Ki integral(e) - Kd r), e = wrap(target - course). On a course reference that turns (a
course change on the boat config's turn reference) the derivative acts on the rate error, Kd (r_ref - r) =
Kd de/dt: the rate the reference asks for is asked of the boat, instead of an error building up until the
proportional and integral terms turn it (:attr:`PidController.TRACKS_RATE`; the kernels read r - r_ref). With a
fixed target, as in the paper's runs, r_ref = 0 and the two are the same law. Anti-windup: the integrator is clamped
to what the rudder can deliver (|Ki I| <= u_M) and does not integrate further into a saturated rudder
(conditional integration). Gains are rad/rad, 1/s and s.
"""

from __future__ import annotations

from ..common.params import Param, ParamTable
from ..common.units import wrap_pi
from .base import Command, Controller, Tunable, register

PID_PARAMS = ParamTable("pid", [
    Param("kp", "PID_KP", 0.5, 0.0, 1000.0, "rad/rad", "Proportional gain on the course error."),
    Param("ki", "PID_KI", 0.02, 0.0, 1000.0, "1/s", "Integral gain on the course error."),
    Param("kd", "PID_KD", 4.0, 0.0, 1000.0, "s",
          "Derivative gain on the yaw rate (on its error against a turning course reference's rate)."),
    Param("dt_internal_s", "PID_DT_INT", 0.001, 1e-5, 0.001, "s",
          "Internal step (the PID integrates its error with the held measurement)."),
    Param("max_gap_s", "PID_MAX_GAP", 1.0, 0.001, 60.0, "s", "Calls further apart than this restart the PID."),
], doc="Classical PID course controller (the paper's baseline), derivative on the measured yaw rate (on the "
       "rate error against a turning course reference).")


@register("pid")
class PidController(Controller):
    TABLE = PID_PARAMS
    TRACKS_RATE = True  # the D term on r_ref - r (module docstring)
    SIGNALS = ("e_course_rad", "p_rad", "i_rad", "d_rad")
    TUNABLES = (Tunable("kp", 0.05, 50.0), Tunable("ki", 1e-4, 10.0), Tunable("kd", 0.01, 50.0))

    def _params_changed(self) -> None:
        self._c = (self.p.kp, self.p.ki, self.p.kd, float(self.u_max_rad))

    def reset(self) -> None:
        super().reset()
        self._params_changed()

    def _start(self, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> None:
        (self._i,) = kernel_start(self._c, course_rad, yaw_rate_rad_s, target_course_rad)

    def _advance(self, n: int, h_s: float, course_rad: float, yaw_rate_rad_s: float,
                 target_course_rad: float) -> None:
        (self._i,) = (self.advance_kernel or kernel_advance)(self._c, (self._i,), n, h_s, course_rad, yaw_rate_rad_s,
                                                             target_course_rad)

    def _output(self, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> Command:
        u, _, sig = kernel_output(self._c, (self._i,), course_rad, yaw_rate_rad_s, target_course_rad)
        return Command(u, dict(zip(self.SIGNALS, sig)))

    def state_is_sane(self) -> bool:
        return kernel_sane(self._c, (self._i,))


# -- kernels (plain Python in the daemon, compiled by usv_mav.experiments.fastsim) -------------------------------
# c = (kp, ki, kd, u_max), s = (i,); yaw_rate_rad_s is r - r_ref (PidController.TRACKS_RATE)
def kernel_start(c, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> tuple:
    """The integrator starts empty."""
    return (0.0,)


def kernel_advance(c, s: tuple, n: int, h_s: float, course_rad: float, yaw_rate_rad_s: float,
                   target_course_rad: float) -> tuple:
    """n internal steps of h_s: the integrator with conditional integration and its clamp |Ki I| <= u_M."""
    kp, ki, kd, u_max = c
    i = s[0]
    e = wrap_pi(target_course_rad - course_rad)
    # The measurement is held between calls, so the n internal steps integrate e exactly.
    u_unsat = kp * e + ki * i - kd * yaw_rate_rad_s
    if abs(u_unsat) >= u_max and u_unsat * e > 0.0:
        return s  # conditional integration: do not wind up into a saturated rudder
    i += n * h_s * e
    if ki > 0.0:
        i_lim = u_max / ki
        i = max(-i_lim, min(i_lim, i))
    return (i,)


def kernel_output(c, s: tuple, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float):
    """(rudder = sat(Kp e + Ki I - Kd r), state, signals)."""
    kp, ki, kd, u_max = c
    e = wrap_pi(target_course_rad - course_rad)
    up, ui, ud = kp * e, ki * s[0], -kd * yaw_rate_rad_s
    u = max(-u_max, min(u_max, up + ui + ud))
    return u, s, (e, up, ui, ud)


def kernel_sane(c, s: tuple) -> bool:
    """The integrator is finite and bounded (else the autopilot resets the PID and may fall back)."""
    i = s[0]
    return i == i and abs(i) < 1e9
