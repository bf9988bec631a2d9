"""The extended Kalman filter on the Norrbin model with the servo (usv_mav.control.estimator) and vbac's
``estimator`` option: the filter converges, filters the realistic noise, estimates a constant disturbance,
keeps P symmetric positive definite, and compiled equals plain; vbac with the filter on keeps the default's
behaviour off, settles on `realistic` and restarts bumplessly. Fixed seeds, simulated time, no sleep."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.linalg import expm

from sim_vehicle.disturbance import Constant
from sim_vehicle.env import PLANT_PARAMS, CourseEnv
from sim_vehicle.scenario import load_scenario
from usv_mav.autopilot import jit
from usv_mav.autopilot.presets import load_preset
from usv_mav.common.errors import ConfigError
from usv_mav.control import estimator, servo, vbac
from usv_mav.control.vbac import VBAC_PARAMS
from usv_mav.experiments import fastsim, metrics
from usv_mav.experiments.compare import calm_scenario
from usv_mav.experiments.sim import run_inprocess

needs_numba = pytest.mark.skipif(not jit.available(), reason="numba is in the test extra; CI runs this")

FIXED_NOISE = {"kf_adapt_tau_s": 0.0, "duty_target_deg_s": 0.0}  # the filter with its noises as told
R_COURSE = math.radians(0.1) ** 2      # rad^2, `realistic`'s heading noise per sample
R_RATE = math.radians(0.3) ** 2        # rad^2/s^2, `realistic`'s yaw-rate noise per sample
Q_RATE = math.radians(0.5) ** 2        # rad^2/s^3, vbac's default kf_rate_walk_deg_s squared
Q_D = math.radians(1.24) ** 2          # rad^2/s^5, vbac's default kf_d_walk_deg_s2 squared


def _full(kf):
    p11, p12, p13, p22, p23, p33 = kf[3:]
    return np.array([[p11, p12, p13], [p12, p22, p23], [p13, p23, p33]])


def _zigzag_deg(duration_s, rate_hz, amp_deg=10.0, period_s=6.0):
    t = np.arange(int(duration_s * rate_hz)) / rate_hz
    return amp_deg * np.sign(np.sin(2.0 * np.pi * t / period_s) + 1e-9)


def _filter_run(plant, disturbance, rudders_deg, rate_hz=50.0, seed=0, offset=(0.0, 0.0, 0.0), step=None):
    """The lanxin boat (sim_vehicle) driven open loop by ``rudders_deg`` (one per call); the filter fed each
    call's measurement and the rudder the servo model says the boat has. Rows: t, true r, measured r, filter r,
    true lumped d, filter d, and the filter's tuple."""
    vehicle = load_scenario("realistic").controller_vehicle()
    env = CourseEnv(vehicle, plant, disturbance, 1.0 / rate_hz)
    obs, info = env.reset(seed=seed)
    n = int(round(1.0 / rate_hz / 0.001))
    h = 1.0 / rate_hz / n
    lag_a, rate_step = servo.servo_constants(plant.rudder_lag_s, plant.rudder_rate_max_rad_s, h)
    aware = plant.rudder_lag_s > 0.0 or plant.rudder_rate_max_rad_s > 0.0
    kf = estimator.start(obs.course_rad + offset[0], obs.yaw_rate_rad_s + offset[1], offset[2], R_COURSE, R_RATE,
                         estimator.D0_SIGMA_RAD_S2)
    step = step or estimator.step
    us, cmd, rows, kfs = 0.0, 0.0, [], []
    for rd in rudders_deg:
        obs, info = env.step(cmd)
        kf = step(kf, us, cmd, n, h, aware, lag_a, rate_step, vehicle.K_per_s, vehicle.T_s, vehicle.alpha_s2_rad2,
                  Q_RATE, Q_D, obs.course_rad, obs.yaw_rate_rad_s, R_COURSE, R_RATE)
        us = info["rudder_rad"]
        rows.append((obs.t_s, info["yaw_rate_rad_s"], obs.yaw_rate_rad_s, kf[1], info["lumped_d_rad_s2"], kf[2]))
        kfs.append(kf)
        cmd = math.radians(float(rd))
    return np.array(rows), kfs


