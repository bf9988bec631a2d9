"""The paper's variable bandwidth adaptive course keeping controller (Section 3), composed.

alpha_u = u_bar + u_lc - u_nn - u_dob - u_r          (Step 4 text: the virtual control law)
beta_u  from alpha_u through the shunting filter       (eq. 10)
rudder  = g(v) = u_M tanh(v / u_M)                     (eq. 12), v from the auxiliary system (26)-(28)

Internal states (radians inside): reference filter (z or p, q), observer (x2^, d^), network weights W^,
robust gain omega^, shunting output beta, auxiliary v and Nussbaum argument eps. They are integrated between
calls with a fixed internal step (forward Euler; the shunting filter exactly, being linear in beta for a held
alpha_u), the measurement held over the interval and the observer fed the rudder actually held on the boat.
With ``estimator`` on, the extended Kalman filter of usv_mav.control.estimator (course, yaw rate, disturbance
and their covariance) predicts over the interval and takes the call's measurement once, at its start.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..common.params import Param, ParamTable, deg
from ..common.units import wrap_pi
from . import estimator, observer, rbf, reference, robust, saturation, servo, shunting, tlc
from .base import Command, Controller, Tunable, register

BANDWIDTH_MODES = ("printed", "continuous")
REFERENCE_MODES = ("printed", "prefilter")
LYAPUNOV_MODES = ("frozen", "fixed")
LINEARIZE_MODES = ("measured", "nominal", "auto")
CUBIC_DAMPING_NOMINAL = 1.0  # auto: nominal where the cubic yaw damping at full-rudder turn exceeds the linear
ESTIMATORS = ("none", "kalman", "kalman_d")
# The values that turn the noise-aware changes of the bundled default off (docs/paper-fidelity.md sections 13-14):
# no Kalman filter, fixed noises, the table's disturbance walk, the measured course in the errors, no duty
# governor, the servo's lag as told (section 15); the default as it was before.
NOISE_AWARE_OFF = {"estimator": "none", "kf_adapt_tau_s": 0.0, "kf_d_walk_deg_s2": 1.24, "kf_course": False,
                   "duty_target_deg_s": 0.0, "servo_lag_adapt_s": 0.0}

VBAC_PARAMS = ParamTable("vbac", [
    Param("zeta", "VB_ZETA", 0.707, 0.05, 5.0, "-", "Damping of the desired closed loop (eq. 17; Section 5: 0.707)."),
    Param("wn_max_rad_s", "VB_WN_MAX", 0.5, 0.001, 20.0, "rad/s",
          "Bandwidth for large course errors (eq. 17 rule; paper: 0.5)."),
    Param("wn_min_rad_s", "VB_WN_MIN", 0.5 - math.pi / 18.0, 0.001, 20.0, "rad/s",
          "Bandwidth at zero error, continuous mode only (Remark 1)."),
    Param("wn_slope_per_s", "VB_WN_SLOPE", 1.0, 1e-6, 1e4, "1/s",
          "Slope of the printed bandwidth rule wn = wn_max - slope abs(e) (eq. 17 text: 1, unwritten: a rate, so the "
          "rule scales with the hull; printed mode only)."),
    deg("e_switch_deg", "VB_E_SW", 10.0, 0.1, 180.0, "deg",
        "Course error at which the bandwidth reaches wn_max (eq. 17 rule: pi/18)."),
    Param("bandwidth_mode", "VB_BW_MODE", "printed", kind="choice", choices=BANDWIDTH_MODES,
          doc="printed: wn = 0.5 - abs(e) below pi/18 as under eq. 17; continuous: Remark 1's intent."),
    Param("reference_mode", "VB_REF_MODE", "printed", kind="choice", choices=REFERENCE_MODES,
          doc="printed: x2d' = G1 x1_bar, x2d = G2 x1_bar, x1d = x1_bar; prefilter: all from 16/(s+4)^2."),
    Param("ref_wf_rad_s", "VB_REF_WF", 4.0, 0.001, 100.0, "rad/s", "Corner of G1, G2 and the pre-filter (paper: 4)."),
    Param("k1", "VB_DOB_K1", 1.0, 0.0, 1e4, "1/s", "Observer gain k1 (eq. 19; Section 5: 1)."),
    Param("k2", "VB_DOB_K2", 30.0, 0.0, 1e6, "1/s^2", "Observer gain k2 (eq. 19; Section 5: 30)."),
    Param("delta", "VB_DELTA", 0.3, 0.0, 10.0, "-",
          "Modelling-error bound the design assumes, in g5 = Delta T / K (eqs. 21, 23; Section 5: 0.3)."),
    Param("nn_gamma", "VB_NN_GAMMA", 1e-4, 0.0, 1e4, "-", "RBF adaptation gain Gamma (eq. 22; Section 5: 1e-4)."),
    Param("nn_kappa", "VB_NN_KAPPA", 0.01, 0.0, 1e9, "-", "RBF leakage kappa (eq. 22; Section 5: 0.01)."),
    Param("nn_x2_weight_s3", "VB_NN_X2W", 1.0, 0.0, 1e12, "s^3",
          "Weight of the observer error x2~ against Theta_3 in eq. (22) (the paper adds them with an unwritten 1 "
          "s^3: a time cubed, so it scales with the hull)."),
    Param("nn_n", "VB_NN_N", 7, 1, 64, "-", "Number of RBF centres (not in the paper).", kind="int"),
    deg("nn_span_deg_s", "VB_NN_SPAN", 20.0, 0.1, 500.0, "deg/s",
        "RBF centres spread over [-span, span] of yaw rate (not in the paper)."),
    deg("nn_width_deg_s", "VB_NN_WIDTH", 8.0, 0.01, 500.0, "deg/s", "RBF Gaussian width (not in the paper)."),
    Param("rb_gamma", "VB_RB_GAMMA", 0.2, 0.0, 1e4, "-", "Robust adaptation gain gamma (eq. 24; Section 5: 0.2)."),
    Param("rb_iota", "VB_RB_IOTA", 0.001, 0.0, 1e9, "-", "Robust leakage iota (eq. 24; Section 5: 0.001)."),
    Param("rb_width", "VB_RB_WIDTH", 0.05, 1e-6, 1e9, "-",
          "Smoothing width of sgn(Theta_2) as tanh(Theta_2/width) (eq. 23; not in the paper)."),
    Param("shunt_a", "VB_SH_A", 1.0, 1e-3, 1e5, "-", "Shunting decay A (eq. 10; Section 5: 1)."),
    Param("shunt_b0", "VB_SH_B0", 1.0, 0.0, 1e5, "-",
          "Constant part of B = D = b0 + f + g (eq. 10; Section 5: 1)."),
    deg("signal_unit_deg", "VB_SIG_UNIT", 57.29578, 1e-3, 1e6, "deg",
        "Unit in which the unit-dependent eqs. (10) and (28, eps') read rudder signals: 57.29578 = radians."),
    Param("aux_c", "VB_AUX_C", 100.0, 0.01, 1e4, "1/s", "Auxiliary system c (eq. 26; Section 5: 100)."),
    Param("aux_k_ue", "VB_AUX_KUE", 100.0, 0.0, 1e4, "1/s", "Auxiliary gain k_ue (eq. 28; Section 5: 100)."),
    Param("nu_lambda", "VB_NU_LAM", 0.4, 0.0, 1e9, "-", "Nussbaum adaptation lambda_eps (eq. 28; Section 5: 0.4)."),
    Param("nu_eps0", "VB_NU_EPS0", 1.8744, -100.0, 100.0, "-",
          "Initial Nussbaum argument eps0 (N(1.8744) = -1, so the rudder starts as g(v) = beta)."),
    Param("nu_freeze", "VB_NU_FREEZE", True, kind="bool",
          doc="Freeze eps while |beta| >= u_M, where e2 cannot vanish (repair, docs/paper-fidelity.md)."),
    Param("nu_eps_max", "VB_NU_EPSMAX", 50.0, 0.1, 1e4, "-",
          "Sanity bound on |eps|: past it the state counts as diverged."),
    Param("lyapunov_mode", "VB_P_MODE", "frozen", kind="choice", choices=LYAPUNOV_MODES,
          doc="P of Theta_2 (eq. 8): frozen = the pointwise solution for the current A_c(t) (P' neglected, the "
              "choice we made); fixed = the solution for the nominal A_c at wn_max, wn' = 0."),
    Param("lyap_q2_s2", "VB_P_Q2", 1.0, 1e-9, 1e9, "s^2",
          "Weight of the yaw-rate error in eq. (8)'s Q = diag(1, q2): the paper's Q = I is q2 = 1 s^2, unwritten; "
          "a time squared, so it scales with the hull."),
    Param("servo_aware", "VB_SERVO", False, kind="bool",
          doc="The observer and the adaptive laws see the rudder the servo model (the vehicle's rudder rate "
              "limit and lag) says the boat has, not the command; W, omega and eps stop integrating while the "
              "servo is rate-limited (not in the paper)."),
    Param("estimate_gains", "VB_EST", False, kind="bool",
          doc="The time-varying gains K(t), wn' and the yaw-rate error use the observer's x2^ instead of the "
              "raw measured yaw rate, and the observer's model term is evaluated on x2^ (not in the paper)."),
    Param("estimator", "VB_KF", "none", kind="choice", choices=ESTIMATORS,
          doc="none: the gains as estimate_gains says; kalman: K(t), wn', e12 and the RBF basis use the yaw rate "
              "of an extended Kalman filter on the Norrbin model with the servo (usv_mav.control.estimator), the "
              "observer runs as before; kalman_d: also u_dob from the filter's disturbance instead of d^ "
              "(not in the paper)."),
    Param("kf_course", "VB_KF_CRS", False, kind="bool",
          doc="With the filter on, the course errors (e11 and the bandwidth rule's) use its course too."),
    deg("kf_rate_walk_deg_s", "VB_KF_QR", 0.5, 1e-6, 1e3, "deg/s/sqrt(s)",
        "The filter's process noise on the yaw acceleration (unmodelled, white): its integral's RMS change per "
        "second, sqrt(q_r)."),
    deg("kf_d_walk_deg_s2", "VB_KF_QD", 1.24, 1e-6, 1e4, "deg/s^2/sqrt(s)",
        "The filter's disturbance random walk, sqrt(q_d): 1.24 changes as much over 1 s as `realistic`'s "
        "wind and waves (estimator.walk_sd_from_disturbance)."),
    deg("kf_course_noise_deg", "VB_KF_RC", 0.1, 1e-4, 45.0, "deg",
        "The filter's course measurement noise, RMS per sample (`realistic`: 0.1)."),
    deg("kf_rate_noise_deg_s", "VB_KF_RR", 0.3, 1e-4, 100.0, "deg/s",
        "The filter's yaw-rate measurement noise, RMS per sample (`realistic`: 0.3)."),
    Param("dob_wn_rad_s", "VB_DOB_WN", 0.0, 0.0, 1e3, "rad/s",
          "Observer bandwidth: k1 = 2 dob_zeta dob_wn, k2 = dob_wn^2 (0 = use k1 and k2 as given)."),
    Param("dob_zeta", "VB_DOB_ZETA", 0.7, 0.05, 5.0, "-", "Observer damping with dob_wn_rad_s."),
    Param("rb_layer_ratio", "VB_RB_LAYER", 0.0, 0.0, 10.0, "-",
          "Robust term's boundary layer tied to the servo bandwidth: its yaw-rate loop crosses over below this "
          "share of 1/lag (0 = rb_width alone, the paper's smoothed relay)."),
    Param("servo_rate_share", "VB_SRV_SHARE", 1.0, 0.05, 1.0, "-",
          "The servo model's rate limit as a share of the vehicle's VEH_RUD_RATE: below 1 plans for a steering "
          "gear slower than its datasheet (not in the paper; docs/paper-fidelity.md section 12)."),
    Param("rb_layer_rate", "VB_RB_LRATE", False, kind="bool",
          doc="The boundary layer's servo bandwidth counts the rudder's slew-rate limit as well as its lag: "
              "the time the robust term's full swing (g5 omega^, at most u_M) takes at the rate limit "
              "(not in the paper; docs/paper-fidelity.md section 11)."),
    Param("linearize_about", "VB_LIN", "measured", kind="choice", choices=LINEARIZE_MODES,
          doc="The yaw rate x2 in A(t) and K(t) (eqs. 5, 18): measured = the measured (or estimated) yaw rate; "
              "nominal = x2d, the nominal trajectory eq. (5) linearizes about; auto = nominal where the model's cubic "
              "damping at the full-rudder turn rate exceeds its linear damping, else measured (docs/paper-fidelity.md "
              "section 10)."),
    Param("bumpless", "VB_BUMPLESS", False, kind="bool",
          doc="A restart (a gap, a mode change, fresh data after a failsafe) starts from the rudder the boat "
              "has (v, beta and the servo model there, d^ balancing it) instead of from zero."),
    Param("kf_adapt_tau_s", "VB_KF_ADAPT", 0.0, 0.0, 1e5, "s",
          "The filter estimates its two measurement noises from its innovations (covariance matching) over about "
          "this long, starting from kf_course_noise_deg and kf_rate_noise_deg_s; 0 = fixed as given (not in the "
          "paper; docs/paper-fidelity.md section 13)."),
    deg("duty_target_deg_s", "VB_DUTY", 0.0, 0.0, 100.0, "deg/s",
        "Rudder duty governor: the mean rudder speed (travel per second, averaged over duty_tau_s) the "
        "controller holds itself to by slowing its command filter (the shunting filter's rate), the Kalman "
        "filter's disturbance estimate and its robust term when the sea or the sensor noise would make the rudder "
        "work harder; 0 = off (not in the paper; docs/paper-fidelity.md section 14)."),
    Param("duty_tau_s", "VB_DUTY_TAU", 20.0, 0.1, 1e5, "s",
          "Averaging time of the duty governor's rudder speed, and the time its filter scale takes to adapt."),
    Param("duty_min_scale", "VB_DUTY_MIN", 0.05, 0.001, 1.0, "-",
          "The duty governor's smallest scale: the command filter at this share of shunt_a, the disturbance "
          "walk at this share, the robust term's boundary layer this many times wider."),
    Param("duty_servo_exp", "VB_DUTY_SRV", 0.0, 0.0, 2.0, "-",
          "The duty governor also slows the servo model the controller plans with: its rate limit times s to "
          "this power (0 = the servo as told; docs/paper-fidelity.md section 14)."),
    Param("servo_lag_adapt_s", "VB_SRV_ADAPT", 0.0, 0.0, 1e5, "s",
          "The servo model's lag adapts to the steering gear's over about this long: the extra lag that "
          "decorrelates the disturbance estimate from the model's rudder rate (0 = the lag as told; not in the "
          "paper; docs/paper-fidelity.md section 15). Needs a told lag (VEH_RUD_LAG > 0)."),
    Param("servo_lag_max_ratio", "VB_SRV_LAGX", 10.0, 0.0, 100.0, "-",
          "The adapted extra lag is at most this many times the told lag."),
    Param("dt_internal_s", "VB_DT_INT", 0.001, 1e-5, 0.001, "s", "Fixed internal integration step (<= 1 ms)."),
    Param("max_gap_s", "VB_MAX_GAP", 1.0, 0.001, 60.0, "s",
          "Calls further apart than this restart the controller."),
], doc="Variable bandwidth adaptive TLC (the paper, Section 3). Presets vbac-paper and vbac set these.")


@register("vbac")
class VbacController(Controller):
    """TLC + variable bandwidth + DOB + RBF + robust term + shunting filter + tanh/aux/Nussbaum."""

    TABLE = VBAC_PARAMS
    SIGNALS = ("e_course_rad", "x1d_rad", "x2d_rad_s", "u_bar_rad", "u_lc_rad", "u_dob_rad", "u_nn_rad",
               "u_r_rad", "alpha_u_rad", "beta_rad", "v_rad", "e2_rad", "eps", "n_eps", "d_hat_rad_s2",
               "wn_rad_per_s", "omega_hat", "theta2", "servo_rad", "x1_kf_rad", "x2_kf_rad_s", "d_kf_rad_s2",
               "duty_rad_s", "duty_scale", "kf_course_noise_rad", "kf_rate_noise_rad_s", "servo_lag_s")
    # Search bounds for the tuner. On a real servo (rate limit, lag) the observer's damping matters most:
    # k1 = 1, k2 = 30 is a DOB with zeta = k1 / (2 sqrt k2) = 0.09 that limit-cycles with a 20 deg/s rudder,
    # so k1 and k2 span both well- and lightly-damped observers; rb_gamma lets the tuner weaken the robust
    # term (a near-relay when rb_width is small).
    TUNABLES = (
        Tunable("wn_max_rad_s", 0.1, 5.0),
        Tunable("zeta", 0.4, 2.0),
        Tunable("k1", 0.1, 100.0),
        Tunable("k2", 0.5, 5000.0),
        Tunable("rb_gamma", 1e-3, 10.0),
        Tunable("rb_width", 1e-4, 1.0),
        Tunable("shunt_a", 1.0, 1000.0),
        Tunable("rb_layer_ratio", 0.01, 3.0),
    )
    # With the Kalman filter's disturbance in the law (estimator kalman_d) the observer's k1 and k2 no longer
    # reach the rudder (d^ is only a signal); the filter's two process noises, which set how fast its yaw rate
    # and disturbance follow the measurements, take their place: the same number of tunables.
    TUNABLES_KALMAN_D = tuple(t for t in TUNABLES if t.key not in ("k1", "k2")) + (
        Tunable("kf_d_walk_deg_s2", 0.1, 20.0),
        Tunable("kf_rate_walk_deg_s", 0.02, 5.0),
    )

    # With the duty governor on, its target is a gain like the others.
    TUNABLE_DUTY = Tunable("duty_target_deg_s", 0.5, 20.0)

    @classmethod
    def tunables(cls, params) -> tuple[Tunable, ...]:
        base = cls.TUNABLES_KALMAN_D if params.estimator == "kalman_d" else cls.TUNABLES
        return base + (cls.TUNABLE_DUTY,) if params.duty_target_rad_s > 0.0 else base

    def _params_changed(self) -> None:
        p = self.p
        self._centres = rbf.centres(p.nn_n, p.nn_span_rad_s)
        if len(getattr(self, "_w", ())) != p.nn_n:
            self._w = [0.0] * p.nn_n
        self._su = p.signal_unit_rad
        self._printed_ref = p.reference_mode == "printed"
        self._printed_bw = p.bandwidth_mode == "printed"
        old = getattr(self, "_c", None)
        self._c = make_const(p, self.vehicle)
        if old is not None and self._c.kal and not old.kal and hasattr(self, "_kf"):
            self._kf = estimator.UNSET  # switched on live: the filter starts on the next measurement

    def reset(self) -> None:
        super().reset()
        self._w = []
        self._params_changed()

    # The laws live in the module-level kernels below (plain Python here; compiled by usv_mav.experiments.fastsim).
    def _state(self) -> tuple:
        return (self._z, self._p, self._q, self._x2_hat, self._d_hat, self._w, self._omega, self._beta, self._v,
                self._eps, self._held_rudder, self._sigt, self._servo, self._kf, self._duty, self._lng,
                self._cnu, self._srv)

    def _set_state(self, s: tuple) -> None:
        (self._z, self._p, self._q, self._x2_hat, self._d_hat, self._w, self._omega, self._beta, self._v,
         self._eps, self._held_rudder, self._sigt, self._servo, self._kf, self._duty, self._lng,
         self._cnu, self._srv) = s
        self._sig = dict(zip(self.SIGNALS, self._sigt))

    def _start(self, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> None:
        s = kernel_start(self._c, course_rad, yaw_rate_rad_s, target_course_rad)
        u0 = self.resume_rudder_rad
        if self.p.bumpless and u0 is not None and math.isfinite(u0):
            s = kernel_resume(self._c, s, u0, yaw_rate_rad_s)
        self._set_state(s)

    def _advance(self, n: int, h: float, x1: float, x2: float, tgt: float) -> None:
        self._set_state((self.advance_kernel or kernel_advance)(self._c, self._state(), n, h, x1, x2, tgt))

    def _output(self, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> Command:
        rudder, s, sig = kernel_output(self._c, self._state(), course_rad, yaw_rate_rad_s, target_course_rad)
        self._held_rudder = s[10]
        return Command(rudder, dict(self._sig))

    def state_is_sane(self) -> bool:
        return kernel_sane(self._c, self._state())


# -- kernels: the law, as pure functions of (constants, state) --------------------------------------------
# The daemon runs them as plain Python through VbacController; usv_mav.experiments.fastsim compiles the very same
# functions with numba for the in-process loop. Keep them to scalars, tuples and lists.

class VbacConst(NamedTuple):
    """The kernels' constants (internal units); a tuple, so numba compiles it (a ParamSet it cannot)."""

    K: float
    T: float
    al: float
    u_max: float
    zeta: float
    wn_max: float
    wn_min: float
    e_switch: float
    printed_bw: bool
    printed_ref: bool
    wf: float
    k1: float
    k2: float
    delta: float
    gam: float
    kap: float
    nn_n: int
    centres: tuple
    width: float
    rg: float
    ri: float
    rw: float
    su: float
    sh_a: float
    sh_b0: float
    c: float
    k_ue: float
    lam_eps: float
    freeze: bool
    eps0: float
    eps_max: float
    lyap_fixed: bool
    aware: bool
    est: bool
    lag: float
    rate_max: float
    layer_ratio: float
    lin_nominal: bool
    layer_rate: bool
    kal: bool
    kal_d: bool
    kf_course: bool
    kf_qr: float
    kf_qd: float
    kf_rc: float
    kf_rr: float
    duty: float
    duty_tau: float
    ln_duty_min: float
    duty_servo_exp: float
    kf_adapt: float
    srv_tau: float
    srv_extra_max: float
    wn_slope: float
    lyap_q2: float
    nn_x2w: float


