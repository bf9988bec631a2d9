"""The compiled in-process loop (usv_mav.experiments.fastsim) runs the daemon's own kernels and decisions:
the same trace as the plain path, bit for bit, for every bundled preset; the autopilot core's other
decisions hand the run over to the plain path; without numba everything still runs."""

import numpy as np
import pytest

from sim_vehicle.scenario import Scenario, load_scenario
from usv_mav.autopilot.presets import load_preset
from usv_mav.common.configfiles import available
from usv_mav.common.errors import UsageError
from usv_mav.experiments import fastsim, hulls, sim
from usv_mav.experiments.sim import run_inprocess

pytestmark = pytest.mark.skipif(not fastsim.available(), reason="numba is in the test extra; CI runs this")

PRESETS = available("controllers")


def _same(a, b):
    assert a.trace.keys() == b.trace.keys()
    differ = [k for k in a.trace if not np.array_equal(a.trace[k], b.trace[k], equal_nan=True)]
    assert differ == []
    assert a.summary == b.summary


@pytest.mark.parametrize("scenario", ["weak", "strong"])
@pytest.mark.parametrize("preset", PRESETS)
def test_compiled_equals_plain_bit_for_bit_on_the_papers_scenarios(scenario, preset):
    # 20 s: the step, the settling and the adaptation are in it; tools/bench.py compares full 100 s runs.
    sc = load_scenario(scenario).with_overrides(duration_s=20.0)
    p = load_preset(preset, sc.name)
    plain, compiled = run_inprocess(sc, p, compiled=False), run_inprocess(sc, p, compiled=True)
    _same(plain, compiled)
    assert compiled.summary["itae_deg_s2"] == plain.summary["itae_deg_s2"]  # the issue asks 1e-9 relative


@pytest.mark.parametrize("preset", ["vbac-tuned", "cascade-tuned", "adrc-tuned", "pid-tuned"])
def test_compiled_equals_plain_with_noise_delay_servo_and_wind(preset):
    # realistic: rate-limited lagging servo, heading and rate noise, a 20 ms delay, Gauss-Markov wind + waves
    sc = load_scenario("strong-realistic").with_overrides(duration_s=20.0, seed=7)
    p = load_preset(preset, "strong-realistic")
    _same(run_inprocess(sc, p, compiled=False), run_inprocess(sc, p, compiled=True))


def test_a_controller_fault_hands_the_run_to_the_plain_path():
    # |eps| bound below the Nussbaum start eps0 = 1.87: the first update is "insane", so the autopilot core
    # resets the controller (and counts a fault) every step: a decision the compiled loop leaves to the plain path
    sc = load_scenario("weak").with_overrides(duration_s=2.0)
    p = load_preset("vbac")
    p.params = p.params.replace("<test>", nu_eps_max=0.5)
    before = sim.FALLBACKS["runs"]
    compiled = run_inprocess(sc, p, compiled=True)
    assert sim.FALLBACKS["runs"] == before + 1
    plain = run_inprocess(sc, p, compiled=False)
    _same(plain, compiled)
    assert np.all(plain.trace["rudder_cmd_deg"][:-1] == 0.0)  # every step a fault: neutral rudder
    with pytest.raises(sim.AutopilotIntervened):  # what the campaign tuner asks for: no replay, a blow-up
        run_inprocess(sc, p, compiled=True, replay=False)


def test_live_retuning_rebuilds_the_kernel_constants():
    sc = load_scenario("weak")
    p = load_preset("vbac")
    ctrl = p.build(sc.vehicle)
    before = ctrl._c
    ctrl.set_params(p.params.replace("<test>", k2=45.0))
    assert ctrl._c.k2 == 45.0 and before.k2 == p.params.edge["k2"] != 45.0


def test_without_numba_the_plain_path_runs(monkeypatch):
    monkeypatch.setenv("USV_NO_JIT", "1")
    sc = load_scenario("weak").with_overrides(duration_s=1.0)
    p = load_preset("pid-tuned")
    assert not fastsim.available()
    assert run_inprocess(sc, p).summary == run_inprocess(sc, p, compiled=False).summary
    with pytest.raises(UsageError, match="numba"):
        run_inprocess(sc, p, compiled=True)


def test_the_cache_is_keyed_by_every_kernel_source():
    names = {m.__name__ for m in fastsim.KERNEL_MODULES}
    assert {"usv_mav.control.vbac", "usv_mav.control.rbf", "sim_vehicle.env", "sim_vehicle.disturbance",
            "usv_mav.autopilot.failsafe", "usv_mav.common.units", "usv_mav.control.base"} <= names
    assert len(fastsim.source_hash()) == 16


@pytest.mark.parametrize("preset", ["vbac", "adrc-tuned", "pid-tuned", "cascade-tuned"])
def test_compiled_equals_plain_with_the_yaw_damper(preset):
    # the Otter (tau < T): the damper acts (k_d 0.44 rad per rad/s), the controller is told the damped model
    zz = load_scenario("ident-otter")
    told = zz.controller_vehicle()
    sc = hulls.course_change("otter", 45.0, told, zz).with_overrides(duration_s=20.0)
    p = load_preset(preset, "realistic")
    service = {"damper": {"share": 1.0}}
    plain = run_inprocess(sc, p, nominal=told, service=service, compiled=False)
    compiled = run_inprocess(sc, p, nominal=told, service=service, compiled=True)
    _same(plain, compiled)
    assert np.max(np.abs(compiled.trace["sig_damper_deg"])) > 1.0  # it did act


@pytest.mark.parametrize("preset", ["vbac", "adrc-tuned", "pid-tuned", "cascade-tuned"])
def test_compiled_equals_plain_with_the_boat_configs_turn_reference_and_damper(preset):
    # the boat config's course change (the judgement's, usv_mav.experiments.hulls) with the gyro's noise and
    # a sea: the reference and the damper both act
    zz = load_scenario("ident-otter")
    told = zz.controller_vehicle()
    calm = hulls.course_change("otter", 45.0, told, zz)
    sc = Scenario(calm.name, "", calm.vehicle, calm.run, zz.plant, {"kind": "wind_wave"}, calm.source,
                  hull=calm.hull).with_overrides(duration_s=20.0)
    p = load_preset(preset, "realistic")
    service = hulls.boat_service()
    assert service["turn"]["rate_share"] > 0.0 and service["damper"]["share"] > 0.0
    plain = run_inprocess(sc, p, nominal=told, service=service, compiled=False)
    before = sim.FALLBACKS["runs"]
    compiled = run_inprocess(sc, p, nominal=told, service=service, compiled=True)
    assert sim.FALLBACKS["runs"] == before  # it ran compiled to the end, not handed to the plain path
    _same(plain, compiled)
    ref = compiled.trace["sig_turn_ref_deg"]
    assert 1.0 < ref[len(ref) // 8] < 40.0  # mid-turn the controller steers to the reference, not the target
