"""The yaw damper (usv_mav/autopilot/damper.py): rudder against the yaw rate so that a hull whose rudder turns it
faster than its own damping settles it shows the controller lanxin's T = tau."""

from __future__ import annotations

import math

import pytest

from sim_vehicle.scenario import Scenario, load_scenario
from usv_mav.autopilot.core import Autopilot, build_store
from usv_mav.autopilot.damper import (DAMPER_PARAMS, damped_model, damped_rudder, damper_filter_s, damper_gain,
                                      filtered_rate)
from usv_mav.autopilot.presets import load_preset, load_vehicle
from usv_mav.autopilot.scaling import hull_scales
from usv_mav.autopilot.tables import SERVICE_TABLES
from usv_mav.common.units import deg_to_rad
from usv_mav.experiments import hulls
from usv_mav.experiments.sim import run_inprocess

ON = DAMPER_PARAMS.parse({"share": 1.0}, "t")


def test_the_damped_model_has_the_time_scale_for_its_time_constant_and_the_same_scales():
    otter = load_vehicle("otter")
    tau, u_ref, u_m = hull_scales(otter)
    k_d = damper_gain(ON, otter)
    assert k_d == pytest.approx((otter.T_s / tau - 1.0) / otter.K_per_s)
    assert k_d == pytest.approx(0.437, abs=0.002)  # rad of rudder per rad/s: 7.6 deg per 10 deg/s
    d = damped_model(otter, k_d)
    assert d.T_s == pytest.approx(tau) and d.K_per_s / d.T_s == pytest.approx(otter.K_per_s / otter.T_s)
    assert d.alpha_s2_rad2 == pytest.approx(otter.alpha_s2_rad2 * d.T_s / otter.T_s)
    assert hull_scales(d) == pytest.approx((tau, u_ref, u_m))  # so no preset's scaled gains move
    assert damper_gain(DAMPER_PARAMS.parse({"share": 0.5}, "t"), otter) == pytest.approx(k_d / 2)
    # nothing on a hull whose time constant is its time scale, nor while off
    lanxin = load_vehicle("lanxin")
    assert damper_gain(ON, lanxin) == 0.0 and damped_model(lanxin, 0.0) is lanxin
    assert damper_gain(DAMPER_PARAMS.parse({}, "t"), otter) == 0.0
    assert damped_rudder(deg_to_rad(30), -1.0, k_d, deg_to_rad(35)) == pytest.approx(deg_to_rad(35))


def _autopilot(share: float, vehicle="otter") -> Autopilot:
    sets = [t.parse({"share": share} if t.name == "damper" else {}, "t") for t in SERVICE_TABLES]
    preset = load_preset("pid-tuned", "realistic")
    ap = Autopilot(build_store(preset, load_vehicle(vehicle), service_sets=sets), preset)
    ap.set_armed(True)
    ap.set_mode("AUTO")
    return ap


def test_the_autopilot_adds_the_damping_tells_the_controller_and_leaves_manoeuvres_alone():
    off, on = _autopilot(0.0), _autopilot(1.0)
    otter = load_vehicle("otter")
    k_d = damper_gain(ON, otter)
    assert off.controller.vehicle == otter
    assert on.controller.vehicle.T_s == pytest.approx(hull_scales(otter)[0])
    r = deg_to_rad(5.0)
    u_off = off.on_attitude(0.0, 0.0, r)
    u_on = on.on_attitude(0.0, 0.0, r)
    # the controller is a PID, whose rudder does not depend on the model it is told: the damper's part alone
    assert u_on == pytest.approx(u_off - k_d * r) and on.last_signals["damper_rad"] == pytest.approx(-k_d * r)
    assert "damper_rad" not in off.last_signals
    # a manoeuvre's rudder is the manoeuvre's, damper or not
    on.start_manoeuvre(kind="turning_circle", turn_deg=90.0, rudder_deg=20.0)
    assert on.on_attitude(1.0, 0.0, r) == pytest.approx(deg_to_rad(20.0))
    # a live YDMP_SHARE change builds the controller again on the model it now implies
    off.params.set_edge("YDMP_SHARE", 1.0)
    assert off.controller.vehicle.T_s == pytest.approx(hull_scales(otter)[0])
    off.params.set_edge("YDMP_SHARE", 0.0)
    assert off.controller.vehicle == otter


def test_on_lanxin_the_damper_changes_nothing():
    a, b = _autopilot(0.0, "lanxin"), _autopilot(1.0, "lanxin")
    for k in range(50):
        t, c, r = 0.02 * k, deg_to_rad(0.1 * k), deg_to_rad(math.sin(k))
        assert a.on_attitude(t, c, r) == b.on_attitude(t, c, r)


