"""sim-vehicle as a MAVLink boat: a real process on 127.0.0.1, driven by this test acting as the autopilot
with real pymavlink encoding. Lockstep clock: every number is a function of the commands sent, not of time."""

from __future__ import annotations

import json
import math
import os
import select
import subprocess
import time

import pytest

from sim_vehicle.env import CourseEnv
from sim_vehicle.scenario import load_scenario
from tests.helpers import VEHICLE, WALL_LIMIT_S, finish, spawn
from usv_mav.common.units import deg_to_rad, rad_to_deg, wrap_2pi
from usv_mav.mavlink.link import Link, free_udp_port
from usv_mav.mavlink.link import mavlink as M


def spawn_vehicle(tmp_path, port, *extra):
    return spawn([*VEHICLE, "--scenario", "weak", "--lockstep", "--out", f"udpout:127.0.0.1:{port}",
                  "--stats", str(tmp_path / "stats.json"), "--exit-on-stdin-eof", *extra], tmp_path / "vehicle.log")


def pump(link, on_msg, done, proc=None):
    deadline = time.monotonic() + WALL_LIMIT_S
    while not done():
        assert time.monotonic() < deadline, "no progress from sim-vehicle"
        if proc is not None and proc.poll() is not None and not select.select([link.fd], [], [], 0)[0]:
            return
        select.select([link.fd], [], [], 0.2)
        for m in link.poll(10000):
            on_msg(m)


def do_set_servo(link, pwm, ch=1):
    link.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_SERVO, 0, float(ch), float(pwm), 0, 0, 0, 0, 0))


def rc_override(link, chan1):
    link.send(M.MAVLink_rc_channels_override_message(1, 1, chan1, *([65535] * 7), *([0] * 10)))