def make_const(p, vehicle) -> VbacConst:
    """The kernels' constants from the parameter sets (internal units)."""
    return VbacConst(
        float(vehicle.K_per_s), float(vehicle.T_s), float(vehicle.alpha_s2_rad2), float(vehicle.rudder_max_rad),
        p.zeta, p.wn_max_rad_s, p.wn_min_rad_s, p.e_switch_rad, p.bandwidth_mode == "printed",
        p.reference_mode == "printed", p.ref_wf_rad_s, *dob_gains(p), p.delta, p.nn_gamma, p.nn_kappa, int(p.nn_n),
        tuple(rbf.centres(p.nn_n, p.nn_span_rad_s)), p.nn_width_rad_s, p.rb_gamma, p.rb_iota, p.rb_width,
        p.signal_unit_rad, p.shunt_a, p.shunt_b0, p.aux_c, p.aux_k_ue, p.nu_lambda, bool(p.nu_freeze), p.nu_eps0,
        p.nu_eps_max, p.lyapunov_mode == "fixed", bool(p.servo_aware), bool(p.estimate_gains),
        float(vehicle.rudder_lag_s), float(vehicle.rudder_rate_max_rad_s) * p.servo_rate_share, p.rb_layer_ratio,
        linearize_nominal(p.linearize_about, vehicle), bool(p.rb_layer_rate),
        p.estimator != "none", p.estimator == "kalman_d", bool(p.kf_course),
        estimator.noise_psd(p.kf_rate_walk_rad_s), estimator.noise_psd(p.kf_d_walk_rad_s2),
        p.kf_course_noise_rad * p.kf_course_noise_rad, p.kf_rate_noise_rad_s * p.kf_rate_noise_rad_s,
        p.duty_target_rad_s, p.duty_tau_s, math.log(p.duty_min_scale), p.duty_servo_exp,
        p.kf_adapt_tau_s, p.servo_lag_adapt_s if p.servo_aware and vehicle.rudder_lag_s > 0.0 else 0.0,
        p.servo_lag_max_ratio * float(vehicle.rudder_lag_s), p.wn_slope_per_s, p.lyap_q2_s2, p.nn_x2_weight_s3)


