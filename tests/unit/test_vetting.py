"""Measurement vetting against the hull and the time order of ATTITUDE (issue 12, defects 4 and 5), on the
autopilot core the daemon and the in-process runner share: a yaw-rate spike or a course jump the hull cannot
make does not move the rudder; a reordered datagram is dropped without a reset; a reboot resets; time_boot_ms
wrapping at 2^32 is neither."""

from __future__ import annotations

import dataclasses

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim_vehicle.env import CourseEnv
from sim_vehicle.model import steady_turn_rate_rad_s
from sim_vehicle.scenario import load_scenario
from usv_mav.autopilot.presets import load_preset
from usv_mav.autopilot.vetting import TIME_BOOT_WRAP_S, VETTING_PARAMS, Bounds, Vetting, max_yaw_rate_rad_s
from usv_mav.common.units import deg_to_rad, rad_to_deg, wrap_pi
from usv_mav.control.vbac import NOISE_AWARE_OFF
from usv_mav.experiments.sim import make_autopilot

SCEN = load_scenario("weak")
DT = 1.0 / SCEN.run.control_rate_hz
VET = VETTING_PARAMS.parse({}, "test")
BOUNDS = Bounds.of(SCEN.vehicle, VET)
# the product default and the boat config's controller (configs/autopilot.yaml, configs/autopilot-boat.yaml)
CONTROLLERS = (("vbac", None), ("vbac-tuned", "realistic"))


def closed_loop(preset, steps, corrupt=None, *, vetting=True, t0_s=0.0):
    """The weak scenario in process, as experiments.sim.run_inprocess steps it, with ``corrupt(k, t, course,
    rate) -> (course, rate)`` applied to the measurement of step k. Returns per step the commanded rudder
    [deg] (held when a measurement is dropped), the true course [deg], and the autopilot."""
    env = CourseEnv(SCEN.vehicle, SCEN.plant, SCEN.make_disturbance(), DT)
    ap = make_autopilot(SCEN, preset)
    if not vetting:
        ap.params.set_edge("FS_VET", False, persist=False)
    ap.controller.reset()
    obs, info = env.reset(seed=SCEN.run.seed, course_rad=SCEN.run.initial_course_rad)
    rudder, rudders, courses = 0.0, [], []
    for k in range(steps):
        t = obs.t_s + t0_s
        course, rate = wrap_pi(obs.course_rad), obs.yaw_rate_rad_s
        if corrupt is not None:
            course, rate = corrupt(k, t, course, rate)
        reason, cmd = ap.attitude(t, t, course, rate)
        if reason is None:
            rudder = 0.0 if cmd is None else cmd
        rudders.append(rad_to_deg(rudder))
        courses.append(rad_to_deg(info["course_rad"]))
        obs, info = env.step(rudder)
    return np.array(rudders), np.array(courses), ap


_CLEAN: dict = {}


def clean(name, gains, steps):
    key = (name, gains)
    if key not in _CLEAN or len(_CLEAN[key][0]) < steps:
        _CLEAN[key] = closed_loop(load_preset(name, gains), steps)
    r, c, _ = _CLEAN[key]
    return r[:steps], c[:steps]


def test_the_bounds_come_from_the_hull():
    v = SCEN.vehicle
    # an independent solution of the same steady turn (the simulator's): r + alpha r^3 = K u_M
    assert max_yaw_rate_rad_s(v.K_per_s, v.T_s, v.alpha_s2_rad2, v.rudder_max_rad, 0.0) == pytest.approx(
        steady_turn_rate_rad_s(v.rudder_max_rad, v.K_per_s, v.alpha_s2_rad2), rel=1e-12)
    r = max_yaw_rate_rad_s(v.K_per_s, v.T_s, v.alpha_s2_rad2, v.rudder_max_rad, VET.dist_max_rad_s2)
    assert r + v.alpha_s2_rad2 * r ** 3 == pytest.approx(v.K_per_s * v.rudder_max_rad + v.T_s * VET.dist_max_rad_s2)
    print(f"\nhull: steady turn {rad_to_deg(r):.1f} deg/s at full rudder against {rad_to_deg(VET.dist_max_rad_s2):g}"
          f" deg/s^2; vetting bounds: yaw rate {rad_to_deg(BOUNDS.rate_rad_s):.1f} deg/s, yaw acceleration "
          f"{rad_to_deg(BOUNDS.accel_rad_s2):.1f} deg/s^2")
    assert 10.0 < rad_to_deg(r) < 25.0 and rad_to_deg(BOUNDS.rate_rad_s) < 60.0


# NOISE_AWARE_OFF: vbac as it was when the issue was filed (the raw yaw rate in its gains and observer, no filter)
@pytest.mark.parametrize("name,gains,over", [("vbac", None, NOISE_AWARE_OFF), ("vbac", None, None),
                                             ("vbac-tuned", "realistic", None)])