def test_do_set_servo_drives_rudder_acked_and_reported(tmp_path):
    port = free_udp_port()
    link = Link(f"udpin:127.0.0.1:{port}", 1, 191, "test")
    proc = spawn_vehicle(tmp_path, port, "--duration", "2", "--set", "servo_output_hz=50",
                         "--set", "lockstep_wait_s=5")
    att, servo, acks, hb, gpi, hud, sysst = [], {}, [], [], [], [], []
    plan = [1700.0] * 50 + [1950.0] + [1300.25] * 49  # step 50: out of range -> DENIED, 1700 held

    def on(m):
        t = m.get_type()
        if t == "HEARTBEAT":
            hb.append(m)
            if len(hb) == 1:
                link.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID,
                                                      0, 0, 0, 3))
        elif t == "ATTITUDE":
            att.append(m)
            do_set_servo(link, plan[len(att) - 1])
        elif t == "SERVO_OUTPUT_RAW":
            servo[m.time_usec // 1000] = m.servo1_raw
        elif t == "COMMAND_ACK":
            acks.append((m.command, m.result))
        elif t == "GLOBAL_POSITION_INT":
            gpi.append(m)
        elif t == "VFR_HUD":
            hud.append(m)
        elif t == "SYS_STATUS":
            sysst.append(m)

    pump(link, on, lambda: len(acks) >= 100 and proc.poll() is not None, proc)
    finish(proc)
    assert proc.returncode == 0
    assert hb[0].type == M.MAV_TYPE_SURFACE_BOAT and hb[0].get_srcSystem() == 1 and hb[0].get_srcComponent() == 1
    assert [m.time_boot_ms for m in att] == [20 * k for k in range(100)]
    assert [r for _, r in acks] == [M.MAV_RESULT_ACCEPTED] * 50 + [M.MAV_RESULT_DENIED] + [M.MAV_RESULT_ACCEPTED] * 49
    assert all(c == M.MAV_CMD_DO_SET_SERVO for c, _ in acks)
    # SERVO_OUTPUT_RAW at step k reports the PWM applied over step k - 1 (0: neutral at start).
    assert servo[0] == 1500
    assert all(servo[20 * k] == 1700 for k in range(1, 52)), servo
    assert all(servo[20 * k] == 1300 for k in range(52, 100))
    # The rudder really drove the plant: the same rudder sequence in-process gives the same yaw (float32).
    scen = load_scenario("weak")
    env = CourseEnv(scen.vehicle, scen.plant, scen.make_disturbance(), 0.02)
    env.reset(seed=0, course_rad=0.0)
    applied = [17.5] * 51 + [(1300.25 - 1500.0) / 400.0 * 35.0] * 48
    for r in applied:
        obs, _ = env.step(deg_to_rad(r))
    assert att[-1].yaw == pytest.approx(obs.course_rad, abs=1e-6)
    assert att[-1].yawspeed == pytest.approx(obs.yaw_rate_rad_s, abs=1e-6)
    assert att[50].yawspeed > 0.05 and att[-1].yawspeed < 0.0
    # Telemetry at a few Hz, consistent with the attitude.
    assert len(gpi) >= 8 and len(hud) >= 8 and len(sysst) >= 8 and len(hb) >= 2
    by_t = {m.time_boot_ms: m for m in att}
    for g in gpi:
        yaw = by_t[g.time_boot_ms].yaw
        assert abs(g.hdg - rad_to_deg(wrap_2pi(yaw)) * 100.0) <= 1.0
        assert g.vx == pytest.approx(200.0 * math.cos(yaw), abs=2.0)
    assert gpi[-1].lat > gpi[0].lat  # moving north-ish at 2 m/s
    assert hud[-1].groundspeed == pytest.approx(2.0)
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["lockstep_timeouts"] == 0 and stats["do_set_servo_accepted"] == 99
    assert stats["do_set_servo_denied"] == 1 and stats["sent"]["ATTITUDE"] == 100
    link.close()


def test_rc_override_path_with_ignore_and_release(tmp_path):
    port = free_udp_port()
    link = Link(f"udpin:127.0.0.1:{port}", 1, 191, "test")
    proc = spawn_vehicle(tmp_path, port, "--duration", "1.6", "--set", "servo_output_hz=50",
                         "--set", "lockstep_wait_s=0.2")
    # steps 0-29: 1300; 30: 65535 (no change -> no answer, one lockstep timeout, 1300 held);
    # 31-59: 1700; 60-79: 0 (release -> neutral)
    plan = [1300] * 30 + [65535] + [1700] * 29 + [0] * 20
    att, servo = [], {}

    def on(m):
        t = m.get_type()
        if t == "HEARTBEAT" and not att:
            link.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
        elif t == "ATTITUDE":
            att.append(m)
            rc_override(link, plan[len(att) - 1])
        elif t == "SERVO_OUTPUT_RAW":
            servo[m.time_usec // 1000] = m.servo1_raw

    pump(link, on, lambda: proc.poll() is not None, proc)
    finish(proc)
    assert proc.returncode == 0 and len(att) == 80
    assert all(servo[20 * k] == 1300 for k in range(1, 32))
    assert all(servo[20 * k] == 1700 for k in range(32, 61))
    assert all(servo[20 * k] == 1500 for k in range(61, 80))
    assert att[30].yawspeed < -0.05 and att[60].yawspeed > 0.0
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["lockstep_timeouts"] == 1
    assert stats["rc_overrides"] == 79 and stats["rc_releases"] == 20 and stats["failsafes"] == 0
    link.close()


@pytest.mark.serial  # frames counted against a wall-clock timeout
def test_servo_failsafe_neutralises_after_timeout_and_sim_keeps_running(tmp_path):
    port = free_udp_port()
    link = Link(f"udpin:127.0.0.1:{port}", 1, 191, "test")
    proc = spawn_vehicle(tmp_path, port, "--duration", "3", "--set", "servo_output_hz=50",
                         "--set", "lockstep_wait_s=0.02", "--trace", str(tmp_path / "trace.csv"))
    att, servo = [], {}

    def on(m):
        t = m.get_type()
        if t == "HEARTBEAT" and not att:
            link.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
        elif t == "ATTITUDE":
            att.append(m)
            if len(att) <= 50:  # commands for the first second only
                do_set_servo(link, 1700)
        elif t == "SERVO_OUTPUT_RAW":
            servo[m.time_usec // 1000] = m.servo1_raw

    pump(link, on, lambda: proc.poll() is not None, proc)
    finish(proc)
    assert [m.time_boot_ms for m in att] == [20 * k for k in range(150)]  # the boat kept running
    rows = [ln.split(",") for ln in (tmp_path / "trace.csv").read_text().splitlines()[1:]]
    rx_ms = [int(r[0]) for r in rows if r[8] == "1"]
    last = rx_ms[-1]  # 980 unless this machine was too busy to answer within lockstep_wait_s (20 ms)
    assert 900 <= last <= 980 and len(rx_ms) == 50
    # servo_timeout_s = 1: the command is held through the period starting 1 s - 20 ms after the last one,
    # the rudder is neutral from the period starting 1 s after it (SERVO_OUTPUT_RAW shows it one period later)
    assert all(servo[t] == 1700 for t in range(20, last + 1000, 20))
    assert all(servo[t] == 1500 for t in range(last + 1020, 3000, 20))
    fs_rows = [int(r[0]) for r in rows if r[10] == "1"]
    assert fs_rows[0] == last + 1000
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["failsafes"] == 1 and stats["lockstep_timeouts"] == 150 - len(rx_ms)
    link.close()


def test_command_semantics_in_process(tmp_path):
    """Channel 9-18 override meanings, other channels, unsupported commands (messages really encoded)."""
    from sim_vehicle.mavlink_vehicle import MavlinkVehicle, load_settings

    scen = load_scenario("weak")
    sim, servo = load_settings(None, ["servo.channel=10"])
    v = MavlinkVehicle(scen, sim, servo, [f"udpout:127.0.0.1:{free_udp_port()}"])
    v.reset()
    codec = M.MAVLink(None, 255, 190)

    def roundtrip(msg):
        return M.MAVLink(None, 1, 1).parse_buffer(msg.pack(codec))[0]

    def override10(value):
        chans = [65535] * 8 + [0] * 10
        chans[9] = value
        v._handle(roundtrip(M.MAVLink_rc_channels_override_message(1, 1, *chans)), v.links[0])

    override10(1250)
    assert rad_to_deg(v.rudder_cmd_rad) == pytest.approx(-21.875)
    override10(0)        # channels 9-18: 0 means "ignore"
    override10(65535)    # ... and so does UINT16_MAX
    assert rad_to_deg(v.rudder_cmd_rad) == pytest.approx(-21.875) and v.releases == 0
    override10(65534)    # UINT16_MAX - 1: release -> neutral
    assert v.rudder_cmd_rad == 0.0 and v.releases == 1
    v._handle(roundtrip(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_SERVO, 0, 1.0, 1600.0, 0, 0, 0, 0, 0)),
              v.links[0])
    assert v.denied == 1 and v.rudder_cmd_rad == 0.0  # the rudder is on channel 10, not 1
    v._handle(roundtrip(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_SERVO, 0, 10.0, 1900.0, 0, 0, 0, 0, 0)),
              v.links[0])
    assert rad_to_deg(v.rudder_cmd_rad) == pytest.approx(35.0)
    v._handle(roundtrip(M.MAVLink_command_long_message(2, 1, M.MAV_CMD_DO_SET_SERVO, 0, 10.0, 1100.0, 0, 0, 0, 0, 0)),
              v.links[0])
    assert rad_to_deg(v.rudder_cmd_rad) == pytest.approx(35.0)  # addressed to another system: ignored
    v._handle(roundtrip(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_RELAY, 0, 0, 1, 0, 0, 0, 0, 0)),
              v.links[0])
    assert v.unsupported == 1
    v.close()


