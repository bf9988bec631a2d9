"""ArduPilot Rover-style cascade: heading error -> turn-rate target -> turn-rate PID -> rudder.

Written from the documented behaviour of ArduPilot Rover's steering controller (AR_AttitudeControl, used by
Rover for boats in its heading-holding modes) and its documented parameters; no code is copied. The
parameter names follow ArduPilot's (ATC_STR_ANG_P, ATC_STR_RAT_MAX, ATC_STR_ACC_MAX, ATC_STR_RAT_FF/P/I/
IMAX/D/FLTT/FLTE/FLTD), and the defaults are ArduPilot's (the bundled reference `cascade-defaults`: ArduPilot
out of the box); the `cascade` preset holds the gains :func:`commissioned_gains` derives from lanxin's model.
As in ArduPilot, the turn-rate loop's output is a normalised steering command in [-1, 1] (here: rudder / u_M),
so the rate gains are per rad/s of turn-rate error.

Outer (angle) loop, every internal step with the held measurement:

    e        = wrap(target - course)
    r_des    = ang_p e                                   turn rate asked for by the heading error
    r_des    = clamp(r_des, +-rat_max)                   maximum turn rate (0 = no limit)
    r_des    = clamp(r_des, +-sqrt(2 abs(e) acc_max))       stopping-distance limit: the turn can still be
                                                         stopped at the target with acc_max (0 = off)
    r_tgt    = clamp(r_des, r_tgt_prev +- acc_max h)     slew limit on the rate target (0 = off)
    r_tgt    = clamp(r_tgt, +-rat_max)

Inner (rate) loop: a PID on the turn-rate error with low-pass filters on the target (FLTT), the error (FLTE)
and the derivative (FLTD); a feed-forward ff * r_tgt; the integrator limited to +-imax and frozen while the
rudder is at its limit (it may still move toward zero, as ArduPilot's PID does):

    steer    = ff r_tgt + p e_r + i integral(e_r) + d e_r'     rudder = u_M clamp(steer, -1, 1)
"""

from __future__ import annotations

import math

from ..common.params import Param, ParamTable, deg
from ..common.units import wrap_pi
from .base import Command, Controller, Tunable, register
from .tlc import steady_turn_rate

CASCADE_PARAMS = ParamTable("cascade", [
    Param("ang_p", "CAS_ANG_P", 2.0, 0.0, 100.0, "1/s",
          "Heading-error to turn-rate gain: rad/s of turn rate per rad of error (ArduPilot ATC_STR_ANG_P, "
          "default 2)."),
    deg("rat_max_deg_s", "CAS_RAT_MAX", 120.0, 0.0, 1000.0, "deg/s",
        "Maximum turn-rate target; 0 = no limit (ArduPilot ATC_STR_RAT_MAX, default 120)."),
    deg("acc_max_deg_s2", "CAS_ACC_MAX", 120.0, 0.0, 10000.0, "deg/s^2",
        "Maximum turn acceleration: slew limit of the rate target and the stopping-distance limit "
        "sqrt(2 abs(e) acc_max); 0 = neither (ArduPilot ATC_STR_ACC_MAX, default 120)."),
    Param("rat_ff", "CAS_RAT_FF", 0.2, 0.0, 100.0, "1/(rad/s)",
          "Feed-forward: steering (rudder / u_M) per rad/s of turn-rate target (ArduPilot ATC_STR_RAT_FF, "
          "default 0.2; this hull needs about 1 / (K u_M) = 4.1 for a steady turn)."),
    Param("rat_p", "CAS_RAT_P", 0.2, 0.0, 100.0, "1/(rad/s)",
          "Turn-rate P gain: steering per rad/s of rate error (ArduPilot ATC_STR_RAT_P, default 0.2)."),
    Param("rat_i", "CAS_RAT_I", 0.2, 0.0, 1000.0, "1/rad",
          "Turn-rate I gain: steering per rad of integrated rate error (ArduPilot ATC_STR_RAT_I, default 0.2)."),
    Param("rat_imax", "CAS_RAT_IMAX", 1.0, 0.0, 1.0, "-",
          "Limit of the integrator's share of the steering command (ArduPilot ATC_STR_RAT_IMAX, default 1)."),
    Param("rat_d", "CAS_RAT_D", 0.0, 0.0, 100.0, "s/rad",
          "Turn-rate D gain: steering per rad/s^2 of rate-error change (ArduPilot ATC_STR_RAT_D, default 0)."),
    Param("rat_fltt_hz", "CAS_RAT_FLTT", 0.0, 0.0, 100.0, "Hz",
          "Low-pass corner on the rate target; 0 = off (ArduPilot ATC_STR_RAT_FLTT)."),
    Param("rat_flte_hz", "CAS_RAT_FLTE", 10.0, 0.0, 100.0, "Hz",
          "Low-pass corner on the rate error; 0 = off (ArduPilot ATC_STR_RAT_FLTE / FILT, default 10)."),
    Param("rat_fltd_hz", "CAS_RAT_FLTD", 10.0, 0.0, 100.0, "Hz",
          "Low-pass corner on the derivative term; 0 = off (ArduPilot ATC_STR_RAT_FLTD, default 10)."),
    Param("dt_internal_s", "CAS_DT_INT", 0.001, 1e-5, 0.02, "s",
          "Fixed internal step of the cascade (filters, slew limit, integrator); ArduPilot runs it at its "
          "loop rate."),
    Param("max_gap_s", "CAS_MAX_GAP", 1.0, 0.001, 60.0, "s", "Calls further apart than this restart the cascade."),
], doc="ArduPilot Rover-style steering cascade: heading P with rate, stopping-distance and slew limits, then a "
       "turn-rate PID with feed-forward and an integrator frozen while the rudder is at its limit.")