def linearize_nominal(mode: str, vehicle) -> bool:
    """Whether K(t) (eq. 18) is evaluated at x2d: ``nominal``, or ``auto`` on a hull whose cubic damping at the
    full-rudder turn rate is at least its linear damping (tlc.cubic_damping_share >= 1)."""
    if mode == "auto":
        return tlc.cubic_damping_share(float(vehicle.K_per_s), float(vehicle.alpha_s2_rad2),
                                       float(vehicle.rudder_max_rad)) >= CUBIC_DAMPING_NOMINAL
    return mode == "nominal"


def dob_gains(p) -> tuple[float, float]:
    """(k1, k2) of the observer (19): from its bandwidth and damping when dob_wn_rad_s > 0, else as given."""
    if p.dob_wn_rad_s > 0.0:
        return observer.gains_from_bandwidth(p.dob_wn_rad_s, p.dob_zeta)
    return p.k1, p.k2


def duty_governor_step(duty_rad_s: float, ln_scale: float, travel_rad: float, h_s: float, target_rad_s: float,
                       tau_s: float, ln_min: float) -> tuple[float, float]:
    """One step h of the rudder duty governor (not in the paper; docs/paper-fidelity.md section 14).

    duty' = (|u_s'| - duty) / tau: the rudder's mean speed over the last tau (an exponential average of the
    servo model's travel), and (ln s)' = (1 - duty / target) / tau, held within [ln s_min, 0]. The kernel uses s
    for the next call: the command filter's rate s shunt_a (and b0), the Kalman filter's disturbance walk s q_d
    (its PSD s^2), the robust term's boundary layer divided by s; all slow while the rudder works harder than the
    target and come back to the design's when it does not. An integral law on the log of the scale, as the
    "automatic sea state" settings of commercial autopilots adapt their response to the rudder activity the
    sea causes (van Amerongen 1984, Adaptive steering of ships: a model reference approach, Automatica 20(1),
    on adapting a ship autopilot to the sea; Fossen 2011, Handbook of Marine Craft Hydrodynamics and Motion
    Control, on wave filtering in heading autopilots)."""
    duty_rad_s += (travel_rad - h_s * duty_rad_s) / tau_s
    ln_scale += h_s * (1.0 - duty_rad_s / target_rad_s) / tau_s
    if ln_scale > 0.0:
        ln_scale = 0.0
    elif ln_scale < ln_min:
        ln_scale = ln_min
    return duty_rad_s, ln_scale


