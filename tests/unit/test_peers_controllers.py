"""The peers: ArduPilot Rover-style cascade and linear ADRC, behind the same Controller interface."""

import math
import sys

import pytest

from sim_vehicle.scenario import Scenario, load_scenario
from tests.helpers import ROOT
from usv_mav.autopilot.presets import load_preset, load_vehicle
from usv_mav.common.errors import ConfigError
from usv_mav.common.units import DEG_TO_RAD, RAD_TO_DEG
from usv_mav.control import CONTROLLERS
from usv_mav.control.cascade import commissioned_gains
from usv_mav.experiments.sim import run_inprocess

VEHICLE = load_vehicle()


def build(kind, **edge):
    cls = CONTROLLERS.get(kind)
    return cls(cls.TABLE.parse(edge, "<test>"), VEHICLE)


def test_both_are_registered_with_presets_and_sane_tunables():
    for kind in ("cascade", "adrc"):
        cls = CONTROLLERS.get(kind)
        assert load_preset(kind).kind == kind
        assert cls.TUNABLES, kind
        for t in cls.TUNABLES:
            p = cls.TABLE.by_key[t.key]  # every tunable is a declared parameter ...
            assert 0 < t.lo < t.hi, t.key  # ... searched on a log scale over positive bounds ...
            assert p.lo <= t.lo and t.hi <= p.hi, t.key  # ... inside its declared range
            assert p.doc and p.unit


# -- cascade ------------------------------------------------------------------------------------------

def test_cascade_rate_target_obeys_p_gain_rate_limit_and_stopping_distance():
    acc_deg, rmax_deg, ang_p = 5.0, 20.0, 2.0
    c = build("cascade", ang_p=ang_p, rat_max_deg_s=rmax_deg, acc_max_deg_s2=acc_deg)
    acc, rmax = acc_deg * DEG_TO_RAD, rmax_deg * DEG_TO_RAD
    # P binds below 2 acc / P^2 = 2.5 deg, the stopping distance up to rmax^2 / (2 acc) = 40 deg, then rmax.
    for e_deg, binding in ((1.0, "p"), (10.0, "stop"), (60.0, "rmax")):
        c.reset()
        e = e_deg * DEG_TO_RAD
        got = c.update(0.0, 0.0, 0.0, e).signals["rate_des_rad_s"]
        expect = {"p": ang_p * e, "stop": math.sqrt(2 * e * acc), "rmax": rmax}
        assert got == pytest.approx(expect[binding], rel=1e-12), e_deg
        assert got == pytest.approx(min(expect.values()), rel=1e-12)
        # and negative errors mirror it
        c.reset()
        assert c.update(0.0, 0.0, 0.0, -e).signals["rate_des_rad_s"] == pytest.approx(-got, rel=1e-12)


def test_cascade_rate_target_is_slew_limited_by_accel_max():
    acc_deg = 30.0
    c = build("cascade", ang_p=5.0, acc_max_deg_s2=acc_deg, rat_max_deg_s=100.0)
    tgt = [c.update(k * 0.02, 0.0, 0.0, 90 * DEG_TO_RAD).signals["rate_tgt_rad_s"] for k in range(20)]
    steps = [b - a for a, b in zip(tgt, tgt[1:])]
    assert all(s == pytest.approx(acc_deg * DEG_TO_RAD * 0.02, rel=1e-9) for s in steps)


def test_cascade_feed_forward_alone_gives_the_steady_turn_it_is_asked_for():
    # rudder = u_M * ff * r_tgt with P = I = D = 0: a hand check of the normalised output.
    c = build("cascade", ang_p=1.0, rat_ff=3.0, rat_p=0.0, rat_i=0.0, acc_max_deg_s2=0.0, rat_flte_hz=0.0)
    cmd = c.update(0.0, 0.0, 0.0, 5 * DEG_TO_RAD)
    assert cmd.rudder_rad == pytest.approx(VEHICLE.rudder_max_rad * 3.0 * 1.0 * 5 * DEG_TO_RAD, rel=1e-12)