SERVO = {"rudder_rate_max_deg_s": 20.0, "rudder_lag_s": 0.1}


def test_the_closed_form_time_and_measurement_updates_are_the_dense_matrix_formulas():
    kf = (0.1, 0.05, 0.01, 2e-5, 1e-6, -2e-6, 3e-5, 4e-6, 1e-4)
    T, K, al, dt = 0.6, 0.4, 1.0, 0.02
    a = estimator.rate_jacobian(kf[1], T, al)
    F = np.array([[0.0, 1.0, 0.0], [0.0, a, 1.0], [0.0, 0.0, 0.0]])
    phi = expm(F * dt)
    f12, f13, f22, f23 = estimator.transition(a, dt)
    assert np.allclose([f12, f13, f22, f23], [phi[0, 1], phi[0, 2], phi[1, 1], phi[1, 2]], rtol=1e-12, atol=0)
    assert estimator.transition(1e-9, dt) == pytest.approx((dt, dt * dt / 2.0, 1.0, dt), rel=1e-8)  # series
    Q = np.diag([0.0, Q_RATE, Q_D])
    qd = 0.5 * (phi @ Q @ phi.T + Q) * dt
    got = _full(estimator.predict(kf, 0.0, 0.0, 20, dt / 20, False, 1.0, math.inf, K, T, al, Q_RATE, Q_D))
    assert np.allclose(got, phi @ _full(kf) @ phi.T + qd, rtol=1e-12, atol=1e-22)
    # the update, Joseph form, against numpy; the course innovation wrapped across +-pi
    kf2 = (math.pi - 0.01,) + kf[1:]
    H, R = np.array([[1.0, 0, 0], [0, 1.0, 0]]), np.diag([R_COURSE, R_RATE])
    P = _full(kf2)
    Kg = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    nu = np.array([0.02, 0.06 - kf2[1]])  # -pi + 0.01 measured is 0.02 rad ahead of pi - 0.01
    up = estimator.update(kf2, -math.pi + 0.01, 0.06, R_COURSE, R_RATE)
    x = np.array(kf2[:3]) + Kg @ nu
    assert up[0] == pytest.approx(x[0] - 2.0 * math.pi, abs=1e-12) and up[1:3] == pytest.approx(x[1:], abs=1e-12)
    M = np.eye(3) - Kg @ H
    assert np.allclose(_full(up), M @ P @ M.T + Kg @ R @ Kg.T, rtol=1e-10, atol=1e-22)


def test_converges_on_a_noiseless_norrbin_boat_from_a_wrong_start():
    # no noise, no modelling error, the realistic servo, a 2 deg/s^2 disturbance; the filter starts 5 deg/s
    # off in yaw rate and knows nothing of the disturbance; +-10 deg rudder every 3 s
    plant = PLANT_PARAMS.parse({"delta": 0.0, **SERVO}, "<test>")
    dist = Constant(Constant.TABLE.parse({"value_deg_s2": 2.0}, "<test>"))
    rows, _ = _filter_run(plant, dist, _zigzag_deg(30.0, 50.0), offset=(0.0, math.radians(5.0), 0.0))
    late = rows[:, 0] >= 5.0
    # after 5 s the yaw rate is known to 0.01 deg/s (the sensor's noise on `realistic` is 0.3 deg/s) and the
    # disturbance to 0.05 deg/s^2 (of 2), through the rudder's swings
    assert np.degrees(np.max(np.abs(rows[late, 3] - rows[late, 1]))) < 0.01
    assert np.degrees(np.max(np.abs(rows[late, 5] - rows[late, 4]))) < 0.05
    assert np.degrees(abs(rows[0, 3] - rows[0, 1])) > 1.0  # it did start wrong


def test_with_realistic_noise_it_cuts_the_yaw_rate_error_variance_fourfold():
    # `realistic`'s plant: 0.1 deg / 0.3 deg/s noise, 20 ms delay, modelling error 0.3, wind and waves; the
    # error against the true yaw rate now, of the raw measurement and of the filter, over 10-100 s
    sc = load_scenario("realistic")
    rows, _ = _filter_run(sc.plant, sc.make_disturbance(), _zigzag_deg(100.0, 50.0), seed=1)
    late = rows[:, 0] >= 10.0
    var_raw = np.var(rows[late, 2] - rows[late, 1])
    var_kf = np.var(rows[late, 3] - rows[late, 1])
    # halving the RMS: what takes the measurement noise visibly out of K(t) e12 (measured: 7.2x)
    assert var_raw / var_kf > 4.0
    assert abs(np.degrees(np.mean(rows[late, 3] - rows[late, 1]))) < 0.02  # no bias


