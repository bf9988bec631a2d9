"""Extended Kalman filter on the Norrbin model with the servo: course, yaw rate and lumped disturbance.

Not in the paper (its gains are built on the raw measured yaw rate). The model is the plant's eq. (1) in the
observer's form (observer.py, eq. 19), with the lumped disturbance d (wind, waves and the modelling error
Delta f2(x), as d^ of the disturbance observer) a random walk:

    psi' = r
    r'   = f2(r) + (K/T) u + d + w_r,     f2(r) = -(r + alpha r^3) / T
    d'   = w_d

with u the rudder the boat has (the servo model's ``us`` when the controller is servo-aware, else the command
held), w_r and w_d white with power spectral densities q_r [rad^2/s^3] and q_d [rad^2/s^5]. Measurements,
once per call: the course psi_m [rad] (wrapped) and the yaw rate r_m [rad/s], white with variances
R_psi [rad^2] and R_r [rad^2/s^2] per sample. The filter is the hybrid ("continuous-discrete") EKF:
the mean is integrated over the internal steps with the servo model, the covariance once per call through
the exact transition matrix of the model linearised at the current estimate, and one measurement update at
the call (Fossen 2011, Handbook of Marine Craft Hydrodynamics and Motion Control, ch. 11.3, Kalman filter
design, its heading-autopilot filter with a bias state; Simon 2006, Optimal State Estimation, sec. 13.2, the
hybrid extended Kalman filter, and sec. 5.1 for the Joseph form of the update).

The filter state is one flat tuple ``kf = (psi, r, d, p11, p12, p13, p22, p23, p33)`` (radians, rad/s,
rad/s^2; the symmetric covariance P by its upper triangle, so it is symmetric by construction), scalars
only, so that numba compiles it with the other kernels (usv_mav.autopilot.jit). Powers are written as
products (x * x, x * x * x), the same IEEE operations in CPython and numba (see usv_mav.experiments.fastsim).
"""

from __future__ import annotations

import math

from ..common.units import wrap_pi
from . import servo

# Below |a dt| of this [-] the transition matrix uses its series (the closed form cancels).
SERIES_BELOW = 1e-5
# Standard deviation of the disturbance at a start [rad/s^2]: 5 deg/s^2, above the bundled scenarios' wind,
# waves and modelling error (realistic: RMS about 1.8 deg/s^2), so the first updates learn it quickly.
D0_SIGMA_RAD_S2 = math.radians(5.0)
# The smallest noise variances the covariance matching may estimate (0.002 deg, 0.005 deg/s RMS): below the
# float32 resolution of a MAVLink ATTITUDE angle near pi (about 1.4e-5 deg) by far, above nothing.
R_FLOOR_COURSE_RAD2 = math.radians(0.002) ** 2
R_FLOOR_RATE_RAD2_S2 = math.radians(0.005) ** 2
# Innovations beyond this many of their running RMS count as this many in the covariance matching.
OUTLIER_SIGMAS = 3.0
# A filter not started (no covariance): the controller starts it on the next measurement.
UNSET = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def start(course_rad: float, yaw_rate_rad_s: float, d_rad_s2: float, r_course_rad2: float,
          r_rate_rad2_s2: float, sd_d_rad_s2: float) -> tuple:
    """The filter started on a measurement: x0 = (psi_m, r_m, d0), P0 = diag(R_psi, R_r, sd_d^2)
    (Simon 2006, sec. 5.1: x0 = E[x0], P0 its covariance)."""
    return (course_rad, yaw_rate_rad_s, d_rad_s2, r_course_rad2, 0.0, 0.0, r_rate_rad2_s2, 0.0,
            sd_d_rad_s2 * sd_d_rad_s2)


def rate_jacobian(r_rad_s: float, T_s: float, alpha_s2_rad2: float) -> float:
    """a = d r' / d r = -(1 + 3 alpha r^2) / T [1/s], the only state-dependent entry of the Jacobian
    F = [[0, 1, 0], [0, a, 1], [0, 0, 0]] of the model (Simon 2006, sec. 13.2)."""
    return -(1.0 + 3.0 * alpha_s2_rad2 * r_rad_s * r_rad_s) / T_s