# ArduPilot Rover's quick tune (rover-quicktune.lua, its default ratios): FF = 0.9 x the steering per turn rate
# it measures in a steady turn, P = I = 0.5 x FF.
QUICKTUNE_FF_RATIO = 0.9
QUICKTUNE_P_RATIO = 0.5
QUICKTUNE_I_RATIO = 0.5
ANGLE_LOOP_ZETA = 0.707   # damping of the heading loop over the tuned turn-rate loop (commissioned_gains)


def commissioned_gains(K_per_s: float, T_s: float, alpha_s2_rad2: float, u_max_rad: float,
                       lag_s: float) -> dict:
    """The cascade's gains commissioned from a Norrbin model (eq. 1) and its steering gear's lag, as ArduPilot's
    documented procedure sets them on a boat, with the heading gain it leaves to the user made explicit.

    * ``rat_max_rad_s``: the steady turn rate at full rudder, r + alpha r^3 = K u_M (ATC_STR_RAT_MAX: the most
      the boat can turn);
    * ``acc_max_rad_s2``: the yaw acceleration full rudder gives from rest, K u_M / T (ATC_STR_ACC_MAX);
    * ``rat_ff``, ``rat_p``, ``rat_i``: the quick tune's, on the model's steering per turn rate in a small
      steady turn, 1 / (K u_M);
    * ``ang_p``: ATC_STR_ANG_P for a heading loop damped by ANGLE_LOOP_ZETA over that rate loop, taken as a lag of
      T / (1 + K u_M P) (FF and P on the first-order yaw rate of eq. 1) plus the steering gear's:
      ang_p = 1 / (4 zeta^2 (T / (1 + K u_M P) + lag)).
    """
    ku = K_per_s * u_max_rad
    ff = QUICKTUNE_FF_RATIO / ku
    kp = QUICKTUNE_P_RATIO * ff
    lag = T_s / (1.0 + ku * kp) + lag_s
    return {"ang_p": 1.0 / (4.0 * ANGLE_LOOP_ZETA ** 2 * lag),
            "rat_max_rad_s": steady_turn_rate(K_per_s, alpha_s2_rad2, u_max_rad), "acc_max_rad_s2": ku / T_s,
            "rat_ff": ff, "rat_p": kp, "rat_i": QUICKTUNE_I_RATIO * ff}


def _lp_alpha(corner_hz: float, h_s: float) -> float:
    """Discrete first-order low-pass coefficient for a corner frequency (1 = pass-through when off)."""
    if corner_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * corner_hz)
    return h_s / (h_s + rc)


