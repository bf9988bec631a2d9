"""Issue 15 end to end: the whole loop (the identification manoeuvre run by the daemon over UDP, its tlog,
usv-sitl identify, the vehicle file, course changes on that model; the Otter), and the manoeuvre started from
a ground station (MAV_CMD_USER_1) on a running boat. Real processes, real UDP on 127.0.0.1."""

from __future__ import annotations

import math
import subprocess

import pytest
import yaml

from sim_vehicle.scenario import load_scenario
from tests.helpers import ENV, SITL, SITL_RUN, Boat, cmd, is_t
from usv_mav.autopilot.presets import load_preset, load_vehicle
from usv_mav.autopilot.scaling import hull_scales
from usv_mav.experiments import hulls
from usv_mav.experiments.sim import run_inprocess
from usv_mav.mavlink.link import mavlink as M


def test_sitl_manoeuvre_tlog_identify_vehicle_file_course_change(tmp_path):
    """The Otter's identification manoeuvre (four 1.5 deg steps of 5 s, then the zig-zag 30/30) run by the daemon
    (lockstep SITL), its tlog, usv-sitl identify, the vehicle file and course changes on it: K and T within 5 %
    and alpha within 20 % of the true plant (issue 15). lanxin's identification: tests/unit/test_hulls.py."""
    out = tmp_path / "run"
    r = subprocess.run([*SITL_RUN, "--scenario", "ident-otter", "--controller", "pid-paper", "--no-gcs",
                        "--duration", "45", "--out", str(out)], env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    veh = tmp_path / "otter-identified.yaml"
    r = subprocess.run([*SITL, "identify", str(out / "sitl.tlog"), "--out", str(veh)], env=ENV,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    doc = yaml.safe_load(veh.read_text())
    zz = load_scenario("ident-otter")
    true = hulls.true_model(zz)
    assert doc["K_per_s"] == pytest.approx(true["K_per_s"], rel=0.05)
    assert doc["T_s"] == pytest.approx(true["T_s"], rel=0.05)
    assert doc["alpha_s2_rad2"] == pytest.approx(true["alpha_s2_rad2"], rel=0.20)
    assert (tmp_path / "otter-identified.png").stat().st_size > 10000
    # the vehicle file is a vehicle model: the autopilot, told it, makes course changes on the true boat
    nominal = load_vehicle(str(veh))
    tail_s = hulls.TAIL_S * hull_scales(zz.vehicle)[0] / hulls.REF_TAU_S
    for step_deg in hulls.STEPS_DEG:
        res = run_inprocess(hulls.course_change("otter", step_deg, nominal, zz), load_preset("adrc"), nominal=nominal)
        j = hulls.judge(res, step_deg, tail_s)
        assert j["passed"], (step_deg, j)
        # the product default with the boat config's turn reference and yaw damper (docs/hulls.md), the same file
        res = run_inprocess(hulls.course_change("otter", step_deg, nominal, zz), load_preset("vbac"), nominal=nominal,
                            service=hulls.boat_service())
        j = hulls.judge(res, step_deg, tail_s)
        assert j["passed"], ("vbac", step_deg, j)


def test_identify_bad_log_is_one_line(tmp_path):
    bad = tmp_path / "x.tlog"
    bad.write_bytes(b"\x00" * 64)
    r = subprocess.run([*SITL, "identify", str(bad)], env=ENV, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no ATTITUDE message" in r.stderr, r.stderr


def test_ground_station_starts_a_zigzag_and_the_boat_returns_to_hold(tmp_path):
    boat = Boat(tmp_path)
    try:
        c = boat.client()
        c.wait(is_t("ATTITUDE"), 10.0)  # the vehicle is talking, so the pre-arm check (a fresh ATTITUDE) passes
        assert cmd(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 0.0).result == M.MAV_RESULT_ACCEPTED
        assert cmd(c, M.MAV_CMD_USER_1, 1.0, 10.0, 10.0, 1.0).result == M.MAV_RESULT_DENIED  # disarmed
        assert cmd(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == M.MAV_RESULT_ACCEPTED
        assert cmd(c, M.MAV_CMD_USER_1, 7.0).result == M.MAV_RESULT_DENIED
        assert "param1 = 7" in c.wait_text("MAV_CMD_USER_1")
        ack = cmd(c, M.MAV_CMD_USER_1, 1.0, 10.0, 3.0, -1.0)  # zig-zag 10/3 to port: quick on this hull
        assert ack.result == M.MAV_RESULT_ACCEPTED
        c.wait(lambda m: is_t("HEARTBEAT")(m) and m.custom_mode == 13, 5.0)
        assert "started" in c.wait_text("zig-zag 10/3 port", 5.0)
        for _ in range(40):  # a ground station that keeps saying hello (it is not timed out) until it is done
            c.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
            try:
                c.wait_text("done after", 1.0)
                break
            except AssertionError:
                pass
        else:
            raise AssertionError("the zig-zag never ended")
        c.wait(lambda m: is_t("HEARTBEAT")(m) and m.custom_mode == 4, 5.0)  # HOLD
    finally:
        stats = boat.stop()
    assert stats["mode"] == "HOLD" and math.isfinite(stats["latency_us"]["p50"])