def transition(a_per_s: float, dt_s: float) -> tuple[float, float, float, float]:
    """(phi12, phi13, phi22, phi23) of Phi = exp(F dt) = [[1, phi12, phi13], [0, phi22, phi23], [0, 0, 1]]:
    phi22 = e^{a dt}, phi12 = phi23 = (e^{a dt} - 1) / a [s], phi13 = (phi12 - dt) / a [s^2]
    (the closed form of the matrix exponential for this F; its series below |a dt| = SERIES_BELOW)."""
    x = a_per_s * dt_s
    if abs(x) < SERIES_BELOW:
        p12 = dt_s * (1.0 + 0.5 * x)
        p13 = 0.5 * dt_s * dt_s * (1.0 + x / 3.0)
        return p12, p13, 1.0 + x, p12
    em1 = math.expm1(x)
    p12 = em1 / a_per_s
    return p12, (p12 - dt_s) / a_per_s, 1.0 + em1, p12


def process_noise(phi12: float, phi13: float, phi22: float, phi23: float, q_r_rad2_s3: float,
                  q_d_rad2_s5: float, dt_s: float) -> tuple:
    """Q_d = (Phi Q Phi^T + Q) dt / 2, Q = diag(0, q_r, q_d): the trapezoidal rule for the integral
    int_0^dt Phi(s) Q Phi(s)^T ds (Simon 2006, sec. 8.1 on discretising the process noise); positive
    semi-definite by construction. Returns its upper triangle (q11, q12, q13, q22, q23, q33)."""
    hd = 0.5 * dt_s
    # Phi Q Phi^T = q_r c2 c2^T + q_d c3 c3^T, c2 = (phi12, phi22, 0), c3 = (phi13, phi23, 1) (Phi's columns)
    return (hd * (q_r_rad2_s3 * phi12 * phi12 + q_d_rad2_s5 * phi13 * phi13),
            hd * (q_r_rad2_s3 * phi12 * phi22 + q_d_rad2_s5 * phi13 * phi23),
            hd * (q_d_rad2_s5 * phi13),
            hd * (q_r_rad2_s3 * phi22 * phi22 + q_d_rad2_s5 * phi23 * phi23 + q_r_rad2_s3),
            hd * (q_d_rad2_s5 * phi23),
            hd * (q_d_rad2_s5 + q_d_rad2_s5))


def propagate_covariance(p: tuple, phi12: float, phi13: float, phi22: float, phi23: float, qd: tuple) -> tuple:
    """P- = Phi P Phi^T + Q_d (Simon 2006, eq. of the time update, sec. 5.1 / 13.2), for the upper triangle
    p = (p11, p12, p13, p22, p23, p33) and Phi of :func:`transition`."""
    p11, p12, p13, p22, p23, p33 = p
    # A = Phi P, rows: A1 = P1 + phi12 P2 + phi13 P3, A2 = phi22 P2 + phi23 P3, A3 = P3 (A2's first entry is
    # not needed: P- is symmetric)
    a11 = p11 + phi12 * p12 + phi13 * p13
    a12 = p12 + phi12 * p22 + phi13 * p23
    a13 = p13 + phi12 * p23 + phi13 * p33
    a22 = phi22 * p22 + phi23 * p23
    a23 = phi22 * p23 + phi23 * p33
    # (A Phi^T)_ij = A_i . Phi_j, Phi_1 = (1, phi12, phi13), Phi_2 = (0, phi22, phi23), Phi_3 = (0, 0, 1)
    return (a11 + phi12 * a12 + phi13 * a13 + qd[0],
            phi22 * a12 + phi23 * a13 + qd[1],
            a13 + qd[2],
            phi22 * a22 + phi23 * a23 + qd[3],
            a23 + qd[4],
            p33 + qd[5])


