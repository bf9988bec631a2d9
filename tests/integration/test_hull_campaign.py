"""The hulls campaign (issue 15): the bundled hulls-train spec draws T over more than two orders of magnitude,
every preset is scaled to each condition's (true) hull by the relative-gain rule, the runs run, and the
compiled path gives the plain path's rows. Cheap: the bundled ranges with runs 10x shorter, three conditions
(the fastest, a middle and the slowest hull of the first 40), one controller per check."""

from __future__ import annotations

import math

import pytest

from tests.integration.test_campaign import _bad, small
from usv_mav.autopilot import scaling
from usv_mav.autopilot.presets import load_preset, load_vehicle
from usv_mav.autopilot.scaling import GEAR_LAG_SHARE_MAX, hull_scales, loop_scales
from usv_mav.cli.sitl import main
from usv_mav.common.configfiles import resolve
from usv_mav.common.errors import ConfigError
from usv_mav.experiments import fastsim
from usv_mav.experiments.campaign import runner
from usv_mav.experiments.campaign.spec import load_campaign
from usv_mav.experiments.compare import load_spec
from usv_mav.experiments.sim import make_autopilot

FIRST = 40


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    """hulls-train with every run 10x shorter (the draws, and so the hulls, are the bundled spec's)."""
    text = resolve("campaigns", "hulls-train").read_text()
    assert "run.duration_s: {choice: [140.6]" in text
    p = tmp_path_factory.mktemp("hulls") / "hulls-short.yaml"
    p.write_text(text.replace("run.duration_s: {choice: [140.6]", "run.duration_s: {choice: [14.06]"))
    return load_campaign(p)


def _picked(spec):
    conds = sorted(spec.conditions(FIRST), key=lambda c: c.values["vehicle.T_s"])
    return [conds[0], conds[len(conds) // 2], conds[-1]]


def test_the_hulls_span_two_orders_of_magnitude_and_follow_their_time_constant(spec):
    bundled = load_campaign("hulls-train")
    assert bundled.nominal == "true" and bundled.role == "train"
    ts = [c.values["vehicle.T_s"] for c in bundled.conditions(FIRST)]
    assert min(ts) >= 0.3 and max(ts) <= 100.0 and max(ts) / min(ts) >= 100.0
    for c in bundled.conditions(FIRST):  # each range follows T as the YAML says
        v, t = c.values, c.values["vehicle.T_s"]
        assert 0.185 <= v["vehicle.K_per_s"] * t ** 0.15 <= 0.74
        assert 1.3 <= v["vehicle.alpha_s2_rad2"] / t ** 1.85 <= 5.2
        assert 10.8 <= v["plant.rudder_rate_max_deg_s"] * t ** 0.3333 <= 33.7
        assert v["run.duration_s"] == pytest.approx(140.6 * t ** 0.6667)
    # the same hulls in the short spec, only shorter runs
    for c in _picked(spec):
        b = bundled.condition(c.index).values
        assert {k: x for k, x in c.values.items() if k != "run.duration_s"} == \
            {k: x for k, x in b.items() if k != "run.duration_s"}


def test_every_condition_scales_the_preset_to_its_own_hull(spec):
    """The autopilot is told the true hull; the pid's kp follows the rudder scale u_ref, adrc's bandwidth 1/tau
    (at scaling.loop_scales: the hull's, or its steering gear's where that is the slower)."""
    pid, _ = load_spec("pid-tuned", "realistic")
    adrc, _ = load_spec("adrc", "realistic")
    fast, _, slow = (spec.scenario(c) for c in _picked(spec))
    assert slow.vehicle.T_s / fast.vehicle.T_s >= 100.0
    for scen in (fast, slow):
        assert scen.controller_vehicle().edge["T_s"] == scen.vehicle.edge["T_s"]  # nominal = true hull
    tau_f, u_f, _ = loop_scales(fast.controller_vehicle())  # the hull's scales, or its steering gear's
    tau_s, u_s, _ = loop_scales(slow.controller_vehicle())
    assert tau_s / tau_f > 10.0
    kp = [make_autopilot(s, pid).controller.p.edge["kp"] for s in (fast, slow)]
    assert kp[1] / kp[0] == pytest.approx(u_s / u_f, rel=1e-9)
    wc = [make_autopilot(s, adrc).controller.p.edge["wc_rad_s"] for s in (fast, slow)]
    assert wc[1] / wc[0] == pytest.approx(tau_f / tau_s, rel=1e-9)


@pytest.mark.skipif(not fastsim.available(), reason="numba not installed")
def test_compiled_rows_equal_plain_rows_on_hull_conditions(spec, monkeypatch):
    conds = _picked(spec)
    compiled = [runner.run_pair(spec, c, spec.controllers.index("pid-tuned")) for c in conds]
    assert all(math.isfinite(r["itae_deg_s2"]) and r["run_duration_s"] > 0 for r in compiled)
    plain_run = runner.run_inprocess
    monkeypatch.setattr(runner, "run_inprocess", lambda *a, **k: plain_run(*a, **k, compiled=False))
    plain = [runner.run_pair(spec, c, spec.controllers.index("pid-tuned")) for c in conds]
    for a, b in zip(compiled, plain):
        assert a.keys() == b.keys()
        for k in a:
            assert a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])) or \
                a[k] == pytest.approx(b[k], rel=1e-9, abs=1e-9), k