def test_cascade_integrator_is_frozen_while_the_rudder_is_at_its_limit():
    # A yaw rate that never comes: the integrator winds until the rudder hits its limit, then stops.
    c = build("cascade", ang_p=1.0, rat_ff=0.0, rat_p=2.0, rat_i=5.0, rat_imax=1.0, acc_max_deg_s2=0.0)
    i_vals, rudders = [], []
    for k in range(200):
        cmd = c.update(k * 0.02, 0.0, 0.0, 10 * DEG_TO_RAD)
        i_vals.append(cmd.signals["i"])
        rudders.append(cmd.rudder_rad)
    at_limit = [k for k, r in enumerate(rudders) if abs(r) >= VEHICLE.rudder_max_rad - 1e-12]
    assert at_limit, "the rudder should reach its limit"
    k0 = at_limit[0]
    steer_unsat = c.last.signals["steer"]
    assert 1.0 <= steer_unsat < 1.05  # overshoots the limit by at most the last internal step's growth
    assert i_vals[-1] == i_vals[k0 + 1] and i_vals[k0] > i_vals[k0 - 5]  # grew before, frozen after
    # ... and it unwinds once the error reverses (it may always move toward zero)
    i_before = c.last.signals["i"]
    for k in range(200, 210):
        cmd = c.update(k * 0.02, 30 * DEG_TO_RAD, 0.5, 0.0)
    assert cmd.signals["i"] < i_before


DEFAULTS = "cascade-defaults"  # configs/references: ArduPilot's gains, untuned


def test_cascade_with_ardupilot_defaults_matches_the_independent_study():
    # docs: "With ArduPilot Rover's default steering gains the same cascade gets about 7700 / 22000".
    itae = {s: run_inprocess(load_scenario(s), load_preset(DEFAULTS)).summary["itae_deg_s2"]
            for s in ("weak", "strong")}
    assert itae["weak"] == pytest.approx(7700, rel=0.05)
    assert itae["strong"] == pytest.approx(22000, rel=0.05)


def test_the_cascade_preset_is_commissioned_from_lanxins_model():
    """configs/controllers/cascade.yaml holds commissioned_gains of lanxin with the `realistic` scenario's
    steering gear (4 digits): the steady turn at full rudder, the yaw acceleration from rest, the quick tune's
    FF / P / I, and the heading gain of a loop damped at 0.707; what the gains are not derived from stays
    ArduPilot's default."""
    v = load_scenario("realistic").controller_vehicle()  # lanxin, told its 0.1 s gear
    assert (v.K_per_s, v.T_s, v.alpha_s2_rad2) == (0.4, 0.6, 1.0)
    want = commissioned_gains(v.K_per_s, v.T_s, v.alpha_s2_rad2, v.rudder_max_rad, v.rudder_lag_s)
    p = load_preset("cascade").params
    for key, value in want.items():
        assert getattr(p, key) == pytest.approx(value, rel=1e-4), key
    assert v.rudder_lag_s == pytest.approx(0.1) and p.rat_max_rad_s * RAD_TO_DEG == pytest.approx(13.29, abs=0.01)
    assert p.rat_ff == pytest.approx(0.9 / (v.K_per_s * v.rudder_max_rad), rel=1e-4) and p.rat_p == p.rat_i
    # 1 / (4 zeta^2 (T / (1 + K u_M P) + lag)): the lag a 0.707-damped heading loop allows, here 0.514 s
    assert 1.0 / p.ang_p == pytest.approx(4 * 0.707 ** 2 * (0.6 / (1 + 0.4 * v.rudder_max_rad * p.rat_p) + 0.1),
                                          rel=1e-4)
    defaults = load_preset(DEFAULTS).params
    for key in ("rat_imax", "rat_d", "rat_fltt_hz", "rat_flte_hz", "rat_fltd_hz", "dt_internal_s", "max_gap_s"):
        assert p.edge[key] == defaults.edge[key], key


# -- ADRC ---------------------------------------------------------------------------------------------

def test_adrc_observer_estimates_a_constant_disturbance_and_removes_the_error():
    scen = load_scenario("weak").with_overrides(duration_s=30.0)
    scen = Scenario(scen.name, "", scen.vehicle, scen.run, scen.plant,
                           {"kind": "constant", "value_deg_s2": 2.0}, scen.source)
    res = run_inprocess(scen, load_preset("adrc"))
    tr = res.trace
    late = tr["t_s"] > 25.0
    assert max(abs(tr["error_deg"][late])) < 1e-3
    # z3 estimates f = (1 + Delta) f2 + d + (K/T)(true - b0 u) = d at rest: 2 deg/s^2
    assert tr["sig_z3_deg_s2"][late].mean() == pytest.approx(2.0, rel=0.01)
    # z1, z2 track the course and its rate
    assert max(abs(tr["sig_z1_deg"][late] - tr["course_deg"][late])) < 1e-3