def test_estimates_a_constant_disturbance_through_the_noise():
    plant = PLANT_PARAMS.parse({"delta": 0.0, "heading_noise_deg": 0.1, "yaw_rate_noise_deg_s": 0.3, **SERVO},
                               "<test>")
    dist = Constant(Constant.TABLE.parse({"value_deg_s2": -3.0}, "<test>"))
    rudders = np.where(np.arange(40 * 50) < 20 * 50, 5.0, -5.0)  # a steady turn, then the other way
    rows, _ = _filter_run(plant, dist, rudders, seed=4)
    for t0, t1 in ((10.0, 20.0), (30.0, 40.0)):
        w = (rows[:, 0] >= t0) & (rows[:, 0] < t1)
        # mean within 0.1 deg/s^2 of -3 and its scatter below 0.5 deg/s^2 (a rudder of 0.75 deg)
        assert np.degrees(np.mean(rows[w, 5])) == pytest.approx(-3.0, abs=0.1)
        assert np.degrees(np.std(rows[w, 5])) < 0.5


@pytest.mark.parametrize("rate_hz", [10.0, 50.0])
def test_the_covariance_stays_symmetric_positive_definite(rate_hz):
    sc = load_scenario("strong-realistic")
    _, kfs = _filter_run(sc.plant, sc.make_disturbance(), _zigzag_deg(60.0, rate_hz, amp_deg=35.0), rate_hz=rate_hz,
                         seed=2)
    eig = np.array([np.linalg.eigvalsh(_full(kf)) for kf in kfs])
    assert np.all(eig > 0.0) and all(estimator.is_sane(kf) for kf in kfs)
    # and it settles: the yaw-rate variance ends below the sensor's (the filter trusts its model)
    assert kfs[-1][6] < R_RATE
    bad = kfs[-1][:6] + (-1.0,) + kfs[-1][7:]  # p22 < 0
    assert not estimator.is_sane(bad) and not estimator.is_sane((math.nan,) + kfs[-1][1:])


@needs_numba
def test_compiled_filter_agrees_with_the_plain_one():
    import numba

    jit.register(jit.CONTROL_KERNEL_MODULES)
    fast = numba.njit(estimator.step)
    sc = load_scenario("realistic")
    rows_p, kfs_p = _filter_run(sc.plant, sc.make_disturbance(), _zigzag_deg(20.0, 50.0), seed=5)
    rows_c, kfs_c = _filter_run(sc.plant, sc.make_disturbance(), _zigzag_deg(20.0, 50.0), seed=5, step=fast)
    a, b = np.array(kfs_p), np.array(kfs_c)
    assert np.allclose(a, b, rtol=1e-9, atol=0.0)


def test_the_filter_updates_once_per_call_and_not_on_a_repeated_sample():
    sc = load_scenario("realistic")
    p = load_preset("vbac")
    ctrl = p.cls(p.params.replace("<test>", estimator="kalman", kf_course=False, **FIXED_NOISE),
                 sc.controller_vehicle())
    ctrl.update(0.0, 0.0, 0.0, 0.1)
    kf0, us0, u0 = ctrl._kf, ctrl._servo, ctrl._held_rudder
    c = ctrl._c
    ctrl.update(0.02, 0.001, 0.01, 0.1)
    lag_a, rs = servo.servo_constants(c.lag, c.rate_max, 0.001)
    want = estimator.update(estimator.predict(kf0, us0, u0, 20, 0.001, True, lag_a, rs, c.K, c.T, c.al, c.kf_qr,
                                              c.kf_qd), 0.001, 0.01, c.kf_rc, c.kf_rr)
    assert ctrl._kf == want  # 20 internal steps, one update
    ctrl.update(0.02, 0.001, 0.01, 0.1)  # the same time again: nothing new
    assert ctrl._kf == want
    assert ctrl.last.signals["x2_kf_rad_s"] == want[1]
    assert ctrl.last.signals["e_course_rad"] == vbac.wrap_pi(0.001 - 0.1)  # the measured course, kf_course off
    on = p.cls(p.params.replace("<test>", estimator="kalman", kf_course=True, **FIXED_NOISE), sc.controller_vehicle())
    on.update(0.0, 0.0, 0.0, 0.1)
    on.update(0.02, 0.001, 0.01, 0.1)
    assert on.last.signals["e_course_rad"] == vbac.wrap_pi(want[0] - 0.1) != vbac.wrap_pi(0.001 - 0.1)  # its course


