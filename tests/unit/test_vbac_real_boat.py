"""The paper's controller on a real boat (issue 11): the servo model, rate-aware adaptation, the robust term's
boundary layer, bumpless restarts, and the defects of the printed bandwidth rule and of huge inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_vehicle.env import PLANT_PARAMS, CourseEnv
from sim_vehicle.scenario import load_scenario
from usv_mav.autopilot.presets import load_preset
from usv_mav.autopilot.scaling import hull_scales
from usv_mav.autopilot.vehicle_model import VEHICLE_PARAMS
from usv_mav.common.units import deg_to_rad, rad_to_deg
from usv_mav.control import observer, robust, servo, tlc
from usv_mav.control.vbac import VBAC_PARAMS, VbacController
from usv_mav.experiments import hulls, metrics
from usv_mav.experiments.campaign.spec import load_campaign
from usv_mav.experiments.compare import calm_scenario
from usv_mav.experiments.sim import run_inprocess


def test_servo_model_is_the_simulated_boats_servo_bit_for_bit():
    """The controller's servo model and the plant's servo give the same rudder for the same commands."""
    plant = PLANT_PARAMS.parse({"rudder_rate_max_deg_s": 20.0, "rudder_lag_s": 0.1, "plant_dt_s": 0.001}, "t")
    env = CourseEnv(plant=plant, step_s=0.001)
    env.reset(seed=0)
    lag_a, rate_step = servo.servo_constants(0.1, plant.rudder_rate_max_rad_s, 0.001)
    us, limited_steps = 0.0, 0
    for k in range(8000):  # +-10 deg every 2 s: 1 s on the 20 deg/s rate limit, then the lag
        cmd = deg_to_rad(10.0 if (k // 2000) % 2 == 0 else -10.0)
        env.step(cmd)
        us, limited = servo.servo_step(us, cmd, lag_a, rate_step)
        limited_steps += limited
        assert us == env.rudder_rad
    assert 2000 < limited_steps < 6000  # rate-limited for part of each swing only


def test_an_ideal_servo_model_is_the_identity():
    lag_a, rate_step = servo.servo_constants(0.0, 0.0, 0.001)
    assert servo.servo_step(0.1, 0.5, lag_a, rate_step) == (0.5, False)


def test_observer_gains_from_bandwidth_and_damping():
    k1, k2 = observer.gains_from_bandwidth(5.0, 0.7)
    assert (k1, k2) == pytest.approx((7.0, 25.0))
    # the paper's k1 = 1, k2 = 30 is a lightly damped observer: zeta = k1 / (2 sqrt k2) = 0.09
    assert 1.0 / (2.0 * math.sqrt(30.0)) == pytest.approx(0.0913, abs=1e-4)


def test_boundary_layer_follows_the_servo_bandwidth():
    w0 = 0.005
    assert robust.boundary_layer_width(w0, 2.0, 5.0, 0.3, 0.4, 0.6, 0.0, 0.3) == w0  # ideal servo: as given
    assert robust.boundary_layer_width(w0, 2.0, 5.0, 0.3, 0.4, 0.6, 0.1, 0.0) == w0  # rule off
    w = robust.boundary_layer_width(w0, 2.0, 5.0, 0.3, 0.4, 0.6, 0.1, 0.3)
    # the robust term's yaw-rate loop k_r K / T crosses over at 0.3 / lag
    k_r = (0.3 * 0.6 / 0.4) * 2.0 * 5.0 / w
    assert k_r * 0.4 / 0.6 == pytest.approx(0.3 / 0.1)


def test_servo_time_constant_counts_the_rate_limit_where_it_binds():
    """docs/paper-fidelity.md section 11: a 35 deg swing at 5 deg/s (the Mariner's gear) takes 7 s, longer
    than its 1 s lag; a 1 deg swing does not reach the rate limit; no rate limit, the lag."""
    assert robust.servo_time_constant(1.0, math.radians(5.0), math.radians(35.0)) == pytest.approx(7.0)
    assert robust.servo_time_constant(1.0, math.radians(5.0), math.radians(1.0)) == 1.0
    assert robust.servo_time_constant(0.1, 0.0, math.radians(35.0)) == 0.1
    assert robust.servo_time_constant(0.1, math.inf, math.radians(35.0)) == 0.1


def test_printed_bandwidth_never_goes_negative():
    """wn_max below pi/18 gave wn < 0 at larger errors, a rudder of the wrong sign."""
    for e_deg in (0.0, 3.0, 6.0, 9.0, 9.9):
        wn, _ = tlc.bandwidth_printed(deg_to_rad(e_deg), 0.0, 0.1, math.pi / 18)
        assert wn >= tlc.WN_FLOOR_RATIO * 0.1 > 0.0
    vehicle = VEHICLE_PARAMS.parse({}, "t")
    ctrl = VbacController(VBAC_PARAMS.parse({"wn_max_rad_s": 0.1}, "t"), vehicle)
    ctrl.update(0.0, deg_to_rad(-9.0), 0.0, 0.0)
    cmd = ctrl.update(0.5, deg_to_rad(-9.0), 0.0, 0.0)
    assert cmd.rudder_rad > 0.0  # 9 deg to port of the target: rudder to starboard


def test_a_huge_finite_yaw_rate_is_a_clear_error_not_an_overflow():
    ctrl = VbacController(VBAC_PARAMS.parse({}, "t"), VEHICLE_PARAMS.parse({}, "t"))
    with pytest.raises(ValueError, match="yaw rate"):
        ctrl.update(0.0, 0.0, 1e200, 0.0)


def _servo_vehicle():
    return VEHICLE_PARAMS.parse({"rudder_rate_max_deg_s": 20.0, "rudder_lag_s": 0.1}, "t")


@pytest.mark.parametrize("bumpless, max_jump_deg", [(True, 1.0), (False, None)])
def test_restart_after_a_gap_is_bumpless(bumpless, max_jump_deg):
    """A gap longer than max_gap_s restarts the controller: bumpless, it starts from the rudder it held."""
    p = load_preset("vbac").params.replace("t", bumpless=bumpless)
    ctrl = VbacController(p, _servo_vehicle())
    t, course, rate = 0.0, 0.0, 0.0
    target = deg_to_rad(60.0)
    for _ in range(150):  # a big course change: the rudder is well off neutral
        cmd = ctrl.update(t, course, rate, target)
        t += 0.02
    before = cmd.rudder_rad
    assert abs(rad_to_deg(before)) > 5.0
    after = ctrl.update(t + 2.0, course, rate, target).rudder_rad  # 2 s gap: a restart
    assert ctrl.resets == 1
    jump = abs(rad_to_deg(after - before))
    if max_jump_deg is not None:
        assert jump < max_jump_deg
    else:
        assert jump > 5.0  # what it did before: a start from zero


@pytest.mark.parametrize("name", ["realistic", "strong-realistic"])
def test_default_vbac_has_no_limit_cycle_on_the_realistic_boat(name):
    """The default limit-cycled on both (rudder on its rate limit 97-99% of the run, about 2,000 deg)."""
    scen = load_scenario(name)
    calm = run_inprocess(calm_scenario(scen), load_preset("vbac"))
    tail = {k: v for k, v in calm.summary.items() if k.startswith("tail_")}
    assert not metrics.is_limit_cycle(tail)
    assert calm.summary["rudder_tv_deg"] < 200.0  # a settled boat in calm water barely moves its rudder


def test_paper_scenarios_do_not_see_the_real_boat_changes():
    """weak and strong have an ideal servo: the servo model is the identity and nothing changes."""
    on = load_preset("vbac")
    off = load_preset("vbac")
    off.params = off.params.replace("t", servo_aware=False, rb_layer_ratio=0.0, bumpless=False)
    for name in ("weak", "strong"):
        scen = load_scenario(name)
        assert run_inprocess(scen, on).summary["itae_deg_s2"] == run_inprocess(scen, off).summary["itae_deg_s2"]


# The model identified from lanxin's identification manoeuvre (docs/hulls.json, tools/hulls.py): eq. (1) and
# the steering gear found (19.98 deg/s, 0.081 s lag); the true steering gear is 20 deg/s, 0.1 s.
_LANXIN_IDENTIFIED = {"K_per_s": 0.306871, "T_s": 0.463555, "alpha_s2_rad2": 0.884515, "rudder_max_deg": 35.0}
_LANXIN_GEAR = {"rudder_rate_max_deg_s": 19.98, "rudder_lag_s": 0.0813}


def _hull_step(hull: str, step_deg: float, nominal: dict):
    zz = load_scenario(f"ident-{hull}")
    veh = VEHICLE_PARAMS.parse(nominal, "<identified>")
    res = run_inprocess(hulls.course_change(hull, step_deg, veh, zz), load_preset("vbac"), nominal=veh)
    k = hull_scales(zz.vehicle)[0] / hulls.REF_TAU_S
    return hulls.judge(res, step_deg, hulls.TAIL_S * k)


def test_vbac_told_an_ideal_servo_limit_cycles_and_told_the_identified_one_settles():
    """docs/paper-fidelity.md section 9: tools/hulls.py's calm 10 deg change on lanxin. Told the identified
    model without its steering gear (VEH_RUD_RATE = VEH_RUD_LAG = 0, as the identified vehicle was built
    before), vbac's robust boundary layer collapses to rb_width (a near-relay) and the rudder runs at the
    20 deg/s rate limit through the tail (the duty governor slows it to about its 5 deg/s, but it still cycles);
    told the identified steering gear it settles."""
    untold = _hull_step("lanxin", 10.0, _LANXIN_IDENTIFIED)
    told = _hull_step("lanxin", 10.0, {**_LANXIN_IDENTIFIED, **_LANXIN_GEAR})
    print(f"\nrudder travel: untold {untold['rudder_tv_deg']:.0f} deg, told {told['rudder_tv_deg']:.0f} deg")
    assert untold["limit_cycle"] and untold["rudder_tv_deg"] > 5.0 * told["rudder_tv_deg"]
    assert told["passed"] and told["rudder_tv_deg"] < 100.0


def test_vbac_settles_on_the_otter_at_45_deg_linearized_about_the_nominal_trajectory():
    """docs/paper-fidelity.md section 10: K(t) of eq. (18) at the measured yaw rate on the Otter (alpha = 32)
    feeds the rate error back positively (+4.3 rad per rad/s at 17 deg/s, cancelling the hull's own damping)
    and the 45 deg change limit-cycles (the course swings +-25 deg); the default's ``auto`` linearizes about
    the nominal trajectory x2d there, as eq. (5) defines A(t), and it settles without overshoot."""
    gear = {"K_per_s": 2.10937, "T_s": 0.997101, "alpha_s2_rad2": 31.9794, "rudder_max_deg": 35.0,
            "rudder_lag_s": 0.09944}
    zz = load_scenario("ident-otter")
    veh = VEHICLE_PARAMS.parse(gear, "<identified>")
    tail_s = hulls.TAIL_S * hull_scales(zz.vehicle)[0] / hulls.REF_TAU_S
    judged = {}
    for mode in ("auto", "measured"):
        p = load_preset("vbac")
        p.params = p.params.replace("t", linearize_about=mode)
        res = run_inprocess(hulls.course_change("otter", 45.0, veh, zz), p, nominal=veh)
        judged[mode] = hulls.judge(res, 45.0, tail_s)
    assert load_preset("vbac").params.linearize_about == "auto"
    assert judged["auto"]["passed"] and judged["auto"]["overshoot_share"] < 0.02
    assert judged["auto"]["rudder_tv_deg"] < 300.0
    assert judged["measured"]["limit_cycle"] and judged["measured"]["overshoot_share"] > 0.5


def test_duty_governor_step_averages_the_rudder_speed_and_holds_its_scale_in_bounds():
    from usv_mav.control.vbac import duty_governor_step

    h, tau, target, ln_min = 0.001, 20.0, math.radians(5.0), math.log(0.05)
    duty, ln_s = 0.0, 0.0
    for _ in range(int(20.0 / h)):  # 20 s of 10 deg/s: the average gets 1 - 1/e of the way, the scale falls
        duty, ln_s = duty_governor_step(duty, ln_s, math.radians(10.0) * h, h, target, tau, ln_min)
    assert math.degrees(duty) == pytest.approx(10.0 * (1.0 - math.exp(-1.0)), rel=1e-3)
    assert ln_min < ln_s < 0.0
    for _ in range(int(200.0 / h)):  # held there: the scale stops at its floor, never below
        duty, ln_s = duty_governor_step(duty, ln_s, math.radians(10.0) * h, h, target, tau, ln_min)
    assert ln_s == ln_min
    for _ in range(int(200.0 / h)):  # a still rudder: the scale comes back to 1 and stays there
        duty, ln_s = duty_governor_step(duty, ln_s, 0.0, h, target, tau, ln_min)
    assert ln_s == 0.0 and math.degrees(duty) < 0.01


def test_the_duty_governor_holds_the_rudder_to_its_target_in_a_heavy_sea():
    """strong-realistic's sea: without the governor the default's rudder moves 6.5 deg/s on average over the last
    60 s; asked for 3 deg/s it moves within 15 % of that, and with the governor off nothing else changes."""
    sc = load_scenario("strong-realistic")
    p = load_preset("vbac")

    def late_speed(**over):
        run = run_inprocess(sc, p, p.cls(p.params.replace("<test>", **over), sc.controller_vehicle()))
        t, ru = run.trace["t_s"], run.trace["rudder_deg"]
        late = t >= 40.0
        return float(np.abs(np.diff(ru[late])).sum() / (t[late][-1] - t[late][0])), run

    free, off = late_speed(duty_target_deg_s=0.0)
    held, _ = late_speed(duty_target_deg_s=3.0)
    print(f"\nlate rudder speed: governor off {free:.2f} deg/s, target 3: {held:.2f} deg/s")
    assert free > 6.0 and held == pytest.approx(3.0, rel=0.15)
    assert np.all(off.trace["sig_duty_scale"] == 1.0) and np.all(off.trace["sig_duty_deg_s"] == 0.0)


def _corners_53(**over) -> tuple[float, bool, float]:
    """train-corners condition 53 with vbac and ``over``: (ITAE, calm-twin limit cycle, the servo model's lag at
    the end of the run)."""
    spec = load_campaign("train-corners")
    sc = spec.scenario(spec.condition(53))
    p = load_preset("vbac")
    ctrl = p.cls(p.params.replace("<test>", **over), sc.controller_vehicle())
    full = run_inprocess(sc, p, ctrl)
    calm = calm_scenario(sc)
    lc = metrics.is_limit_cycle(run_inprocess(calm, p, p.cls(ctrl.p, calm.controller_vehicle())).summary)
    return full.summary["itae_deg_s2"], lc, float(full.trace["sig_servo_lag_s"][-1])


def test_the_servo_model_learns_a_gear_slower_than_told_and_the_limit_cycle_goes():
    """train-corners condition 53 (a 10 deg/s gear with a 0.3 s lag, told 20 deg/s and 0.1 s; K 1.5x the
    nominal). Planning with the servo as told (servo_lag_adapt_s 0), vbac limit-cycles in the calm twin. The
    default adapts the model's lag while the model is on its rate limit (docs/paper-fidelity.md section 15):
    it learns a lag of at least twice the told one and settles, its ITAE down more than 5x. The governor also
    slowing the servo model (duty_servo_exp 0.5, an operator setting rejected as a default on hulls-train)
    settles it too."""
    assert load_preset("vbac").params.servo_lag_adapt_s == 5.0 and load_preset("vbac").params.duty_servo_exp == 0.0
    told = _corners_53(servo_lag_adapt_s=0.0)
    adapted = _corners_53()
    slowed = _corners_53(servo_lag_adapt_s=0.0, duty_servo_exp=0.5)
    print(f"\ntrain-corners 53: as told ITAE {told[0]:.0f} limit cycle {told[1]}; adapted ITAE {adapted[0]:.0f} "
          f"limit cycle {adapted[1]}, lag {adapted[2]:.2f} s; slowed ITAE {slowed[0]:.0f} limit cycle {slowed[1]}")
    assert told[1] and told[2] == pytest.approx(0.1)
    assert not adapted[1] and adapted[0] < told[0] / 5.0 and adapted[2] >= 0.2
    assert not slowed[1] and slowed[0] < told[0] / 5.0


def _synthetic_gear(extra_true_s: float, gate: bool, steps: int = 3000, dt_s: float = 0.02, noise: float = 0.0):
    """The lag adaptation driven by a disturbance estimate that is exactly what a gear extra_true_s slower than
    the model leaves, -(K/T) extra u_s', with a 0.2 Hz rudder swing of 20 deg (plus white noise in d^)."""
    K, T = 0.4, 0.6
    srv = servo.UNSET_SRV
    rng = np.random.default_rng(3)
    us_prev = 0.0
    for k in range(1, steps + 1):
        us = math.radians(20.0) * math.sin(2 * math.pi * 0.2 * k * dt_s)
        rate = (us - us_prev) / dt_s
        lag_model = 0.1 + srv[0]
        d = -(K / T) * (0.1 + extra_true_s - lag_model) * rate + noise * rng.standard_normal()
        srv = servo.lag_adaptation_step(srv, d, dt_s, 5.0, K, T, 1.0)
        srv = servo.lag_regressor(srv, us_prev, us, dt_s, K, T, gate)
        us_prev = us
    return srv[0]


def test_the_lag_adaptation_finds_the_missing_lag_only_while_gated_and_stays_in_its_bounds():
    """servo.lag_adaptation_step: with d^ = -(K/T) dtau u_s' the extra lag converges to dtau (within 5 % after
    60 s at tau 5 s), noise in d^ or not; with the gate shut (the model never on its rate limit) it stays 0; a
    gear faster than told (dtau < 0) leaves it at 0, and it never passes its bound."""
    assert _synthetic_gear(0.3, True) == pytest.approx(0.3, rel=0.05)
    assert _synthetic_gear(0.3, True, noise=math.radians(2.0)) == pytest.approx(0.3, rel=0.05)
    assert _synthetic_gear(0.3, False) == 0.0
    assert _synthetic_gear(-0.05, True) == 0.0
    assert _synthetic_gear(5.0, True) == 1.0


def test_an_ideal_servo_model_passes_the_command_on_exactly():
    """servo_step with no lag and no rate limit returns the command itself, not rudder + (command - rudder),
    which differs in the last bit for these two values: a chattering run amplified that bit into another
    trajectory (the ablation's 'signals in degrees' reading of vbac-paper, 8815.9 -> 5943.1 deg*s^2 on weak)."""
    r, c = 0.34055830684172717, -0.23602472870528707
    assert r + (c - r) != c
    lag_a, rate_step = servo.servo_constants(0.0, 0.0, 0.001)
    assert servo.servo_step(r, c, lag_a, rate_step) == (c, False)
    lag_a, rate_step = servo.servo_constants(0.1, deg_to_rad(20.0), 0.001)
    u, limited = servo.servo_step(r, c, lag_a, rate_step)
    assert limited and u == pytest.approx(r - deg_to_rad(20.0) * 0.001, abs=1e-15)