def test_the_issue_s_yaw_rate_spike_no_longer_takes_the_rudder(name, gains, over):
    """One ATTITUDE with yawspeed 5 rad/s (below FS_RATE_MAX) at 30 s, the boat on course: without the vetting
    the rudder goes hard over and the course is lost (the issue: 3.4 s of full rudder, 4.5 deg); with it the
    sample is dropped and counted and the rudder does not notice. The default vbac's Kalman filter does not save
    it: on weak's exact sensors its covariance matching finds almost no noise, so it believes the spike."""
    steps, k_spike = 2000, 1500

    def spike(k, t, course, rate):
        return (course, 5.0) if k == k_spike else (course, rate)

    preset = load_preset(name, gains)
    if over:
        preset = dataclasses.replace(preset, params=preset.params.replace("<test>", **over))
    r0, c0, _ = closed_loop(preset, steps)
    r_off, c_off, _ = closed_loop(preset, steps, spike, vetting=False)
    r_on, c_on, ap = closed_loop(preset, steps, spike)
    after = slice(k_spike, steps)
    full = np.abs(r_off[after]) >= 34.9
    print(f"\n{name}: vetting off: rudder moved {np.max(np.abs(r_off - r0)[after]):.1f} deg ({full.sum() * DT:.2f} s "
          f"at full rudder), course off by {np.max(np.abs(c_off - c0)[after]):.2f} deg; on: rudder moved "
          f"{np.max(np.abs(r_on - r0)[after]):.3f} deg, course {np.max(np.abs(c_on - c0)[after]):.4f} deg")
    assert np.max(np.abs(r_off - r0)[after]) > 20.0  # what the issue saw: the spike takes the rudder
    assert ap.rejected["rate_model"] == 1 and sum(ap.rejected.values()) == 1
    assert np.max(np.abs(r_on - r0)[after]) <= 2.0 and np.max(np.abs(c_on - c0)[after]) < 0.05


KINDS = ("rate", "rate_step", "course", "both")


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(ctrl=st.sampled_from(CONTROLLERS), k=st.integers(5, 250), kind=st.sampled_from(KINDS),
       excess=st.floats(1e-3, 1.0), sign=st.sampled_from((-1.0, 1.0)))
def test_no_single_sample_the_hull_rules_out_moves_the_rudder_more_than_2_deg(ctrl, k, kind, excess, sign):
    """Property: one measurement the nominal model (with its declared margin and noise allowances) rules out,
    anywhere in the course step or after it, changes no later rudder command by more than 2 deg. ``excess``
    scales how far past the bound the sample is: up to FS_RATE_MAX for a yaw rate, up to 180 deg for a course."""
    name, gains = ctrl
    horizon = 100
    steps = k + horizon
    rate_max = deg_to_rad(300.0)  # FS_RATE_MAX: beyond it the range check drops it anyway

    def corrupt(i, t, course, rate):
        if i != k:
            return course, rate
        if kind == "rate":  # a yaw rate the hull cannot reach
            return course, sign * (BOUNDS.rate_rad_s + excess * (rate_max - BOUNDS.rate_rad_s))
        if kind == "rate_step":  # a change of yaw rate within one period the hull cannot make
            lim = BOUNDS.accel_rad_s2 * DT + BOUNDS.rate_tol_rad_s
            return course, rate + sign * (lim * (1.0 + 1e-3) + excess * deg_to_rad(30.0))
        lim = BOUNDS.accel_rad_s2 * DT * DT / 4 + BOUNDS.rate_tol_rad_s * DT + BOUNDS.course_tol_rad
        jump = sign * (lim * 1.001 + excess * (math.pi - lim * 1.001))  # a course jump no yaw rate explains
        return wrap_pi(course + jump), (rate if kind == "course" else -sign * BOUNDS.rate_rad_s * 2)

    r0, _ = clean(name, gains, steps)
    r, _, ap = closed_loop(load_preset(name, gains), steps, corrupt)
    moved = float(np.max(np.abs(r - r0)[k:]))
    assert sum(ap.rejected.values()) == 1, ap.rejected
    assert moved <= 2.0, (kind, k, moved)


# -- time order -------------------------------------------------------------------------------------------
def _feed(ap, times_s, course=0.0, rate=0.0):
    out = []
    for t in times_s:
        out.append(ap.attitude(t, t, course, rate))
    return out


def test_a_reordered_datagram_is_dropped_without_a_reset_a_reboot_resets():
    preset = load_preset("vbac")
    ap = make_autopilot(SCEN, preset)
    ref = make_autopilot(SCEN, preset)
    times = [0.02 * i for i in range(200)]
    a = _feed(ap, times[:100] + [times[99] - 0.02, times[99]] + times[100:])  # one late datagram, one duplicate
    b = _feed(ref, times)
    assert [x for i, x in enumerate(a) if i not in (100, 101)] == b  # the others: the same commands, bit for bit
    assert a[100] == ("out_of_order", None) and a[101] == ("out_of_order", None)
    assert ap.resets == 0 and ap.rejected["out_of_order"] == 2
    # up to FS_REORDER (1 s) back is out of order; more is a reboot of the flight controller
    assert ap.attitude(times[-1] - 0.99, times[-1] - 0.99, 0.0, 0.0)[0] == "out_of_order"
    before = ap.last_command_rad
    reason, cmd = ap.attitude(0.5, 0.5, 0.0, 0.0)
    fresh = make_autopilot(SCEN, preset)
    fresh.controller.resume_from(before)  # a restart is bumpless: from the rudder the boat had
    assert reason is None and ap.resets == 1 and cmd == fresh.attitude(0.5, 0.5, 0.0, 0.0)[1]