def test_the_paper_s_table_default_is_off_and_the_product_default_is_on():
    # the table's default is the paper's law (no filter); the product's `vbac` takes the filter's yaw rate and
    # disturbance, its noises matched (docs/paper-fidelity.md section 13); the printed design and the presets
    # tuned before it do not
    assert VBAC_PARAMS.defaults()["estimator"] == "none" and VBAC_PARAMS.defaults()["kf_adapt_tau_s"] == 0.0
    weak = load_scenario("weak").vehicle
    p = load_preset("vbac")
    assert p.params.edge["estimator"] == "kalman_d" and p.params.kf_adapt_tau_s > 0.0 and p.build(weak)._c.kal_d
    for name in ("vbac-paper", "vbac-tuned"):
        p = load_preset(name)
        assert p.params.edge["estimator"] == "none" and not p.build(weak)._c.kal


def test_bad_estimator_values_are_one_line():
    with pytest.raises(ConfigError, match=r"^<t>: estimator = 'ekf': expected one of none, kalman, kalman_d$"):
        VBAC_PARAMS.parse({"estimator": "ekf"}, "<t>")
    with pytest.raises(ConfigError, match=r"^<t>: kf_rate_noise_deg_s = 0: expected a number in \[0.0001, 100\]$"):
        VBAC_PARAMS.parse({"kf_rate_noise_deg_s": 0}, "<t>")


def test_a_non_finite_or_indefinite_filter_makes_the_controller_insane():
    sc = load_scenario("realistic")
    p = load_preset("vbac")
    ctrl = p.cls(p.params.replace("<test>", estimator="kalman"), sc.controller_vehicle())
    ctrl.update(0.0, 0.0, 0.0, 0.1)
    assert ctrl.state_is_sane()
    kf = ctrl._kf
    ctrl._kf = kf[:3] + (-1e-6,) + kf[4:]
    assert not ctrl.state_is_sane()
    ctrl._kf = (math.inf,) + kf[1:]
    assert not ctrl.state_is_sane()


def test_a_bumpless_restart_starts_the_filter_at_the_disturbance_the_rudder_balances():
    sc = load_scenario("realistic")
    p = load_preset("vbac")
    ctrl = p.cls(p.params.replace("<test>", estimator="kalman_d"), sc.controller_vehicle())
    ctrl.resume_from(math.radians(5.0))
    ctrl.update(0.0, 0.0, math.radians(2.0), 0.0)
    assert ctrl._kf[2] == ctrl._d_hat != 0.0 and ctrl._kf[1] == math.radians(2.0)
    # u_dob from the filter's d: the rudder starts where the boat had it
    assert math.degrees(ctrl.last.rudder_rad) == pytest.approx(5.0, abs=0.01)


@pytest.mark.parametrize("est", ["kalman", "kalman_d"])
def test_vbac_with_the_filter_settles_on_realistic_without_a_limit_cycle(est):
    sc = load_scenario("realistic")
    p = load_preset("vbac")
    params = p.params.replace("<test>", estimator=est)
    run = run_inprocess(sc, p, p.cls(params, sc.controller_vehicle())).summary
    calm_sc = calm_scenario(sc)
    calm = run_inprocess(calm_sc, p, p.cls(params, calm_sc.controller_vehicle())).summary
    assert not metrics.is_limit_cycle({k: v for k, v in calm.items() if k.startswith("tail_")})
    # a 10 deg step through wind and waves: the course kept better than by the tuned PID (ITAE 1680 deg*s^2
    # there) with no more rudder travel than the default without the filter (591 deg)
    assert run["itae_deg_s2"] < 1500.0 and run["rudder_tv_deg"] < 600.0