def kernel_start(c, x1: float, x2: float, tgt: float) -> tuple:
    """Initial state (reference filters on the measurement, estimates zero, the Kalman filter on the
    measurement), signals filled."""
    sig = (0.0,) * 27
    kf = estimator.start(x1, x2, 0.0, c.kf_rc, c.kf_rr, estimator.D0_SIGMA_RAD_S2)
    cnu = (2.0 * c.kf_rc, 2.0 * c.kf_rr, c.kf_rc, c.kf_rr)  # innovation variances P- + R, R^ as told
    s = (x1, x1, 0.0, x2, 0.0, [0.0] * c.nn_n, 0.0, 0.0, 0.0, c.eps0, 0.0, sig, 0.0, kf, 0.0, 0.0, cnu,
         servo.UNSET_SRV)
    return kernel_advance(c, s, 1, 0.0, x1, x2, tgt)


def kernel_resume(c, s: tuple, u0: float, x2: float) -> tuple:
    """A bumpless start: v, beta, the held rudder and the servo model at the rudder the boat has, u0 (inside
    the tanh's range), and d^ (and the Kalman filter's d) at the disturbance u0 balances in a steady turn
    (observer.resume_disturbance)."""
    lim = 0.999 * c.u_max
    u = lim if u0 > lim else (-lim if u0 < -lim else u0)
    v = c.u_max * math.atanh(u / c.u_max)
    dh = observer.resume_disturbance(x2, u, c.K, c.T, c.al)
    return (s[0], s[1], s[2], s[3], dh, s[5], s[6], u, v, s[9], u, s[11], u, estimator.resume(s[13], x2, dh),
            s[14], s[15], s[16], s[17])