def test_time_boot_ms_wrapping_at_2_32_is_not_a_reboot():
    """49.7 days up: time_boot_ms goes from 2^32 - 40 ms to 0, 20 ms steps. The controller sees continuous time
    (the same commands as one fed the unwrapped time) and is never reset."""
    preset = load_preset("vbac")
    ap, ref = make_autopilot(SCEN, preset), make_autopilot(SCEN, preset)
    ms = [(2 ** 32 - 1000 + 20 * i) % 2 ** 32 for i in range(100)]  # wraps after 50 samples
    got = [ap.attitude(m * 1e-3, m * 1e-3, 0.01 * i, 0.0) for i, m in enumerate(ms)]
    want = [ref.attitude(t, t, 0.01 * i, 0.0) for i, t in enumerate((2 ** 32 - 1000 + 20 * i) * 1e-3
                                                                     for i in range(100))]
    assert ap.resets == 0 and ap.vetting.wraps == 1 and sum(ap.rejected.values()) == 0
    assert got == want
    assert ap.last_attitude[0] == pytest.approx(TIME_BOOT_WRAP_S + 0.98, abs=1e-6)


def test_a_persistent_course_jump_is_taken_as_real_after_confirm_samples():
    """A compass that steps by 20 deg and stays there: FS_VET_CONFIRM samples later the vetting accepts it,
    resets the controller and says so, rather than starving the controller for ever."""
    v = Vetting()
    veh = SCEN.vehicle
    reasons = []
    for i in range(10):
        course = 0.1 + (deg_to_rad(20.0) if i >= 5 else 0.0)
        reasons.append(v.check(0.02 * i, course, 0.0, veh, VET, 0.5))
    assert [r.reason for r in reasons[5:5 + VET.confirm_n]] == ["course_jump"] * VET.confirm_n
    assert reasons[5 + VET.confirm_n].reason is None and reasons[5 + VET.confirm_n].rebased
    assert all(r.reason is None and not r.rebased for r in reasons[:5] + reasons[6 + VET.confirm_n:])


# -- rudder chatter -----------------------------------------------------------------------------------------
def _chatter_run(scenario, name, gains, seconds, window=None, over=None):
    scen = load_scenario(scenario).with_overrides(duration_s=seconds)
    env = CourseEnv(scen.vehicle, scen.plant, scen.make_disturbance(), DT)
    preset = load_preset(name, gains)
    if over:
        preset.params = preset.params.replace("<test>", **over)
    ap = make_autopilot(scen, preset)
    if window is not None:
        ap.params.set_edge("FS_CHAT_WIN", window, persist=False)
    events = []
    ap.event_listeners.append(lambda sev, text: events.append((sev, text)))
    ap.controller.reset()
    obs, _ = env.reset(seed=scen.run.seed, course_rad=scen.run.initial_course_rad)
    rudder = 0.0
    for _ in range(int(round(seconds / DT))):
        reason, cmd = ap.attitude(obs.t_s, obs.t_s, wrap_pi(obs.course_rad), obs.yaw_rate_rad_s)
        if reason is None and cmd is not None:
            rudder = cmd
        obs, _ = env.step(rudder)
    return ap, [t for s, t in events if s == "warning" and "rudder chatter" in t]


def test_rudder_chatter_is_reported_and_clean_runs_are_not():
    """vbac without its real-boat changes (the old default) on the realistic boat (a 20 ms sensor delay: the limit
    cycle of docs/paper-fidelity.md section 7) is reported as chattering; the course step and the strong disturbance of the paper are not, nor is the tuned
    cascade on the realistic boat (its commands jitter with the sensor noise, inside the play)."""
    ap, texts = _chatter_run("realistic", "vbac", None, 60.0,
                             over={"servo_aware": False, "rb_layer_ratio": 0.0, "bumpless": False,
                                   **NOISE_AWARE_OFF})
    print(f"\nrealistic + vbac: {texts[:1]}; fastest: {rad_to_deg(ap.chatter.max_rate_rad_s):.1f} deg/s")
    assert ap.chatter.episodes >= 1 and len(texts) == ap.chatter.episodes
    assert rad_to_deg(ap.chatter.max_rate_rad_s) > 50.0 and "deg/s (FS_CHAT_RATE 8)" in texts[0]
    for scen, name, gains in (("weak", "vbac", None), ("strong", "vbac", None), ("strong", "pid-tuned", "strong"),
                              ("realistic", "cascade-tuned", "realistic")):
        quiet, texts = _chatter_run(scen, name, gains, 100.0)
        print(f"{scen} + {name}: fastest {rad_to_deg(quiet.chatter.max_rate_rad_s):.1f} deg/s")
        assert quiet.chatter.episodes == 0 and texts == [] and rad_to_deg(quiet.chatter.max_rate_rad_s) < 6.0