@pytest.mark.skipif(not fastsim.available(), reason="numba is in the test extra; CI runs this")
def test_vbac_with_the_filter_compiled_equals_plain_bit_for_bit():
    sc = load_scenario("strong-realistic").with_overrides(duration_s=20.0, seed=7)
    p = load_preset("vbac")
    params = p.params.replace("<test>", estimator="kalman_d", kf_course=True)
    a = run_inprocess(sc, p, p.cls(params, sc.controller_vehicle()), compiled=False)
    b = run_inprocess(sc, p, p.cls(params, sc.controller_vehicle()), compiled=True)
    assert [k for k in a.trace if not np.array_equal(a.trace[k], b.trace[k], equal_nan=True)] == []
    assert np.ptp(a.trace["sig_x2_kf_deg_s"]) > 1.0  # the filter ran
    assert vbac.VbacController.SIGNALS[-8:-5] == ("x1_kf_rad", "x2_kf_rad_s", "d_kf_rad_s2")


def test_the_noise_defaults_are_the_realistic_scenarios():
    sc = load_scenario("realistic")
    d, edge = sc.disturbance_spec, VBAC_PARAMS.defaults()
    assert edge["kf_course_noise_deg"] == sc.plant.edge["heading_noise_deg"]
    assert edge["kf_rate_noise_deg_s"] == sc.plant.edge["yaw_rate_noise_deg_s"]
    walk = estimator.walk_sd_from_disturbance(math.radians(d["gm_sigma_deg_s2"]), d["gm_tau_s"],
                                              math.radians(d["wave_amplitude_deg_s2"]), d["wave_omega_rad_s"])
    assert math.degrees(walk) == pytest.approx(edge["kf_d_walk_deg_s2"], abs=0.005)


def test_switched_on_live_the_filter_starts_on_the_next_measurement():
    sc = load_scenario("realistic")
    p = load_preset("vbac")
    ctrl = p.cls(p.params.replace("<test>", estimator="none"), sc.controller_vehicle())
    for k in range(100):  # 2 s off: the filter's start state goes stale
        ctrl.update(0.02 * k, 0.001 * k, 0.05, 0.1)
    ctrl.set_params(p.params.replace("<test>", estimator="kalman"))
    assert ctrl._kf == estimator.UNSET
    d_hat = ctrl._d_hat
    ctrl.update(2.0, 0.2, 0.05, 0.1)
    assert ctrl._kf[:3] == (0.2, 0.05, d_hat) and ctrl.state_is_sane()  # d from the observer's d^
    ctrl.update(2.02, 0.201, 0.05, 0.1)
    assert ctrl._kf[0] == pytest.approx(0.201, abs=1e-3) and ctrl.state_is_sane()


def _with_plant(sc, **plant):
    return dataclasses.replace(sc, plant=sc.plant.replace("<test>", **plant))


@pytest.mark.parametrize("rate_noise_deg_s,course_noise_deg", [(0.05, 0.02), (0.3, 0.1), (0.6, 0.2)])
def test_covariance_matching_finds_the_sensor_noise_it_was_not_told(rate_noise_deg_s, course_noise_deg):
    # the default vbac is told 0.1 deg / 0.3 deg/s; the boat's sensors have 5x less, as much, or 2x more noise;
    # after 60 s of the realistic run (wind, waves, a 20 ms delay, modelling error) the filter's estimates are
    # within 30 % of the truth (or below it, where the truth is below what the model can tell): enough to weigh
    # the sensors against the model the right way round
    sc = _with_plant(load_scenario("realistic"), yaw_rate_noise_deg_s=rate_noise_deg_s,
                     heading_noise_deg=course_noise_deg)
    run = run_inprocess(sc, load_preset("vbac"))
    late = run.trace["t_s"] >= 60.0
    est_r = np.median(run.trace["sig_kf_rate_noise_deg_s"][late])
    est_c = np.median(run.trace["sig_kf_course_noise_deg"][late])
    print(f"\nrate noise {rate_noise_deg_s} -> {est_r:.3f} deg/s, course noise {course_noise_deg} -> {est_c:.3f} deg")
    assert est_c == pytest.approx(course_noise_deg, rel=0.3)
    if rate_noise_deg_s >= 0.3:
        assert est_r == pytest.approx(rate_noise_deg_s, rel=0.3)
    else:
        # below the model's own one-step uncertainty of the yaw rate (q_r dt: 0.07 deg/s at 50 Hz) matching
        # cannot tell the noise apart and says the floor: the filter then follows the sensor, which is right
        assert est_r < 1.3 * rate_noise_deg_s