def mean_step(psi_rad: float, r_rad_s: float, d_rad_s2: float, rudder_rad: float, h_s: float, K_per_s: float,
              T_s: float, alpha_s2_rad2: float) -> tuple[float, float]:
    """One forward-Euler step h of the model's mean: psi += h r, r += h (f2(r) + (K/T) u + d) (eq. 1 in the
    observer's form; d is a random walk, so its mean is held)."""
    f2 = -(r_rad_s + alpha_s2_rad2 * (r_rad_s * r_rad_s * r_rad_s)) / T_s  # products: no pow() in the loop
    return psi_rad + h_s * r_rad_s, r_rad_s + h_s * (f2 + (K_per_s / T_s) * rudder_rad + d_rad_s2)


def predict(kf: tuple, us_rad: float, command_rad: float, n: int, h_s: float, aware: bool, lag_a: float,
            rate_step_rad: float, K_per_s: float, T_s: float, alpha_s2_rad2: float, q_r_rad2_s3: float,
            q_d_rad2_s5: float) -> tuple:
    """Time update over n internal steps of h with the command held: the mean by :func:`mean_step`, the
    rudder by the servo model (servo.servo_step from ``us_rad``, the rudder the boat has at the start) when
    ``aware``, else the command; the covariance once over n h, Phi linearised at the estimate at the start
    (the hybrid EKF, Simon 2006, sec. 13.2; Fossen 2011, ch. 11.3)."""
    psi, r, d = kf[0], kf[1], kf[2]
    dt = n * h_s
    a = rate_jacobian(r, T_s, alpha_s2_rad2)
    us = us_rad
    for _ in range(n):
        if aware:
            us, _lim = servo.servo_step(us, command_rad, lag_a, rate_step_rad)
        else:
            us = command_rad
        psi, r = mean_step(psi, r, d, us, h_s, K_per_s, T_s, alpha_s2_rad2)
    phi12, phi13, phi22, phi23 = transition(a, dt)
    qd = process_noise(phi12, phi13, phi22, phi23, q_r_rad2_s3, q_d_rad2_s5, dt)
    p = propagate_covariance((kf[3], kf[4], kf[5], kf[6], kf[7], kf[8]), phi12, phi13, phi22, phi23, qd)
    return (wrap_pi(psi), r, d, p[0], p[1], p[2], p[3], p[4], p[5])


def update(kf: tuple, course_rad: float, yaw_rate_rad_s: float, r_course_rad2: float, r_rate_rad2_s2: float
           ) -> tuple:
    """Measurement update with y = (psi_m, r_m), H = [[1, 0, 0], [0, 1, 0]], R = diag(R_psi, R_r):
    nu = (wrap_pi(psi_m - psi-), r_m - r-), S = H P- H^T + R, K = P- H^T S^-1, x+ = x- + K nu and the Joseph
    form P+ = (I - K H) P- (I - K H)^T + K R K^T, which keeps P symmetric positive definite in floating point
    (Simon 2006, sec. 5.1; Fossen 2011, ch. 11.3). The course innovation is wrapped: the course is an angle."""
    psi, r, d, p11, p12, p13, p22, p23, p33 = kf
    n1, n2 = innovations(kf, course_rad, yaw_rate_rad_s)
    s11 = p11 + r_course_rad2
    s22 = p22 + r_rate_rad2_s2
    det = s11 * s22 - p12 * p12
    i11, i12, i22 = s22 / det, -p12 / det, s11 / det
    # K = [P_:1 P_:2] S^-1 (3 x 2)
    k11, k12 = p11 * i11 + p12 * i12, p11 * i12 + p12 * i22
    k21, k22 = p12 * i11 + p22 * i12, p12 * i12 + p22 * i22
    k31, k32 = p13 * i11 + p23 * i12, p13 * i12 + p23 * i22
    # M = I - K H = [[1 - k11, -k12, 0], [-k21, 1 - k22, 0], [-k31, -k32, 1]]
    m11, m12, m21, m22, m31, m32 = 1.0 - k11, -k12, -k21, 1.0 - k22, -k31, -k32
    # B = M P (rows), then P+ = B M^T + K R K^T (upper triangle)
    b11 = m11 * p11 + m12 * p12
    b12 = m11 * p12 + m12 * p22
    b13 = m11 * p13 + m12 * p23
    b21 = m21 * p11 + m22 * p12
    b22 = m21 * p12 + m22 * p22
    b23 = m21 * p13 + m22 * p23
    b31 = m31 * p11 + m32 * p12 + p13
    b32 = m31 * p12 + m32 * p22 + p23
    b33 = m31 * p13 + m32 * p23 + p33
    rc, rr = r_course_rad2, r_rate_rad2_s2
    q11 = b11 * m11 + b12 * m12 + (k11 * k11 * rc + k12 * k12 * rr)
    q12 = b11 * m21 + b12 * m22 + (k11 * k21 * rc + k12 * k22 * rr)
    q13 = b11 * m31 + b12 * m32 + b13 + (k11 * k31 * rc + k12 * k32 * rr)
    q22 = b21 * m21 + b22 * m22 + (k21 * k21 * rc + k22 * k22 * rr)
    q23 = b21 * m31 + b22 * m32 + b23 + (k21 * k31 * rc + k22 * k32 * rr)
    q33 = b31 * m31 + b32 * m32 + b33 + (k31 * k31 * rc + k32 * k32 * rr)
    return (wrap_pi(psi + k11 * n1 + k12 * n2), r + k21 * n1 + k22 * n2, d + k31 * n1 + k32 * n2,
            q11, q12, q13, q22, q23, q33)