@pytest.mark.parametrize("argv, needle", [
    (["--set", "servo_timeout_s=0"], "servo_timeout_s = 0: expected a number in [0.02, 60]"),
    (["--set", "bogus=1"], "unknown key 'bogus'"),
    (["--out", "udp-nowhere"], "--out = 'udp-nowhere': expected a pymavlink URL"),
    (["--rate", "0"], "control_rate_hz = 0.0: expected a number in [1, 1000]"),
    (["--scenario", "nope"], "scenario = 'nope'"),
    (["--set", "servo.pwm_trim_us=1000"], "expected pwm_min_us < pwm_trim_us < pwm_max_us"),
    (["--clock"], "unrecognized arguments"),
])
def test_bad_input_is_one_line(argv, needle, capsys):
    from usv_mav.cli.vehicle import main

    policy = os.sched_getscheduler(0) if hasattr(os, "sched_getscheduler") else None
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sim-vehicle: error:") and needle in lines[0], lines
    # a refused start changes nothing of the calling process: it made this pytest worker SCHED_BATCH, and every
    # autopilot daemon the worker started after it inherited that
    assert policy is None or os.sched_getscheduler(0) == policy


def test_bad_input_process_prints_no_traceback():
    p = subprocess.run([*VEHICLE, "--set", "clock=sometimes"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.strip() == ("sim-vehicle: error: --set: clock = 'sometimes': expected one of realtime, "
                                "lockstep")