def kernel_output(c, s: tuple, x1: float, x2: float, tgt: float):
    """(rudder, state with the rudder now held, signals)."""
    rudder = saturation.g_tanh(s[8], c.u_max)
    if not math.isfinite(rudder):
        rudder = 0.0
    return rudder, (s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], rudder, s[11], s[12], s[13], s[14],
                    s[15], s[16], s[17]), s[11]


def kernel_advance(c, s: tuple, n: int, h: float, x1: float, x2: float, tgt: float) -> tuple:
    """n internal steps of h with the measurement (x1, x2) held; returns the new state."""
    z, pf, q, x2h, dh, w, om, beta, vv, eps, u_held, _, us, kf, duty, lng, cnu, srv = s
    K, T, al = c.K, c.T, c.al
    u_max = c.u_max
    aware, est, kal = c.aware, c.est, c.kal
    us_entry = us
    if c.srv_tau > 0.0 and n:  # the servo model's lag adapted to the gear's (section 15)
        srv = servo.lag_adaptation_step(srv, kf[2] if kal else dh, n * h, c.srv_tau, K, T, c.srv_extra_max)
    lag_a, rate_step = servo.servo_constants(c.lag + srv[0], c.rate_max, h)
    x1c = x1  # the course the errors are built on
    governed = c.duty > 0.0
    sh_scale = math.exp(lng)  # the duty governor's scale (1 while it is off: ln s stays 0)
    if c.duty_servo_exp > 0.0:  # ... and the servo it plans with (section 14)
        rate_step *= math.exp(c.duty_servo_exp * lng)
    q_d = c.kf_qd * (sh_scale * sh_scale)  # the governor slows the disturbance estimate with the command filter
    if kal and kf[3] > 0.0 and c.kf_adapt > 0.0:  # the filter, its noises matched to its innovations
        kf, cnu = estimator.step_matched(kf, cnu, us, u_held, n, h, aware, lag_a, rate_step, K, T, al, c.kf_qr, q_d,
                                         x1, x2, c.kf_adapt)
    elif kal and kf[3] > 0.0:  # the Kalman filter: predict over the interval with the servo model, one update
        kf = estimator.step(kf, us, u_held, n, h, aware, lag_a, rate_step, K, T, al, c.kf_qr, q_d, x1, x2,
                            c.kf_rc, c.kf_rr)
    elif kal:  # switched on live (estimator.UNSET): start on this measurement, d at the observer's
        kf = estimator.start(x1, x2, dh, c.kf_rc, c.kf_rr, estimator.D0_SIGMA_RAD_S2)
    if kal and c.kf_course:
        x1c = kf[0]
    # Quantities that depend only on the (held) measurement: once per call.
    e_bw = wrap_pi(x1c - tgt)
    x2g = kf[1] if kal else (x2h if est else x2)  # the yaw rate the time-varying gains are built on
    d_ff = kf[2] if c.kal_d else 0.0  # the filter's disturbance for u_dob with kalman_d
    if c.printed_bw:
        wn, wn_dot = tlc.bandwidth_printed(e_bw, x2g, c.wn_max, c.e_switch, c.wn_slope)
    else:
        wn, wn_dot = tlc.bandwidth_continuous(e_bw, x2g, c.wn_max, c.wn_min, c.e_switch)
    a_cl, b_cl = tlc.closed_loop_coefficients(wn, wn_dot, c.zeta)
    k_row = tlc.feedback_gains(wn, wn_dot, c.zeta, x2g, K, T, al)
    if c.lyap_fixed:  # P of the nominal closed loop at wn_max (docs/paper-fidelity.md section 7)
        a0, b0 = tlc.closed_loop_coefficients(c.wn_max, 0.0, c.zeta)
        _, p12, p22 = tlc.lyapunov_p(a0, b0, c.lyap_q2)
    else:  # the frozen-time solution for the current A_c(t)
        _, p12, p22 = tlc.lyapunov_p(a_cl, max(b_cl, 0.05 * wn), c.lyap_q2)
    hb = rbf.gaussian_basis(x2g, c.centres, c.width)
    delta = c.delta
    g5 = delta * T / K
    g4 = T / K
    wf = c.wf
    su = c.su
    sh_a, sh_b0 = c.sh_a * sh_scale, c.sh_b0 * sh_scale
    cc, k_ue, lam_eps = c.c, c.k_ue, c.lam_eps
    freeze = c.freeze
    lin_nominal = c.lin_nominal
    k1, k2 = c.k1, c.k2
    gam, kap = c.gam, c.kap
    rg, ri = c.rg, c.ri
    tau_servo = c.lag
    if c.layer_rate:  # the time the robust term's full swing takes at the servo's rate limit
        swing = g5 * abs(om)
        tau_servo = robust.servo_time_constant(c.lag, c.rate_max, swing if swing < u_max else u_max)
    rw = robust.boundary_layer_width(c.rw, om, p22, delta, K, T, tau_servo, c.layer_ratio) / sh_scale
    limited = hit_limit = False
    printed_ref = c.printed_ref
    decay = 1.0 - h * gam * kap
    hh = rbf.dot(hb, hb)
    wh = rbf.dot(w, hb)
    g_acc = 0.0
    x1d = x2d = u_bar = u_lc = th2 = u_dob = u_nn = u_r = alpha_u = e2 = 0.0
    for _ in range(n):
        # Reference (eq. 16 text).
        x2d_dot = reference.prefilter_accel(pf, q, tgt, wf)
        if printed_ref:
            x1d = tgt
            x2d = reference.g2_output(z, tgt, wf)
        else:
            x1d, x2d = pf, q
        e11 = wrap_pi(x1c - x1d)
        e12 = (x2g if kal else (x2h if est else x2)) - x2d
        if lin_nominal:  # A(t) at the nominal trajectory, as eq. (5) defines it
            k_row = tlc.feedback_gains(wn, wn_dot, c.zeta, x2d, K, T, al)
        # TLC (16), (17)-(18).
        u_bar = tlc.nominal_control(x2d, x2d_dot, K, T, al)
        u_lc = tlc.feedback_control(k_row, e11, e12)
        th2 = tlc.theta2(p12, p22, e11, e12)
        # Compensators (20), (21), (23).
        u_dob = g4 * (d_ff if c.kal_d else dh)
        u_nn = g5 * wh
        u_r = g5 * om * robust.smooth_sign(th2, rw)
        alpha_u = u_bar + u_lc - u_nn - u_dob - u_r
        # Shunting filter (10), read in its unit.
        lam, beq = shunting.shunting_rate_and_target(alpha_u / su, sh_a, sh_b0)
        beta_dot = -lam * (beta / su - beq) * su
        # Saturation (12), auxiliary system (26)-(28).
        gv = saturation.g_tanh(vv, u_max)
        e2 = gv - beta
        vs = saturation.g_slope(vv, u_max)
        w_bar = saturation.aux_w_bar(e2, vv, vs, beta_dot, k_ue, cc)
        us_before = us
        if aware:  # the servo model: the rudder the boat has, and whether the servo is on its rate limit
            us, limited = servo.servo_step(us, u_held, lag_a, rate_step)
            hit_limit = hit_limit or limited
        else:
            us = u_held
        if governed:
            duty, lng = duty_governor_step(duty, lng, abs(us - us_before), h, c.duty, c.duty_tau, c.ln_duty_min)
        v_dot, eps_dot = saturation.aux_derivatives(vv, w_bar, e2, eps, cc, lam_eps,
                                                    (freeze and abs(beta) >= u_max) or limited)
        eps_dot /= su * su  # eps' = lambda w_bar e2 with w_bar, e2 read in the signal unit
        # Observer (19) with the rudder the boat has, adaptive laws (22), (24) (still while rate-limited).
        if est:
            x2h_dot, dh_dot = observer.observer_derivatives_on_estimate(x2h, dh, x2, us, k1, k2, K, T, al)
        else:
            x2h_dot, dh_dot = observer.observer_derivatives(x2h, dh, x2, us, k1, k2, K, T, al)
        x2_tilde = x2 - x2h
        drive = 0.0 if limited else rbf.weight_drive(delta * th2, c.nn_x2w * x2_tilde, gam)  # eq. (22), scalar form
        g_acc = decay * g_acc + h * drive
        wh = decay * wh + h * drive * hh
        if not limited:
            om += h * robust.robust_gain_derivative(om, th2, rg, ri)
        # Euler step (shunting exact).
        if printed_ref:
            z = reference.g2_first_order_step(z, tgt, wf, h)
        pf, q = pf + h * q, q + h * x2d_dot
        x2h += h * x2h_dot
        dh += h * dh_dot
        beta = shunting.shunting_step(beta / su, alpha_u / su, sh_a, sh_b0, h) * su
        vv += h * v_dot
        eps += h * eps_dot
    if n and h > 0.0:
        w = rbf.decayed_weights(w, hb, decay ** float(n), g_acc)  # float: CPython and numba both call pow()
    sig = (e_bw, x1d, x2d, u_bar, u_lc, u_dob, u_nn, u_r, alpha_u, beta, vv, e2, eps, saturation.nussbaum(eps), dh,
           wn, om, th2, us, kf[0], kf[1], kf[2], duty, math.exp(lng), math.sqrt(cnu[2]), math.sqrt(cnu[3]),
           c.lag + srv[0])
    if c.srv_tau > 0.0 and n:
        srv = servo.lag_regressor(srv, us_entry, us, n * h, K, T, hit_limit)
    return (z, pf, q, x2h, dh, w, om, beta, vv, eps, u_held, sig, us, kf, duty, lng, cnu, srv)


def kernel_sane(c, s: tuple) -> bool:
    """v, eps, omega^, beta, d^, x2^ and W^ finite; |eps| <= nu_eps_max, |omega^| and |W^| below 1e6; the
    Kalman filter's state finite and its covariance positive definite (else the autopilot resets the controller
    and may fall back)."""
    z, pf, q, x2h, dh, w, om, beta, vv, eps, u_held, _, us, kf, duty, lng, cnu, srv = s
    if c.kal and not estimator.is_sane(kf):  # off, the filter keeps its (sane) start
        return False
    for x in (vv, eps, om, beta, dh, x2h, us, duty, lng, cnu[0], cnu[1], cnu[2], cnu[3]) + srv:
        if not math.isfinite(x):
            return False
    w_max = 0.0
    for j in range(len(w)):
        if not math.isfinite(w[j]):
            return False
        w_max = max(w_max, abs(w[j]))
    return abs(eps) <= c.eps_max and abs(om) < 1e6 and w_max < 1e6