@register("cascade")
class CascadeController(Controller):
    TABLE = CASCADE_PARAMS
    SIGNALS = ("e_course_rad", "rate_des_rad_s", "rate_tgt_rad_s", "rate_err_rad_s", "ff", "p", "i", "d",
               "steer", "limited")
    # Search bounds (edge units). The rate limit stays at ArduPilot's default (far above what this hull can
    # turn: about 14 deg/s at full rudder), the filters at their defaults; the tuner moves the gains and the
    # acceleration limit, which sets both the slew of the rate target and the stopping-distance limit.
    TUNABLES = (
        Tunable("ang_p", 0.1, 20.0),
        Tunable("acc_max_deg_s2", 1.0, 1000.0),
        Tunable("rat_ff", 0.05, 20.0),
        Tunable("rat_p", 0.01, 50.0),
        Tunable("rat_i", 0.001, 50.0),
        Tunable("rat_d", 0.0005, 5.0),
    )

    def _params_changed(self) -> None:
        p = self.p
        self._c = (p.ang_p, p.rat_max_rad_s, p.acc_max_rad_s2, p.rat_fltt_hz, p.rat_flte_hz, p.rat_fltd_hz,
                   p.rat_p, p.rat_i, p.rat_d, p.rat_ff, p.rat_imax, float(self.u_max_rad))

    def reset(self) -> None:
        super().reset()
        self._params_changed()

    def _state(self) -> tuple:
        return (self._rate_tgt, self._tgt_f, self._err_f, self._err_prev, self._d_f, self._i, self._limited,
                self._fresh, tuple(self._sig.values()))

    def _set_state(self, s: tuple) -> None:
        (self._rate_tgt, self._tgt_f, self._err_f, self._err_prev, self._d_f, self._i, self._limited,
         self._fresh, sig) = s
        self._sig = dict(zip(self.SIGNALS, sig))

    def _start(self, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> None:
        self._rate_des = 0.0
        self._set_state(kernel_start(self._c, course_rad, yaw_rate_rad_s, target_course_rad))

    def _advance(self, n: int, h: float, course: float, rate: float, target: float) -> None:
        self._set_state((self.advance_kernel or kernel_advance)(self._c, self._state(), n, h, course, rate, target))

    def _output(self, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> Command:
        rudder, _, _ = kernel_output(self._c, self._state(), course_rad, yaw_rate_rad_s, target_course_rad)
        return Command(rudder, dict(self._sig))

    def state_is_sane(self) -> bool:
        return kernel_sane(self._c, self._state())


# -- kernels (plain Python in the daemon, compiled by usv_mav.experiments.fastsim) ---------------------------------
# c = (ang_p, rat_max, acc_max, fltt, flte, fltd, kp, ki, kd, ff, imax, u_max)
# s = (r_tgt, tgt_f, err_f, err_prev, d_f, i, limited, fresh, signals)
def kernel_start(c, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> tuple:
    # As ArduPilot does on (re)start: filters reset, integrator zero, rate target = measured rate.
    s = (yaw_rate_rad_s, yaw_rate_rad_s, 0.0, 0.0, 0.0, 0.0, False, True, (0.0,) * 10)
    return kernel_advance(c, s, 1, 0.0, course_rad, yaw_rate_rad_s, target_course_rad)  # fill the signals


def kernel_advance(c, s: tuple, n: int, h: float, course: float, rate: float, target: float) -> tuple:
    """n internal steps of h: the angle loop once (held measurement), the limited rate target and rate PID."""
    ang_p, rmax, acc, fltt, flte, fltd, kp, ki, kd, ff, imax, _ = c
    r_tgt, tgt_f, err_f, err_prev, d_f, i_acc, limited, fresh, _ = s
    e = wrap_pi(target - course)
    # Outer loop: depends only on the held measurement, so once per call.
    r_des = ang_p * e
    if rmax > 0.0:
        r_des = max(-rmax, min(rmax, r_des))
    if acc > 0.0:
        stop = math.sqrt(2.0 * abs(e) * acc)
        r_des = max(-stop, min(stop, r_des))
    step = acc * h if acc > 0.0 else math.inf
    a_t, a_e, a_d = (_lp_alpha(fltt, h), _lp_alpha(flte, h), _lp_alpha(fltd, h))
    out = 0.0
    for _ in range(n):
        # Slew (acceleration) limit, then the rate limit, on the rate target.
        if r_des > r_tgt + step:
            r_tgt += step
        elif r_des < r_tgt - step:
            r_tgt -= step
        else:
            r_tgt = r_des
        if rmax > 0.0:
            r_tgt = max(-rmax, min(rmax, r_tgt))
        # Rate PID with filtered target, error and derivative.
        tgt_f += a_t * (r_tgt - tgt_f)
        err = tgt_f - rate
        if fresh:  # first sample after a reset: filters start on the signal, no derivative kick
            err_f = err
            err_prev = err
            fresh = False
        else:
            err_f += a_e * (err - err_f)
        if h > 0.0:
            d_f += a_d * ((err_f - err_prev) / h - d_f)
        err_prev = err_f
        # Integrator: frozen while the rudder is at its limit unless the step moves it toward zero.
        if ki > 0.0:
            di = ki * err_f * h
            if not limited or (i_acc > 0.0 and di < 0.0) or (i_acc < 0.0 and di > 0.0):
                i_acc += di
                i_acc = max(-imax, min(imax, i_acc))
        out = ff * tgt_f + kp * err_f + i_acc + kd * d_f
        limited = abs(out) >= 1.0
    sig = (e, r_des, r_tgt, err_f, ff * tgt_f, kp * err_f, i_acc, kd * d_f, out, 1.0 if limited else 0.0)
    return (r_tgt, tgt_f, err_f, err_prev, d_f, i_acc, limited, fresh, sig)


def kernel_output(c, s: tuple, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float):
    """(rudder = u_M clamp(steer, -1, 1), state, signals)."""
    steer = s[8][8]
    steer = max(-1.0, min(1.0, steer)) if math.isfinite(steer) else 0.0
    return steer * c[11], s, s[8]


def kernel_sane(c, s: tuple) -> bool:
    """Rate target, filters and integrator finite and bounded (else the autopilot resets and may fall back)."""
    for x in (s[0], s[1], s[2], s[4], s[5]):
        if not (math.isfinite(x) and abs(x) < 1e9):
            return False
    return True
