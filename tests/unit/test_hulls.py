"""Issue 15 (any hull): the manoeuvre state machine, the IMO criteria, the scaling rule and the identification
on in-process records. Simulated time only; fixed seeds."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sim_vehicle.scenario import load_scenario
from usv_mav.autopilot.core import Autopilot, build_store
from usv_mav.autopilot.manoeuvre import MANOEUVRE_PARAMS, Manoeuvre, manoeuvre_command_error
from usv_mav.autopilot.presets import load_preset, load_vehicle
from usv_mav.autopilot.scaling import RELATIVE, hull_scales, scale_params
from usv_mav.common.errors import ConfigError
from usv_mav.common.units import deg_to_rad
from usv_mav.experiments import hulls, identify, identify_log, imo
from usv_mav.experiments.sim import run_inprocess


def test_zigzag_reverses_at_the_heading_and_ends_after_its_reversals():
    m = Manoeuvre(MANOEUVRE_PARAMS.parse({"reversals": 2}, "t"), deg_to_rad(35))
    course, out = 0.0, []
    for k in range(2000):  # a boat turning at 5 deg/s toward the rudder's side
        u = m.update(k * 0.02, course)
        out.append(u)
        if m.done:
            break
        course += math.copysign(deg_to_rad(5) * 0.02, u)
    rudders = sorted({round(math.degrees(x)) for x in out})
    assert rudders == [-10, 0, 10]
    assert [round(math.degrees(c)) for _, c, _ in m.executes] == [0, 10, -10, 10]
    assert m.done and not m.aborted and m.reversals == 2


def test_manoeuvre_mode_ends_in_hold_and_a_mode_change_aborts_it():
    v = load_vehicle()
    ap = Autopilot(build_store(load_preset("pid-paper"), v), load_preset("pid-paper"))
    ap.set_armed(True)
    ap.start_manoeuvre(kind="turning_circle", turn_deg=90.0, rudder_deg=35.0)
    assert ap.mode == "MANOEUVRE" and ap.on_attitude(0.0, 0.0, 0.0) == pytest.approx(deg_to_rad(35))
    assert ap.on_attitude(1.0, deg_to_rad(91), 0.1) == 0.0 and ap.mode == "HOLD"
    ap.start_manoeuvre(kind="zigzag")
    ap.on_attitude(2.0, 0.0, 0.0)
    ap.set_mode("AUTO")
    assert ap.manoeuvre.aborted and any("aborted" in t for _, t in ap.events)
    ap.set_armed(False)
    ap.set_mode("MANOEUVRE")
    assert ap.on_attitude(3.0, 0.0, 0.0) is None  # disarmed: no rudder, as in every mode


def test_manoeuvre_command_parameters_are_checked_in_one_line():
    assert manoeuvre_command_error((1.0, 0.0, 0.0, 0.0)) is None
    assert "param1 = 3" in manoeuvre_command_error((3.0, 0.0, 0.0, 0.0))
    assert "param2 (rudder) = 95" in manoeuvre_command_error((1.0, 95.0, 0.0, 0.0))
    assert "param4 (side) = 2" in manoeuvre_command_error((2.0, 0.0, 0.0, 2.0))


def test_imo_limits_follow_msc137():
    assert imo.limits(160.93, 7.7175)["zigzag10_first_overshoot_deg"] == pytest.approx(5 + 0.5 * 160.93 / 7.7175)
    assert imo.limits(2.0, 1.29)["zigzag10_second_overshoot_deg"] == 25.0
    assert imo.limits(300.0, 5.0)["zigzag10_first_overshoot_deg"] == 20.0


def test_turning_circle_of_a_constant_rate_turn_is_its_kinematic_circle():
    t = np.linspace(0, 40, 4001)
    course = np.radians(9.0 * t)  # 9 deg/s at 2 m/s: radius 2 / 0.157 = 12.73 m
    s = imo.summary("turning_circle", t, np.degrees(course), np.full_like(t, 35.0), 35.0, 10.0, 7.0, 2.0)
    r = 2.0 / math.radians(9.0)
    assert s["advance_m"] == pytest.approx(r, rel=1e-3) and s["tactical_diameter_m"] == pytest.approx(2 * r, rel=1e-3)


def test_imo_scenario_reports_criteria_for_each_hull():
    r = run_inprocess(load_scenario("imo-zigzag10-otter"), load_preset("pid-paper")).summary["imo"]
    assert set(r["criteria"]) == {"first_overshoot_deg", "second_overshoot_deg", "initial_turning_L"}
    assert 0.5 < r["first_overshoot_deg"] < 10.0 and r["criteria"]["first_overshoot_deg"]["limit"] == 10.0


def test_scaling_is_identity_on_the_design_hull_and_follows_the_dimensions():
    p = load_preset("pid-paper")
    lanxin, mariner = load_vehicle("lanxin"), load_vehicle("mariner")
    assert p.params_for(lanxin) is p.params
    (t0, u0, _), (t1, u1, _) = hull_scales(lanxin), hull_scales(mariner)
    s = p.params_for(mariner)
    assert s.kp == pytest.approx(p.params.kp * u1 / u0)
    assert s.kd == pytest.approx(p.params.kd * u1 * t1 / (u0 * t0))
    assert s.ki == pytest.approx(p.params.ki * u1 / (u0 * t1 / t0))
    # the PID's closed-loop natural frequency x tau is the same on both hulls (eq. 1, linear)
    wn0 = math.sqrt(lanxin.K_per_s * p.params.kp / lanxin.T_s) * t0
    wn1 = math.sqrt(mariner.K_per_s * s.kp / mariner.T_s) * t1
    assert wn1 == pytest.approx(wn0)
    a = load_preset("adrc").params_for(mariner)
    assert a.wc_rad_s == pytest.approx(1.0 * t0 / t1) and a.b0_scale == 1.0
    rel = scale_params(load_preset("adrc").params.replace(wc_rad_s=2.0), "adrc", RELATIVE, mariner)
    assert rel.wc_rad_s == pytest.approx(2.0 / t1)
    with pytest.raises(ConfigError, match="wc_rad_s = 100 scaled"):
        scale_params(load_preset("adrc").params.replace(wc_rad_s=100.0), "adrc", RELATIVE, load_vehicle("otter"))


def test_small_amplitude_steps_then_the_zigzag_from_the_heading_then():
    spec = MANOEUVRE_PARAMS.parse({"reversals": 1, "small_rudder_deg": 2, "small_hold_s": 3, "small_steps": 2,
                                   "rudder_deg": 30, "heading_deg": 30}, "t")
    m = Manoeuvre(spec, deg_to_rad(35))
    course, out = 0.0, []
    for k in range(5000):  # a boat turning at 1 deg/s per deg of rudder
        u = m.update(k * 0.02, course)
        out.append((k * 0.02, round(math.degrees(u), 6)))
        if m.done:
            break
        course += deg_to_rad(math.degrees(u)) * 0.02
    orders = [(round(t, 2), round(math.degrees(u), 6)) for t, _, u in m.executes]
    assert orders[:3] == [(0.0, 2.0), (3.0, -2.0), (6.0, 30.0)]  # each step held 3 s, then the zig-zag
    assert [u for _, u in orders[3:]] == [-30.0, 0.0] and m.done and not m.aborted
    assert m.executes[3][1] == pytest.approx(deg_to_rad(30), abs=deg_to_rad(0.7))  # counted from the start at 6 s
    assert "after 2 steps of 2 deg x 3 s" in m.name()
    with pytest.raises(ConfigError, match="MNV_SM_RUDDER = 2 deg: the small-amplitude steps precede a zig-zag only"):
        Manoeuvre(spec.replace("t", kind="turning_circle"), deg_to_rad(35))
    with pytest.raises(ConfigError, match=r"MNV_SM_RUDDER = 2 deg: .* smaller than the zig-zag's rudder "
                                          r"\(MNV_RUDDER = 2"):
        Manoeuvre(spec.replace("t", rudder_deg=2.0), deg_to_rad(35))


def test_manoeuvre_mode_with_parameters_that_cannot_run_says_so_and_holds():
    ap = Autopilot(build_store(load_preset("pid-paper"), load_vehicle()), load_preset("pid-paper"))
    ap.set_armed(True)
    with pytest.raises(ConfigError, match="MNV_SM_RUDDER = 3 deg"):
        ap.start_manoeuvre(kind="turning_circle", small_rudder_deg=3.0)
    ap.params.set_edge("MNV_SM_RUDDER", 3.0, persist=False)
    ap.params.set_edge("MNV_KIND", "turning_circle", persist=False)
    ap.set_mode("MANOEUVRE")
    assert ap.on_attitude(0.0, 0.0, 0.0) == 0.0 and ap.mode == "HOLD"
    assert any("manoeuvre not started: MNV_SM_RUDDER = 3 deg" in t for _, t in ap.events)


def test_identification_recovers_lanxin_from_its_identification_manoeuvre():
    f = identify.fit(hulls.manoeuvre_record(load_scenario("ident-lanxin")))
    true = hulls.true_model(load_scenario("ident-lanxin"))
    assert f.values["K_per_s"] == pytest.approx(true["K_per_s"], rel=0.05)
    assert f.values["T_s"] == pytest.approx(true["T_s"], rel=0.05)
    assert f.values["alpha_s2_rad2"] == pytest.approx(true["alpha_s2_rad2"], rel=0.20)
    assert math.degrees(1.0 / f.values["rudder_slowness_s_rad"]) == pytest.approx(20.0, rel=0.05)
    assert f.ci95["K_per_s"] < 0.02 and f.rms_course_deg < 0.12  # noise is 0.1 deg RMS
    # the steering gear found is what the controllers are told (the vehicle file's top level, VEH_RUD_RATE and
    # VEH_RUD_LAG): vbac told an ideal servo limit-cycles on this one (docs/paper-fidelity.md section 9)
    doc = identify_log.vehicle_doc(f)
    assert doc["rudder_rate_max_deg_s"] == pytest.approx(20.0, rel=0.05) and 0.05 < doc["rudder_lag_s"] < 0.15
    told = hulls.identified_vehicle(f, 35.0)
    assert told.edge["rudder_rate_max_deg_s"] == pytest.approx(doc["rudder_rate_max_deg_s"], rel=1e-3)
    assert told.rudder_lag_s == pytest.approx(doc["rudder_lag_s"], rel=1e-3)


def test_a_record_without_its_linear_part_is_refused_in_one_line():
    """The Otter's zig-zag alone: alpha r^2 about 3 whenever the rudder is held, K and T not separable."""
    t = np.arange(0.0, 20.0, 0.02)
    u = np.where((t // 2.0) % 2 == 0, 0.5, -0.5)
    r = np.where(u > 0, 0.3, -0.3)
    rec = identify.Record(t, np.cumsum(r) * 0.02, r, u, 0.61, "zz.tlog")
    with pytest.raises(identify.IdentifyError, match=r"^zz.tlog: no small-amplitude part: .* lasts 0.0 s, at least "
                                                     r"2 T = 2 s .* MNV_SM_RUDDER 1-3 deg and MNV_SM_HOLD >= 3 T"):
        identify.check_small_amplitude(rec, r, {"T_s": 1.0, "alpha_s2_rad2": 32.0})
    first = t < 6.0  # a small step held 6 s first: the check passes
    rec.rudder_cmd_rad[first], r[first] = 0.02, 0.04
    identify.check_small_amplitude(rec, r, {"T_s": 1.0, "alpha_s2_rad2": 32.0})


def test_resampling_switches_the_command_where_it_switched():
    t = np.arange(0.0, 10.0, 0.01)
    u = np.where(t < 3.005, 0.1, -0.1)  # the reversal at 3.01 s, inside a coarse interval of 0.04 s
    rec = identify.Record(t, np.zeros_like(t), np.zeros_like(t), u, 0.61, "x")
    c = identify._resample(rec, 250)
    k = int(np.flatnonzero(c.switch_share < 1.0)[0])
    assert c.t_s[k] == pytest.approx(3.0) and c.switch_share[k] == pytest.approx(0.25)
    assert c.rudder_cmd_rad[k] == 0.1 and c.rudder_next_rad[k] == -0.1
    mean = identify.Record(c.t_s, c.course_rad, c.yaw_rate_rad_s, np.where(
        c.switch_share < 1.0, c.switch_share * c.rudder_cmd_rad + (1.0 - c.switch_share) * c.rudder_next_rad,
        c.rudder_cmd_rad), 0.61, "x")  # the interval's average instead, as before
    theta = np.array([[0.3, 0.5, 1.0, 0.0, 0.1, 3.0, 0.0, 0.0, 0.0]])  # a rate-limited steering gear
    fine = np.interp(c.t_s, t, identify.simulate(theta, rec)[0][0])
    split = np.max(np.abs(identify.simulate(theta, c)[0][0] - fine))
    assert split < 0.6 * np.max(np.abs(identify.simulate(theta, mean)[0][0] - fine))


def test_bad_records_get_one_line_saying_what_is_missing():
    t = np.arange(0, 10, 0.02)
    flat = identify.Record(t, np.zeros_like(t), np.zeros_like(t), np.zeros_like(t), 0.61, "x.tlog")
    with pytest.raises(identify.IdentifyError, match="no excitation"):
        identify.fit(flat)
    short = identify.Record(t[:50], t[:50], t[:50], t[:50], 0.61, "x.tlog")
    with pytest.raises(identify.IdentifyError, match="too short: 50 ATTITUDE samples"):
        identify.fit(short)
    one = identify.Record(t, t, t, np.where(t < 5, 0.1, -0.1), 0.61, "x.tlog")
    with pytest.raises(identify.IdentifyError, match="1 rudder reversal"):
        identify.fit(one)


def test_a_tuned_preset_is_scaled_from_the_plant_it_was_tuned_on_not_from_the_model_it_was_told():
    """The *-tuned presets were tuned in scenarios with Delta = 0.3 told lanxin's nominal model
    (scaling: {hull: lanxin, plant_delta: 0.3}): told that model they run as written; told the plant itself
    (what an identification of lanxin finds) they run as written too, not 1.3x faster."""
    p = load_preset("adrc-tuned", "realistic")
    nominal = load_scenario("realistic").controller_vehicle()  # lanxin's nominal model with its servo
    assert p.params_for(nominal) is p.params
    plant = nominal.replace("<plant>", K_per_s=0.4 / 1.3, T_s=0.6 / 1.3)
    assert p.params_for(plant).wo_rad_s == pytest.approx(p.params.wo_rad_s)
    assert p.params_for(plant).wc_rad_s == pytest.approx(p.params.wc_rad_s)
    # the model it was told, if it were the boat, is 1.3x slower than the plant it was tuned on
    slow = nominal.replace("<slow>", K_per_s=0.4 * 1.001)
    assert p.params_for(slow).wc_rad_s == pytest.approx(p.params.wc_rad_s * hull_scales(plant)[0]
                                                        / hull_scales(slow)[0])
    assert hull_scales(plant)[0] / hull_scales(slow)[0] == pytest.approx(1 / 1.3, rel=0.01)
    # an untuned preset is stated for the model itself
    a = load_preset("adrc")
    assert a.params_for(plant).wc_rad_s == pytest.approx(a.params.wc_rad_s * 1.3)


@pytest.mark.parametrize("bad", ["x", -1.0, 10.0, True])
def test_a_bad_plant_delta_gets_one_line(tmp_path, bad):
    f = tmp_path / "p.yaml"
    f.write_text(f"kind: pid\nscaling: {{hull: lanxin, plant_delta: {bad!r}}}\nparams: {{}}\n".replace("'", ""))
    with pytest.raises(ConfigError, match=r"scaling.plant_delta = .*expected a number in \[-0.9, 9\]"):
        load_preset(str(f))


def test_the_tuned_adrc_settles_a_course_change_on_lanxin_told_its_true_model():
    """On lanxin told its true model (Delta folded in: what the identification finds), the tuned ADRC
    limit-cycled when its gains were scaled from the nominal model it had been told; scaled from the plant it
    was tuned on it settles without overshooting 10 % (docs/hulls.md)."""
    zz = load_scenario("ident-lanxin")
    true = hulls.true_model(zz)
    told = zz.controller_vehicle().replace("<true lanxin>", K_per_s=true["K_per_s"], T_s=true["T_s"])
    run = hulls.course_change("lanxin", 10.0, told, zz)
    tuned = load_preset("adrc-tuned", "realistic")
    k = hull_scales(told)[0] / hulls.REF_TAU_S
    now = hulls.judge(run_inprocess(run, tuned, nominal=told, service={}), 10.0, hulls.TAIL_S * k)
    from_nominal = dataclasses.replace(tuned, design=load_vehicle("lanxin"))
    before = hulls.judge(run_inprocess(run, from_nominal, nominal=told, service={}), 10.0, hulls.TAIL_S * k)
    assert now["passed"] and not now["limit_cycle"]
    assert before["limit_cycle"]