def test_covariance_matching_is_not_blown_up_by_one_outlier():
    # a 5 rad/s yaw-rate sample among 0.3 deg/s noise: clipped at 3 running sigmas, the estimate rises by less
    # than 10 % and the next 2 s of ordinary samples bring it back
    c, r = 2.0 * R_RATE, R_RATE
    rng = np.random.default_rng(3)
    w = 0.02 / 10.0
    for _ in range(2000):
        c, r = estimator.matched_noise(c, rng.normal(0.0, math.sqrt(R_RATE)), 0.0, w, estimator.R_FLOOR_RATE_RAD2_S2)
    before = r
    c, r = estimator.matched_noise(c, 5.0, 0.0, w, estimator.R_FLOOR_RATE_RAD2_S2)
    assert r < 1.02 * before
    assert before == pytest.approx(R_RATE, rel=0.15)
    # unclipped, the one sample would have raised it by 5^2 w = 0.05 rad^2/s^2: 1,800 x R
    assert 5.0 * 5.0 * w > 1000.0 * R_RATE
    # and a floor: a noiseless sensor gives the floor, not zero
    c, r = R_RATE, R_RATE
    for _ in range(20000):
        c, r = estimator.matched_noise(c, 0.0, 0.0, w, estimator.R_FLOOR_RATE_RAD2_S2)
    assert r == estimator.R_FLOOR_RATE_RAD2_S2 > 0.0


def test_on_the_paper_s_exact_sensors_the_matched_filter_is_fast():
    # weak has exact sensors: told 0.1 deg / 0.3 deg/s, the filter with fixed noises lags (ITAE 159, 0.39x the
    # printed design); with its noises matched it finds them near its floor and follows (62: 0.15x); the issue
    # asks for at most 0.5x vbac-paper there
    sc = load_scenario("weak")
    p = load_preset("vbac")
    paper = run_inprocess(sc, load_preset("vbac-paper")).summary["itae_deg_s2"]
    matched = run_inprocess(sc, p).summary["itae_deg_s2"]
    fixed = run_inprocess(sc, p, p.cls(p.params.replace("<test>", kf_adapt_tau_s=0.0),
                                       sc.controller_vehicle())).summary["itae_deg_s2"]
    print(f"\nweak: vbac-paper {paper:.1f}, filter with fixed noises {fixed:.1f}, matched {matched:.1f}")
    assert matched <= 0.5 * paper and matched < 0.5 * fixed


def test_matched_step_takes_a_sample_once_and_uses_the_noise_it_matched():
    kf = estimator.start(0.0, 0.0, 0.0, R_COURSE, R_RATE, estimator.D0_SIGMA_RAD_S2)
    cnu = (2.0 * R_COURSE, 2.0 * R_RATE, R_COURSE, R_RATE)
    args = (0.0, 0.0, 20, 0.001, False, 1.0, math.inf, 0.4, 0.6, 1.0, Q_RATE, Q_D, 0.001, 0.01, 10.0)
    kf1, cnu1 = estimator.step_matched(kf, cnu, *args)
    pred = estimator.predict(kf, 0.0, 0.0, 20, 0.001, False, 1.0, math.inf, 0.4, 0.6, 1.0, Q_RATE, Q_D)
    assert kf1 == estimator.update(pred, 0.001, 0.01, cnu1[2], cnu1[3]) and cnu1 != cnu
    # the same sample again (n = 0): nothing new, nothing changes
    assert estimator.step_matched(kf1, cnu1, *(args[:2] + (0,) + args[3:])) == (kf1, cnu1)