def step(kf: tuple, us_rad: float, command_rad: float, n: int, h_s: float, aware: bool, lag_a: float,
         rate_step_rad: float, K_per_s: float, T_s: float, alpha_s2_rad2: float, q_r_rad2_s3: float,
         q_d_rad2_s5: float, course_rad: float, yaw_rate_rad_s: float, r_course_rad2: float,
         r_rate_rad2_s2: float) -> tuple:
    """One call: :func:`predict` over n h, then one :func:`update` with the call's measurement (n h = 0: the
    same sample again, nothing new: the filter is returned unchanged)."""
    if n <= 0 or not h_s > 0.0:
        return kf
    kf = predict(kf, us_rad, command_rad, n, h_s, aware, lag_a, rate_step_rad, K_per_s, T_s, alpha_s2_rad2,
                 q_r_rad2_s3, q_d_rad2_s5)
    return update(kf, course_rad, yaw_rate_rad_s, r_course_rad2, r_rate_rad2_s2)


def innovations(kf: tuple, course_rad: float, yaw_rate_rad_s: float) -> tuple[float, float]:
    """(nu_psi, nu_r) = (wrap_pi(psi_m - psi-), r_m - r-), the innovations :func:`update` corrects by."""
    return wrap_pi(course_rad - kf[0]), yaw_rate_rad_s - kf[1]


def matched_noise(c_nu: float, nu: float, p_pred: float, weight: float, floor: float) -> tuple[float, float]:
    """Covariance matching of one measurement channel: (the innovation's running variance, the noise variance
    R^ it implies).

    With H = I on the channel the innovation's variance is P- + R (Simon 2006, sec. 10.2; Mehra 1972, IEEE
    Trans. Automatic Control 17(5), Approaches to adaptive filtering, the covariance-matching method), so
    R^ = C_nu - P-, with C_nu the exponential average of nu^2 (weight per sample, Myers and Tapley 1976, IEEE
    Trans. Automatic Control 21(4), Adaptive sequential estimation with unknown noise statistics), held at or
    above ``floor``: a filter told the sensors are exact would divide by nothing. nu^2 is clipped at
    OUTLIER_SIGMAS^2 times C_nu, so a single outlier cannot blow R^ up (a Huber-type bound; the vetting of
    usv_mav.autopilot.vetting drops the gross ones before the filter), while a real rise of the noise still
    raises C_nu geometrically, by up to that factor times the weight per sample."""
    nu2 = nu * nu
    cap = OUTLIER_SIGMAS * OUTLIER_SIGMAS * c_nu
    c_nu += weight * ((nu2 if nu2 < cap else cap) - c_nu)
    r = c_nu - p_pred
    return c_nu, (r if r > floor else floor)


