"""Course changes on a turn the hull can make (usv_mav.guidance.turn, usv_mav.autopilot.turn; issue 15):
the reference's limits, and what it does for the controllers on a course change. Simulated time only."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_vehicle.scenario import load_scenario
from tests.helpers import printed_vbac
from usv_mav.autopilot.core import Autopilot, build_store
from usv_mav.autopilot.presets import load_preset, load_vehicle
from usv_mav.autopilot.tables import SERVICE_TABLES
from usv_mav.autopilot.turn import TURN_PARAMS, turn_limits
from usv_mav.common.errors import ConfigError
from usv_mav.common.units import deg_to_rad, rad_to_deg
from usv_mav.control.tlc import steady_turn_rate
from usv_mav.experiments import hulls, identify
from usv_mav.experiments.compare import load_spec
from usv_mav.experiments.sim import run_inprocess
from usv_mav.guidance.turn import sqrt_controller, turn_step


def _profile(change_deg: float, rate: float, accel: float, gain: float, h: float = 0.01, t_end: float = 60.0):
    psi, r, out = 0.0, 0.0, []
    for _ in range(int(t_end / h)):
        psi, r = turn_step(psi, r, deg_to_rad(change_deg), h, rate, accel, gain)
        out.append((psi, r))
    return np.array(out)


@pytest.mark.parametrize("change_deg", [10.0, 45.0, 170.0])
def test_the_reference_keeps_its_limits_arrives_and_does_not_pass_the_target(change_deg):
    rate, accel, gain, h = deg_to_rad(6.0), deg_to_rad(4.0), 1.5, 0.01
    p = _profile(change_deg, rate, accel, gain, h)
    psi, r = p[:, 0], p[:, 1]
    assert np.max(np.abs(r)) <= rate * (1 + 1e-9)
    assert np.max(np.abs(np.diff(r))) <= accel * h * (1 + 1e-9)
    assert rad_to_deg(np.max(psi)) <= change_deg + 1e-3 * change_deg  # no overshoot to speak of (0.1 %)
    # it arrives (within 1 % of the change) about when the fastest turn within the limits would, plus the
    # linear tail's few 1/gain: the trapezoid's time is change / rate + rate / accel (or the triangle's)
    c = deg_to_rad(change_deg)
    fastest = c / rate + rate / accel if c > rate * rate / accel else 2 * math.sqrt(c / accel)
    arrived = np.flatnonzero(np.abs(psi - c) <= 0.01 * c)[0] * h
    assert 0.95 * fastest <= arrived <= fastest + 4.0 / gain


def test_the_reference_turns_the_short_way_round():
    psi, r = 0.0, 0.0
    for _ in range(200):
        psi, r = turn_step(psi, r, deg_to_rad(350.0), 0.01, 0.2, 0.2, 1.0)
    assert r < 0 and psi < 0


def test_sqrt_controller_is_the_line_near_zero_and_the_braking_curve_beyond():
    gain, a = 2.0, 0.5
    assert sqrt_controller(0.01, gain, a) == pytest.approx(0.02)
    far = 1.0
    v = sqrt_controller(far, gain, a)
    # braking at a from v stops within the remaining error (the braking curve, shifted to meet the line)
    assert v * v / (2 * a) <= far and v == pytest.approx(math.sqrt(2 * a * (far - 0.5 * a / gain ** 2)))
    assert sqrt_controller(-far, gain, a) == -v


def test_limits_follow_the_model_a_ship_turns_slower_than_a_usv():
    on = TURN_PARAMS.parse({"rate_share": 0.5, "accel_share": 0.5}, "t")
    lanxin, mariner = load_vehicle("lanxin"), load_vehicle("mariner")
    r_l, a_l, g_l = turn_limits(on, lanxin)
    assert r_l == pytest.approx(0.5 * steady_turn_rate(0.4, 1.0, deg_to_rad(35.0)))
    assert a_l == pytest.approx(0.5 * 0.4 * deg_to_rad(35.0) / 0.6)
    r_m, a_m, g_m = turn_limits(on, mariner)
    assert r_m < r_l / 10 and a_m < a_l / 100 and g_m < g_l / 10
    assert rad_to_deg(r_m) == pytest.approx(0.5 * 1.06, rel=0.05)  # the Mariner: about 1 deg/s at full rudder


def test_bad_turn_values_get_one_line():
    with pytest.raises(ConfigError, match="rate_share.*1.5"):
        TURN_PARAMS.parse({"rate_share": 1.5}, "cfg: turn")
    assert TURN_PARAMS in SERVICE_TABLES


def test_off_by_default_the_controller_gets_the_step_as_before():
    s = load_scenario("weak")
    p = load_spec("vbac", None)[0]
    a = run_inprocess(s, p, compiled=False)
    b = run_inprocess(s, p, compiled=False, service={"turn": {"rate_share": 0.0, "accel_share": 0.9}})
    assert a.summary["itae_deg_s2"] == b.summary["itae_deg_s2"]
    assert not any("turn" in k for k in a.trace)


def test_the_controller_steers_to_the_reference_and_the_run_is_scored_against_the_target():
    v = load_vehicle()
    store = build_store(load_preset("pid-tuned"), v)
    store.set_edge("TRN_RATE", 0.5, persist=False)
    ap = Autopilot(store, load_preset("pid-tuned"))
    ap.set_mode("AUTO")
    ap.set_armed(True)
    ap.set_target_course(deg_to_rad(45.0), report=False)
    seen = []
    for k in range(100):
        ap.on_attitude(k * 0.02, 0.0, 0.0)
        seen.append(ap.last_signals["turn_ref_rad"])
    assert ap.last_target_rad == pytest.approx(deg_to_rad(45.0))
    r_max, a_max, _ = turn_limits(store.paramset("turn"), v)
    assert 0.0 < seen[-1] < deg_to_rad(45.0)
    assert seen[-1] <= 0.5 * a_max * 2.0 ** 2 * 1.05  # two seconds of at most a_max from rest
    ap.set_mode("HOLD")  # a mode change starts the reference afresh, from the measured course
    ap.set_mode("AUTO")
    ap.on_attitude(2.0, deg_to_rad(3.0), 0.0)
    assert ap.last_signals["turn_ref_rad"] == pytest.approx(deg_to_rad(3.0), abs=1e-3)


def test_the_papers_design_overshoots_a_10_deg_step_and_not_the_same_change_on_the_reference():
    """The hull judgement's course change on lanxin, told its true model (Delta folded in): the paper's design
    as printed (vbac-paper without its servo repairs) overshoots the 10 deg step by far more than the 10 % a
    course change may; on the boat config's reference it does not (docs/hulls.md: 47.4 % and 3.2 % on the
    identified model)."""
    zz = load_scenario("ident-lanxin")
    true = hulls.true_model(zz)
    told = zz.controller_vehicle().replace("<true lanxin>", K_per_s=true["K_per_s"], T_s=true["T_s"])
    run = hulls.course_change("lanxin", 10.0, told, zz)
    preset = printed_vbac()
    step = run_inprocess(run, preset, nominal=told, service={})
    turned = run_inprocess(run, preset, nominal=told, service=hulls.boat_service(damper=False))
    assert hulls.boat_service(damper=False)["turn"]["rate_share"] > 0
    assert step.summary["overshoot_deg"] > 0.3 * 10.0
    assert turned.summary["overshoot_deg"] < 0.10 * 10.0
    # scored against the operator's target, not the reference: the reference is in the trace as a signal
    assert np.all(turned.trace["target_deg"] == 10.0)
    assert turned.trace["sig_turn_ref_deg"][0] < 1.0 and abs(turned.trace["sig_turn_ref_deg"][-1] - 10.0) < 1e-3


def test_the_pid_damps_the_rate_error_on_a_turning_reference_and_the_measured_rate_on_a_fixed_target():
    """PidController.TRACKS_RATE: its D term is Kd (r_ref - r) on a turning reference, -Kd r with a fixed one
    (the paper's law: the same numbers, bit for bit)."""
    preset = load_preset("pid-paper")
    v = load_vehicle("lanxin")
    fixed, turning, plain = (preset.build(v) for _ in range(3))
    r, r_ref = deg_to_rad(2.0), deg_to_rad(5.0)
    for k in range(3):
        a = fixed.update(0.02 * k, 0.01 * k, r, 0.2)
        b = plain.update(0.02 * k, 0.01 * k, r, 0.2, 0.0)
        c = turning.update(0.02 * k, 0.01 * k, r, 0.2, r_ref)
        assert a.rudder_rad == b.rudder_rad and a.signals == b.signals
    kd = preset.params.kd
    assert a.signals["d_rad"] == pytest.approx(-kd * r, rel=1e-12)
    assert c.signals["d_rad"] == pytest.approx(kd * (r_ref - r), rel=1e-12)
    # the other kinds read the measured rate: the reference's rate changes nothing for them
    for name in ("vbac", "adrc", "cascade"):
        p = load_preset(name)
        x, y = p.build(v), p.build(v)
        for k in range(3):
            assert (x.update(0.02 * k, 0.01 * k, r, 0.2).rudder_rad
                    == y.update(0.02 * k, 0.01 * k, r, 0.2, r_ref).rudder_rad)


def test_the_papers_pid_completes_the_judged_course_change_because_it_tracks_the_references_rate(monkeypatch):
    """The hull judgement's 45 deg change on lanxin (identified model, the boat config's turn reference and
    damper; docs/hulls.md): pid-paper's slow loop (a 12 s pole) lags a reference it is given only as a course,
    winds its integrator and overshoots 17 %, unsettled; with its D term on the rate error it overshoots under
    the 10 % a course change may and settles."""
    zz = load_scenario("ident-lanxin")
    told = hulls.identified_vehicle(identify.fit(hulls.manoeuvre_record(zz)), rad_to_deg(zz.vehicle.rudder_max_rad))
    run = hulls.course_change("lanxin", 45.0, told, zz)
    preset = load_spec("pid-paper", None)[0]
    service = hulls.boat_service()
    tracked = hulls.judge(run_inprocess(run, preset, nominal=told, service=service), 45.0, hulls.TAIL_S)
    monkeypatch.setattr(type(preset.build(told)), "TRACKS_RATE", False)
    lagged = hulls.judge(run_inprocess(run, preset, nominal=told, service=service, compiled=False), 45.0,
                         hulls.TAIL_S)
    assert tracked["passed"] and tracked["overshoot_share"] < 0.10 and tracked["settled"]
    assert lagged["overshoot_share"] > 0.12 and not lagged["passed"]