def test_the_tuned_adrc_settles_the_otter_with_the_damper_and_cycles_without():
    """The tuned presets met only lanxin's T = tau; on the Otter (T 1 s, tau 0.52 s) the tuned ADRC
    limit-cycles; with the damper making T = tau it settles (docs/hulls.md). The true model is told: the
    question is the hull, not the identification."""
    zz = load_scenario("ident-otter")
    told = zz.controller_vehicle()
    run = hulls.course_change("otter", 10.0, told, zz)
    tuned = load_preset("adrc-tuned", "realistic")
    tail_s = hulls.TAIL_S * hull_scales(told)[0] / hulls.REF_TAU_S
    service = hulls.boat_service()
    with_damper = hulls.judge(run_inprocess(run, tuned, nominal=told, service=service), 10.0, tail_s)
    without = hulls.judge(run_inprocess(run, tuned, nominal=told, service=hulls.boat_service(damper=False)), 10.0,
                          tail_s)
    assert service["damper"]["share"] == 1.0
    assert with_damper["passed"] and with_damper["overshoot_share"] < 0.10
    assert without["limit_cycle"] and not without["passed"]


def test_a_restart_is_bumpless_in_the_sum_with_the_damper_on():
    """A bumpless restart (a vehicle reboot, fresh ATTITUDE after the stale failsafe) starts the controller at
    its own part of the last rudder, the sum less the damper's -k_d r, so the rudder commanded goes on from
    where it was."""
    sets = [t.parse({"share": 1.0} if t.name == "damper" else {}, "t") for t in SERVICE_TABLES]
    preset = load_preset("vbac")
    ap = Autopilot(build_store(preset, load_vehicle("otter"), service_sets=sets), preset)
    ap.set_armed(True)
    ap.set_mode("AUTO")
    r = deg_to_rad(6.0)
    u = None
    for k in range(100):
        u = ap.on_attitude(0.02 * k, deg_to_rad(2.0), r)
    k_d = damper_gain(ON, load_vehicle("otter"))
    assert k_d * r > deg_to_rad(2.0)  # the damper's part is not small
    ap.restart_controller(True, r)
    assert ap.on_attitude(2.0, deg_to_rad(2.0), r) == pytest.approx(u, abs=deg_to_rad(0.5))


def test_the_rate_filter_is_an_exact_first_order_lag_in_the_measurements_own_time():
    mariner = load_vehicle("mariner")
    tf_s = damper_filter_s(ON, mariner)
    assert DAMPER_PARAMS.parse({}, "t").filter_share == 0.1
    assert tf_s == pytest.approx(0.1 * hull_scales(mariner)[0])  # 1.7 s on the Mariner: a share of its tau
    # a step of the rate, sampled at uneven times: after t the filter holds 1 - exp(-t / T_f) of it
    rf, t = 0.0, 0.0
    for dt in (0.1, 0.3, 0.05, 0.55, 1.0):
        rf = filtered_rate(rf, 1.0, dt, tf_s)
        t += dt
    assert rf == pytest.approx(1.0 - math.exp(-t / tf_s), rel=1e-12)
    assert filtered_rate(0.3, 1.0, 0.0, tf_s) == 0.3  # a repeated time moves nothing
    assert filtered_rate(0.3, 1.0, 0.1, 0.0) == 1.0  # YDMP_TF 0: the raw measurement


def test_the_filter_keeps_the_yaw_rate_sensors_noise_off_the_rudder():
    """On the Mariner (k_d 28.6 s: 8.6 deg of rudder per 0.3 deg/s of yaw-rate noise, the identification
    manoeuvre's sensor) the raw damper turns the gyro's noise into rudder travel; the default filter takes most
    of it off. (The target as a step, so that the loop runs compiled; the calm judgement with the default
    filter is tools/hulls.py's and test_the_tuned_adrc_settles_the_otter_with_the_damper_and_cycles_without.)"""
    zz = load_scenario("ident-mariner")
    told = zz.controller_vehicle()
    calm = hulls.course_change("mariner", 10.0, told, zz)
    noisy = Scenario(calm.name, "", calm.vehicle, calm.run, zz.plant, calm.disturbance_spec, calm.source,
                     hull=calm.hull)
    vbac = load_preset("vbac")
    boat = hulls.boat_service(turn=False)
    raw = {**boat, "damper": {**boat["damper"], "filter_share": 0.0}}
    tv = {name: run_inprocess(noisy, vbac, nominal=told, service=svc).summary["rudder_tv_deg"]
          for name, svc in (("raw", raw), ("filtered", boat))}
    assert tv["filtered"] < 0.5 * tv["raw"]