def step_matched(kf: tuple, cnu: tuple, us_rad: float, command_rad: float, n: int, h_s: float, aware: bool,
                 lag_a: float, rate_step_rad: float, K_per_s: float, T_s: float, alpha_s2_rad2: float,
                 q_r_rad2_s3: float, q_d_rad2_s5: float, course_rad: float, yaw_rate_rad_s: float,
                 tau_s: float) -> tuple[tuple, tuple]:
    """:func:`step` with the measurement noises matched to the innovations over about ``tau_s``:
    (filter, cnu) with cnu = (C_nu course, C_nu rate, R^ course, R^ rate), the update using the new R^
    (:func:`matched_noise`). n h = 0: both returned unchanged."""
    if n <= 0 or not h_s > 0.0:
        return kf, cnu
    kf = predict(kf, us_rad, command_rad, n, h_s, aware, lag_a, rate_step_rad, K_per_s, T_s, alpha_s2_rad2,
                 q_r_rad2_s3, q_d_rad2_s5)
    nu1, nu2 = innovations(kf, course_rad, yaw_rate_rad_s)
    wt = n * h_s / tau_s
    wt = wt if wt < 1.0 else 1.0
    c1, rc = matched_noise(cnu[0], nu1, kf[3], wt, R_FLOOR_COURSE_RAD2)
    c2, rr = matched_noise(cnu[1], nu2, kf[6], wt, R_FLOOR_RATE_RAD2_S2)
    return update(kf, course_rad, yaw_rate_rad_s, rc, rr), (c1, c2, rc, rr)


def resume(kf: tuple, yaw_rate_rad_s: float, d_rad_s2: float) -> tuple:
    """A bumpless start: r = r_m and d = (r + alpha r^3) / T - (K/T) u, the disturbance the rudder the boat
    has balances in a steady turn (eq. 1 with r' = 0, observer.resume_disturbance, computed by the caller),
    the covariance kept (the filter's initial condition, Simon 2006, sec. 5.1)."""
    return (kf[0], yaw_rate_rad_s, d_rad_s2, kf[3], kf[4], kf[5], kf[6], kf[7], kf[8])


def is_sane(kf: tuple) -> bool:
    """Every entry finite and P positive definite by Sylvester's criterion: p11 > 0, p11 p22 - p12^2 > 0 and
    det P > 0 (Horn and Johnson 2013, Matrix Analysis, 2nd ed., Theorem 7.2.5)."""
    for j in range(9):
        if not math.isfinite(kf[j]):
            return False
    p11, p12, p13, p22, p23, p33 = kf[3], kf[4], kf[5], kf[6], kf[7], kf[8]
    m2 = p11 * p22 - p12 * p12
    det = p11 * (p22 * p33 - p23 * p23) - p12 * (p12 * p33 - p23 * p13) + p13 * (p12 * p23 - p22 * p13)
    return p11 > 0.0 and m2 > 0.0 and det > 0.0


def noise_psd(sd_per_sqrt_s: float) -> float:
    """q = sd^2: the power spectral density [unit^2 s] of a white noise given as its standard deviation per
    sqrt(s), the RMS change of its integral (a Wiener process) over one second, Var = q t (Simon 2006,
    sec. 8.1)."""
    return sd_per_sqrt_s * sd_per_sqrt_s


def walk_sd_from_disturbance(gm_sigma_rad_s2: float, gm_tau_s: float, wave_amplitude_rad_s2: float,
                             wave_omega_rad_s: float, horizon_s: float = 1.0) -> float:
    """The random walk's standard deviation per sqrt(s) [rad/s^2/sqrt(s)] whose change over ``horizon_s`` has
    the variance of a wind-and-wave disturbance's change over it (sim_vehicle.disturbance.WindWave):
    Gauss-Markov 2 sigma^2 (1 - e^{-t/tau}) (Fossen 2011, sec. 10.1), wave A^2 (1 - cos(w t)) averaged over
    its random phase; sd = sqrt(Var / t), since a walk's Var grows as q t (Simon 2006, sec. 8.1)."""
    t = horizon_s
    var = (2.0 * gm_sigma_rad_s2 * gm_sigma_rad_s2 * (1.0 - math.exp(-t / gm_tau_s))
           + wave_amplitude_rad_s2 * wave_amplitude_rad_s2 * (1.0 - math.cos(wave_omega_rad_s * t)))
    return math.sqrt(var / t)
