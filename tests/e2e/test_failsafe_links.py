"""Failsafes over real UDP with the fault-injection relay that assert nothing of wall-clock time, so they run
beside other tests: a lossy jittery vehicle link and reordered datagrams (the outage, timed: test_failsafe.py)."""

import json
import math

import numpy as np
import pytest
import yaml

from sim_vehicle.scenario import load_scenario
from tests.helpers import ROOT, sitl_run
from usv_mav.autopilot.presets import load_preset
from usv_mav.control.vbac import NOISE_AWARE_OFF
from usv_mav.experiments.sim import run_inprocess


def test_lossy_jittery_vehicle_link_keeps_the_course_and_reports_the_rudder_chatter(tmp_path):
    """20% loss each way with 20 +- 10 ms jitter, realtime, weak: steady error within 2 deg; the rudder chatter
    the 40 ms round trip put on the vbac default of issue 12 (739 deg of travel in 30 s, nothing said) is
    reported. That default (the paper's observer k1 = 1, k2 = 30, an adapting RBF network, no Kalman filter and
    no duty governor) is given as a file: today's default no longer chatters there (docs/paper-fidelity.md
    sections 8, 13 and 14)."""
    duration = 30.0  # the chatter watch judges a full FS_CHAT_WIN (30 s)
    old = yaml.safe_load((ROOT / "configs" / "controllers" / "vbac.yaml").read_text())
    old["params"].update(k1=1.0, k2=30.0, nn_gamma=1.0, **NOISE_AWARE_OFF)
    (tmp_path / "vbac-issue12.yaml").write_text(yaml.safe_dump(old))
    out, s = sitl_run(tmp_path, "lossy", "--realtime", "--duration", str(duration), "--controller",
                   str(tmp_path / "vbac-issue12.yaml"), "--link-faults", "loss=0.2,delay_ms=20,jitter_ms=10,seed=1")
    stats = s["link_faults"]["stats"]
    for d in ("up", "down"):
        assert stats[d]["dropped_loss"] / stats[d]["received"] == pytest.approx(0.2, abs=0.04)
    assert stats["errors"] == 0
    csv = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    late = csv["t_s"] >= duration - 10.0
    steady = float(np.max(np.abs(csv["error_deg"][late])))
    clean = run_inprocess(load_scenario("weak").with_overrides(duration_s=duration),
                          load_preset(str(tmp_path / "vbac-issue12.yaml"), "weak")).summary
    print(f"\nlossy link: ITAE {s['itae_deg_s2']:.1f} deg*s^2 (clean in-process {clean['itae_deg_s2']:.1f}), "
          f"steady error {steady:.3f} deg over the last 10 s")
    assert steady <= 2.0
    assert math.isfinite(s["itae_deg_s2"])
    ast = json.loads((out / "sitl" / "autopilot-stats.json").read_text())
    travel = float(np.abs(np.diff(csv["rudder_cmd_deg"])).sum())
    log = (out / "sitl" / "autopilot.log").read_text()
    print(f"rudder: {travel:.0f} deg of command travel in {duration:g} s; chatter episodes "
          f"{ast['chatter']['episodes']}, fastest {ast['chatter']['max_rate_deg_s']:.1f} deg/s through the play "
          f"over {ast['chatter']['window_s']:g} s; resets {ast['resets']}, dropped {ast['dropped']}")
    assert ast["chatter"]["episodes"] >= 1 and "warning: rudder chatter" in log
    assert ast["resets"] == 0
    (tmp_path / "lossy-itae.json").write_text(json.dumps({"lossy": s["itae_deg_s2"], "clean": clean["itae_deg_s2"]}))


def test_reordered_datagrams_are_dropped_not_taken_for_reboots(tmp_path):
    """1 % of the datagrams reordered each way (issue 12: 39 reorders gave 19 controller resets and 5 times the
    ITAE): each late ATTITUDE is dropped as out of order, the controller is never reset and the ITAE stays within
    5 % of the clean run. Lockstep with a short wait: each held datagram costs one wait, deterministically."""
    duration = 30.0
    out, s = sitl_run(tmp_path, "reorder", "--lockstep", "--lockstep-wait", "0.05", "--duration", str(duration),
                   "--link-faults", "reorder=0.01,seed=3")
    lf = s["link_faults"]["stats"]
    ast = json.loads((out / "sitl" / "autopilot-stats.json").read_text())
    clean = run_inprocess(load_scenario("weak").with_overrides(duration_s=duration),
                          load_preset("vbac", "weak")).summary["itae_deg_s2"]
    print(f"\nreorder: {lf['up']['reordered']} datagrams to the autopilot and {lf['down']['reordered']} back held "
          f"back; {ast['dropped'].get('out_of_order')} ATTITUDEs dropped out of order, {ast['resets']} resets; ITAE "
          f"{s['itae_deg_s2']:.2f} vs clean {clean:.2f}")
    assert lf["up"]["reordered"] >= 5  # the fault really happened
    assert ast["resets"] == 0
    assert abs(s["itae_deg_s2"] / clean - 1.0) < 0.05
    assert ast["dropped"]["out_of_order"] == lf["up"]["reordered"]