def test_adrc_gains_follow_the_bandwidth_parameterisation():
    # With z3 = 0 and the state at rest, u = w_c^2 e / b0 (b0 = b0_scale K/T).
    wc, scale = 0.7, 1.5
    c = build("adrc", wc_rad_s=wc, b0_scale=scale, wo_rad_s=5.0)
    e = 2 * DEG_TO_RAD
    cmd = c.update(0.0, 0.0, 0.0, e)
    b0 = scale * VEHICLE.K_per_s / VEHICLE.T_s
    assert cmd.rudder_rad == pytest.approx(wc * wc * e / b0, rel=1e-12)
    assert cmd.signals["u0_rad_s2"] == pytest.approx(wc * wc * e, rel=1e-12)


def test_adrc_observer_poles_are_at_minus_w_o():
    # With the course measured at 0 and the rudder held at 0, the ESO is z' = A z with
    # A = [[-3w, 1, 0], [-3w^2, 0, 1], [-w^3, 0, 0]], characteristic polynomial (s + w)^3, integrated by
    # forward Euler at the internal step: z_k = (I + h A)^k z_0. Check both against the controller.
    import numpy as np

    w, h = 6.0, 1e-4
    c = build("adrc", wo_rad_s=w, wc_rad_s=0.01, dt_internal_s=h)
    c.update(0.0, 0.0, 0.0, 0.0)
    c._z1 = 1e-3  # an initial estimate error on the course
    z1 = []
    for _ in range(100):
        c._u = 0.0  # hold the rudder at zero so only the observer moves
        c._advance(100, h, 0.0, 0.0, 0.0)
        z1.append(c._z1)
    A = np.array([[-3 * w, 1, 0], [-3 * w * w, 0, 1], [-w ** 3, 0, 0]])
    assert np.allclose(np.poly(A), np.poly([-w, -w, -w]))
    step = np.eye(3) + h * A
    expect = [(np.linalg.matrix_power(step, 100 * (k + 1)) @ np.array([1e-3, 0.0, 0.0]))[0] for k in range(100)]
    assert np.allclose(z1, expect, rtol=1e-9, atol=1e-15)
    assert abs(z1[-1]) < 1e-3 * 0.02  # decayed after 1 s = 6 time constants


# -- the common interface -------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["cascade", "adrc"])
def test_time_comes_only_from_arguments_and_reset_reproduces(kind):
    c = load_preset(kind).build(VEHICLE)
    seq = [(k * 0.02, 0.01 * math.sin(0.3 * k), 0.02 * math.cos(0.2 * k), 0.17) for k in range(300)]
    first = [c.update(*s).rudder_rad for s in seq]
    c.reset()
    again = [c.update(*s).rudder_rad for s in seq]
    assert first == again
    # another call rate works the same way (internal states advance with the fixed internal step)
    c.reset()
    last = None
    for k in range(600):
        last = c.update(k * 0.01, 0.01 * math.sin(0.15 * k), 0.02 * math.cos(0.1 * k), 0.17)
    assert math.isfinite(last.rudder_rad) and c.state_is_sane()


@pytest.mark.parametrize("kind", ["cascade", "adrc"])
def test_every_declared_signal_is_exposed_and_finite(kind):
    cls = CONTROLLERS.get(kind)
    c = load_preset(kind).build(VEHICLE)
    cmd = c.update(0.0, 0.0, 0.0, 0.2)
    cmd = c.update(0.02, 0.001, 0.01, 0.2)
    assert set(cmd.signals) == set(cls.SIGNALS)
    assert all(math.isfinite(v) for v in cmd.signals.values())
    assert abs(cmd.rudder_rad) <= VEHICLE.rudder_max_rad
    # a gap longer than max_gap_s restarts the controller
    c.update(10.0, 0.0, 0.0, 0.2)
    assert c.resets == 1


@pytest.mark.parametrize("preset", ["cascade", "adrc"])
def test_update_costs_under_200_us_median(preset):
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_core

    res = bench_core.controller_cost(preset, duration_s=10.0)
    assert res["median_us"] < 200.0, res


def test_degrees_only_at_the_edge():
    p = load_preset(DEFAULTS).params
    assert p.acc_max_rad_s2 == pytest.approx(120.0 * DEG_TO_RAD)
    assert p.rat_max_rad_s * RAD_TO_DEG == pytest.approx(120.0)


def test_a_bad_controller_name_lists_the_presets_and_the_references():
    with pytest.raises(ConfigError, match=r"^controller = 'cascade-default': no such file or bundled name; "
                                          r"expected a \.yaml path or one of .*cascade-tuned.*cascade-defaults"):
        load_preset("cascade-default")