def test_a_bad_following_range_stops_with_one_line(tmp_path, capsys):
    good = small(tmp_path).read_text()
    err = _bad(tmp_path, capsys, good.replace(
        "vehicle.K_per_s: {scale: [0.5, 1.5]}",
        "vehicle.T_s: {loguniform: [0.3, 100.0]}\n"
        "  vehicle.K_per_s: {loguniform: [0.2, 0.8], follows: {vehicle.T_s: -5}}"))
    assert "vary.vehicle.K_per_s.follows: K_per_s = 2e-11: expected a number in [0.001, 100]" in err


@pytest.mark.parametrize("campaign", ["hulls-train", "hulls-heldout"])
def test_every_controller_can_be_scaled_to_every_hull_of_the_first_300_conditions(campaign):
    """A scaled value outside its declared range stops a campaign with one line: vbac-tuned, scaled from the
    plant it was tuned on, needed ref_wf_rad_s 0.043 on the slowest hulls (T ~100 s) below the 0.05 declared."""
    spec = load_campaign(campaign)
    presets = [load_spec(name, None)[0] for name in spec.controllers]
    for cond in spec.conditions(300):
        told = spec.scenario(cond).controller_vehicle()
        for p in presets:
            p.params_for(told)  # raises ConfigError (one line) when a value leaves its range


def test_a_campaign_runs_every_pair_with_its_service_settings(spec, tmp_path, capsys):
    """``service`` (or ``usv-sitl campaign --service``): the boat config's yaw damper in every run of the
    campaign; another digest (another campaign's rows); a bad value or table is one line."""
    damped = load_campaign(spec.source, service={"damper": {"share": 1.0}})
    assert damped.service == {"damper": {"share": 1.0}} and spec.service == {}
    assert damped.digest() != spec.digest()
    slow = _picked(spec)[-1]  # the slowest hull of the first 40: tau < T, so the damper acts
    i = spec.controllers.index("adrc-tuned")
    off, on = runner.run_pair(spec, slow, i), runner.run_pair(damped, slow, i)
    assert off["itae_deg_s2"] != on["itae_deg_s2"] and off["rudder_tv_deg"] != on["rudder_tv_deg"]
    fast = _picked(spec)[0]  # the fastest: tau = T, nothing to damp
    assert runner.run_pair(spec, fast, i)["itae_deg_s2"] == runner.run_pair(damped, fast, i)["itae_deg_s2"]
    with pytest.raises(ConfigError, match=r"service.damper: share = 5: expected a number in \[0, 1\]"):
        load_campaign(spec.source, service={"damper": {"share": 5}})
    with pytest.raises(ConfigError, match=r"service: unknown key 'dmp'; allowed: turn, damper"):
        load_campaign(spec.source, service={"dmp": {"share": 1}})
    for bad, says in (("damper", "--service 'damper': expected TABLE.KEY=VALUE"),
                      ("damper.share=2", "service.damper: share = 2: expected a number in [0, 1]")):
        assert main(["campaign", spec.source, "--out", str(tmp_path / "o"), "--service", bad, "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and says in err, err


def test_a_steering_gear_slower_than_the_design_sets_the_time_scale():
    """usv_mav.autopilot.scaling.loop_scales: the hull's tau while the told gear's lag is within
    GEAR_LAG_SHARE_MAX tau; beyond, the gear's lag / GEAR_LAG_SHARE_MAX, with the rudder scale taken there."""
    fast = load_vehicle("lanxin").replace("<fast hull>", T_s=0.35, K_per_s=0.45)
    tau, u_ref, u_m = hull_scales(fast)
    assert loop_scales(fast.replace("<quick gear>", rudder_lag_s=0.5 * GEAR_LAG_SHARE_MAX * tau)) == (tau, u_ref, u_m)
    slow = fast.replace("<slow gear>", rudder_lag_s=2.0 * GEAR_LAG_SHARE_MAX * tau)
    t2, u2, m2 = loop_scales(slow)
    assert t2 == pytest.approx(2.0 * tau) and m2 == u_m
    assert u2 == pytest.approx(fast.T_s / (fast.K_per_s * t2 * t2))
    # a PID's gains follow: kp as u_ref, kd as u_ref tau, ki as u_ref / tau
    pid = load_preset("pid-tuned", "realistic")
    quick, slowed = (pid.params_for(v) for v in (fast, slow))
    assert slowed.kp == pytest.approx(quick.kp / 4.0) and slowed.kd == pytest.approx(quick.kd / 2.0)
    assert slowed.ki == pytest.approx(quick.ki / 8.0)


@pytest.mark.parametrize("preset", ["vbac-tuned", "cascade-tuned", "adrc-tuned"])
def test_the_tuned_presets_do_not_limit_cycle_on_a_fast_hull_with_a_slow_steering_gear(preset, monkeypatch):
    """hulls-train condition 59 with the boat config's course change (a train-side condition; docs/hulls.md):
    T 0.35 s, a 0.135 s gear lag (0.39 tau, the presets were tuned at 0.22). Scaled to the hull's tau, each tuned
    preset limit-cycles there; scaled to the gear's time scale, none does."""
    spec = load_campaign("hulls-train", [preset], {"turn": {"rate_share": 0.5, "accel_share": 0.5},
                                                   "damper": {"share": 1.0}})
    cond = spec.condition(59)
    scen = spec.scenario(cond)
    told = scen.controller_vehicle()
    assert told.rudder_lag_s > 1.5 * GEAR_LAG_SHARE_MAX * hull_scales(told)[0]
    geared = runner.run_pair(spec, cond, 0)
    monkeypatch.setattr(scaling, "GEAR_LAG_SHARE_MAX", math.inf)  # the hull's tau alone, the rule before
    ungeared = runner.run_pair(spec, cond, 0)
    assert ungeared["limit_cycle"] and not geared["limit_cycle"]
    assert geared["rudder_tv_deg"] < ungeared["rudder_tv_deg"]
