"""usv-autopilot: the Autopilot state (pure) and the service process on a real UDP socket, with this test
acting as the vehicle. Time is the ATTITUDE's time_boot_ms only: the commands are compared bit for bit with a
controller fed the same measurements in this process."""

from __future__ import annotations

import json
import select
import socket
import time

import pytest

from sim_vehicle.env import CourseEnv
from sim_vehicle.scenario import load_scenario
from tests.helpers import AUTOPILOT, spawn, stop
from usv_mav.autopilot.core import Autopilot
from usv_mav.autopilot.presets import load_preset
from usv_mav.autopilot.tables import SERVO_PARAMS, ServoMap
from usv_mav.cli.autopilot import main
from usv_mav.common.configfiles import configs_dir
from usv_mav.common.units import deg_to_rad
from usv_mav.mavlink.config import load_service_config
from usv_mav.mavlink.link import Link, free_udp_port
from usv_mav.mavlink.link import mavlink as M

WALL_LIMIT_S = 30.0  # safety net only


def make_autopilot(*sets, controller="pid-paper"):
    cfg = load_service_config(None, controller=controller, sets=list(sets))
    return Autopilot(cfg.store, cfg.preset), cfg


def test_autopilot_starts_armed_in_auto_and_tracks_target():
    ap, cfg = make_autopilot("autopilot.target_course_deg=20")
    assert (ap.mode, ap.armed) == ("AUTO", True)
    assert ap.target_course_rad == pytest.approx(deg_to_rad(20.0))
    ref = cfg.preset.build(cfg.store.paramset("vehicle"))
    for k in range(10):
        t = 0.02 * k
        assert ap.on_attitude(t, 0.01 * k, 0.001) == ref.update(t, 0.01 * k, 0.001, deg_to_rad(20.0)).rudder_rad
    assert ap.last_attitude == (0.18, 0.09, 0.001) and ap.last_command_rad is not None
    assert set(ap.last_signals) == set(ref.last.signals)


def test_the_boat_configs_turn_reaches_the_core_and_a_live_trn_rate_change_takes_effect():
    cfg = load_service_config(configs_dir() / "autopilot-boat.yaml", vehicle="udpin:127.0.0.1:14551",
                              gcs_url="none", sets=[], params_file="")
    assert (cfg.store.get("TRN_RATE"), cfg.store.get("TRN_ACC")) == (0.5, 0.5)
    assert cfg.store.get("YDMP_SHARE") == 1.0  # and the yaw damper (docs/hulls.md)
    ap, sitl = make_autopilot("autopilot.target_course_deg=40")  # the SITL config: a step
    assert ap.params.get("TRN_RATE") == 0.0 and ap.params.get("YDMP_SHARE") == 0.0
    ref = sitl.preset.build(sitl.store.paramset("vehicle"))
    assert ap.on_attitude(0.0, 0.0, 0.0) == ref.update(0.0, 0.0, 0.0, deg_to_rad(40.0)).rudder_rad
    ap.params.set_edge("TRN_RATE", 0.5, persist=False)  # as a PARAM_SET from a ground station
    ap.on_attitude(0.02, 0.0, 0.0)
    assert 0.0 <= ap.last_signals["turn_ref_rad"] < deg_to_rad(1.0)  # a turn, not the 40 deg step
    assert ap.last_target_rad == pytest.approx(deg_to_rad(40.0))


def test_time_going_backwards_resets_the_controller():
    ap, cfg = make_autopilot()
    for k in range(200):
        ap.on_attitude(0.02 * k, 0.0, 0.0)  # integrator winds up on a constant error
    fresh = cfg.preset.build(cfg.store.paramset("vehicle"))
    u = ap.on_attitude(0.5, 0.0, 0.0)  # vehicle rebooted: time went from 3.98 s back to 0.5 s
    assert ap.resets == 1
    assert u == fresh.update(0.5, 0.0, 0.0, ap.target_course_rad).rudder_rad


def test_modes_and_arming():
    ap, _ = make_autopilot()
    ap.on_attitude(0.0, 0.3, 0.0)
    ap.set_mode("MANUAL")
    assert ap.on_attitude(0.02, 0.3, 0.0) is None
    ap.set_mode("HOLD")
    assert ap.hold_course_rad == 0.3
    assert ap.on_attitude(0.04, 0.3, 0.0) == pytest.approx(0.0, abs=1e-12)  # on the held course: no rudder
    ap.set_armed(False)
    assert ap.on_attitude(0.06, 0.3, 0.0) is None
    with pytest.raises(ValueError, match="mode = 'FAST': expected one of MANUAL, HOLD, AUTO"):
        ap.set_mode("FAST")


def test_live_parameter_change_reaches_the_controller():
    ap, cfg = make_autopilot()
    cfg.store.set_wire("PID_KP", 2.0, persist=False)
    assert ap.controller.p.kp == 2.0
    cfg.store.set_wire("AP_TARGET", 30.0, persist=False)
    assert ap.target_course_rad == pytest.approx(deg_to_rad(30.0))


def test_servo_map_is_piecewise_linear_through_trim():
    sm = ServoMap(SERVO_PARAMS.parse({"pwm_min_us": 1000, "pwm_trim_us": 1400, "pwm_max_us": 1900}, "t"))
    assert sm.to_pwm(0.0) == 1400.0
    assert sm.to_pwm(deg_to_rad(35.0)) == 1900.0 and sm.to_pwm(deg_to_rad(-35.0)) == 1000.0
    assert sm.to_pwm(deg_to_rad(90.0)) == 1900.0  # clamped
    assert sm.to_rudder(1650.0) == pytest.approx(deg_to_rad(17.5))
    assert sm.to_rudder(1200.0) == pytest.approx(deg_to_rad(-17.5))
    rev = ServoMap(SERVO_PARAMS.parse({"reversed": True}, "t"))
    assert rev.to_pwm(deg_to_rad(35.0)) == 1100.0 and rev.to_rudder(1100.0) == pytest.approx(deg_to_rad(35.0))


# -- the service process --------------------------------------------------------------------------------
def spawn_service(tmp_path, port, *extra):
    return spawn([*AUTOPILOT, "--vehicle", f"udpin:127.0.0.1:{port}", "--stats", str(tmp_path / "stats.json"),
                  "--tlog", str(tmp_path / "a.tlog"), "--exit-on-stdin-eof", *extra], tmp_path / "autopilot.log")


def wait_for(link, want, proc, types=None):
    """Messages until ``want(msg)`` is true for one (returned). Sends a HEARTBEAT first so udpin learns us."""
    deadline = time.monotonic() + WALL_LIMIT_S
    while True:
        assert time.monotonic() < deadline, "no answer from usv-autopilot"
        assert proc.poll() is None, (proc.returncode, "usv-autopilot died")
        select.select([link.fd], [], [], 0.1)
        for m in link.poll(1000):
            if want(m):
                return m


def vehicle_link(port):
    return Link(f"udpout:127.0.0.1:{port}", 1, 1, "test")


def hello(link, proc):
    """The vehicle's first HEARTBEAT; the service answers with its own at once."""
    deadline = time.monotonic() + WALL_LIMIT_S
    while True:
        assert proc.poll() is None, "usv-autopilot died"
        assert time.monotonic() < deadline
        link.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_GENERIC, 0, 0, 4, 3))
        if select.select([link.fd], [], [], 0.2)[0]:
            for m in link.poll(100):
                if m.get_type() == "HEARTBEAT":
                    return m


def test_service_answers_each_attitude_with_the_core_command_and_resets_on_reboot(tmp_path):
    port = free_udp_port()
    proc = spawn_service(tmp_path, port, "--controller", "pid-paper", "--trace", str(tmp_path / "trace.csv"))
    link = vehicle_link(port)
    try:
        hb = hello(link, proc)
        assert hb.type == M.MAV_TYPE_ONBOARD_CONTROLLER and hb.get_srcComponent() == 191
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == 10  # AUTO (ArduPilot Rover's number, as on the GCS link)
        scen = load_scenario("weak")
        env = CourseEnv(scen.vehicle, scen.plant, scen.make_disturbance(), 0.02)
        obs, _ = env.reset(seed=0)
        ref = load_preset("pid-paper").build(scen.vehicle)
        servo = ServoMap(SERVO_PARAMS.parse({}, "t"))
        target = deg_to_rad(10.0)
        f32 = M.struct.Struct("<f")

        def roundf(x):
            return f32.unpack(f32.pack(x))[0]

        def exchange(t_ms, yaw, rate):
            link.send(M.MAVLink_attitude_message(t_ms, 0, 0, yaw, 0, 0, rate))
            return wait_for(link, lambda m: m.get_type() == "COMMAND_LONG", proc)

        for k in range(150):
            t_ms = 20 * k
            cmd = exchange(t_ms, obs.course_rad, obs.yaw_rate_rad_s)
            u = ref.update(t_ms / 1000.0, roundf(obs.course_rad), roundf(obs.yaw_rate_rad_s), target).rudder_rad
            assert cmd.command == M.MAV_CMD_DO_SET_SERVO and cmd.param1 == 1.0
            assert cmd.target_system == 1 and cmd.target_component == 1
            assert cmd.param2 == roundf(servo.to_pwm(u))  # PWM as a float: not quantised to whole us
            obs, _ = env.step(servo.to_rudder(cmd.param2))
        assert deg_to_rad(2.0) < obs.course_rad < target  # it steers the boat towards the target
        # a vehicle reboot: time back to 0.1 s -> the controller restarts from this measurement
        fresh = load_preset("pid-paper").build(scen.vehicle)
        cmd = exchange(100, 0.05, 0.0)
        assert cmd.param2 == roundf(servo.to_pwm(fresh.update(0.1, roundf(0.05), 0.0, target).rudder_rad))
        # garbage in: a non-finite attitude is ignored (no command), the next good one is answered
        link.send(M.MAVLink_attitude_message(120, 0, 0, float("nan"), 0, 0, 0.0))
        cmd = exchange(140, 0.05, 0.0)
        assert cmd.param1 == 1.0
    finally:
        stop(proc)
        link.close()
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["attitudes"] == 153 and stats["commands"] == 152 and stats["resets"] == 1
    assert stats["warnings"] == {"attitude": 1}
    assert stats["latency_us"]["samples"] == 152 and stats["latency_us"]["p50"] > 0
    asked = stats["vehicle_watch"]["requests"]  # SET_MESSAGE_INTERVAL, unanswered by this test's vehicle
    assert asked["ATTITUDE"]["hz"] == 50.0 and all(r["result"] is None for r in asked.values())
    # 152 answers + the neutral command at shutdown + the stream requests
    assert stats["sent"]["COMMAND_LONG"] == 153 + sum(r["tries"] for r in asked.values())
    rows = (tmp_path / "trace.csv").read_text().splitlines()
    assert rows[0].startswith("t_ms,rudder_rad,target_rad,e_course_rad") and len(rows) == 153
    log = (tmp_path / "autopilot.log").read_text()
    assert "ATTITUDE yaw = nan" in log and "Traceback" not in log


def test_rc_override_path_and_release_on_exit(tmp_path):
    port = free_udp_port()
    proc = spawn_service(tmp_path, port, "--actuator", "rc_override", "--set", "servo.channel=3",
                         "--controller", "pid-paper")
    link = vehicle_link(port)
    try:
        hello(link, proc)
        link.send(M.MAVLink_attitude_message(0, 0, 0, 0.0, 0, 0, 0.0))
        m = wait_for(link, lambda m: m.get_type() == "RC_CHANNELS_OVERRIDE", proc)
        chans = [getattr(m, f"chan{i}_raw") for i in range(1, 19)]
        kp = load_preset("pid-paper").params.kp  # first PID output: kp * 10 deg, in whole microseconds
        assert chans[2] == round(ServoMap(SERVO_PARAMS.parse({}, "t")).to_pwm(kp * deg_to_rad(10.0)))
        assert chans[:2] + chans[3:8] == [65535] * 7 and chans[8:] == [0] * 10  # the others: "ignore"
    finally:
        proc.terminate()
    proc.wait(20)
    rest = []
    while select.select([link.fd], [], [], 0.5)[0]:
        rest += [m for m in link.poll(1000) if m.get_type() == "RC_CHANNELS_OVERRIDE"]
    assert rest and rest[-1].chan3_raw == 0  # released back to the RC radio at exit
    link.close()


def test_tlog_holds_both_directions(tmp_path):
    port = free_udp_port()
    proc = spawn_service(tmp_path, port, "--controller", "pid-paper")
    link = vehicle_link(port)
    try:
        hello(link, proc)
        for k in range(5):
            link.send(M.MAVLink_attitude_message(20 * k, 0, 0, 0.0, 0, 0, 0.0))
            wait_for(link, lambda m: m.get_type() == "COMMAND_LONG", proc)
    finally:
        stop(proc)
        link.close()
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tmp_path / "a.tlog"))
    seen = {}
    while (m := log.recv_match()) is not None:
        t = m.get_type() if m.get_type() != "COMMAND_LONG" else f"COMMAND_LONG {m.command}"
        seen[t] = seen.get(t, 0) + 1
    assert seen["ATTITUDE"] == 5 and seen[f"COMMAND_LONG {M.MAV_CMD_DO_SET_SERVO}"] == 6 and seen["HEARTBEAT"] >= 2
    assert seen[f"COMMAND_LONG {M.MAV_CMD_SET_MESSAGE_INTERVAL}"] >= 4  # the streams it asked for


@pytest.mark.parametrize("argv, needle", [
    (["--set", "servo.channel=17"], "--set: channel = 17: expected an integer in [1, 16]"),
    (["--set", "nope=1"], "--set 'nope=1': unknown key 'nope'"),
    (["--actuator", "pwm"], "argument --actuator: invalid choice: 'pwm'"),
    (["--controller", "nope"], "controller = 'nope'"),
    (["--vehicle", "udpin:127.0.0.1:99999"], "port 99999 is not in [1, 65535]"),
    (["--vehicle", "udpin:localhost"], "expected a pymavlink URL"),
    (["--set", "servo.pwm_max_us=1400"], "expected pwm_min_us < pwm_trim_us < pwm_max_us"),
])
def test_bad_input_is_one_line(argv, needle, capsys):
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("usv-autopilot: error:") and needle in lines[0], lines


def test_bad_config_file_is_one_line(tmp_path, capsys):
    bad = tmp_path / "ap.yaml"
    bad.write_text("vehicle: udpin:127.0.0.1:14551\nactuator:\n  path: servo_pwm\n")
    assert main(["--config", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"usv-autopilot: error: {bad}: actuator: path = 'servo_pwm': expected one of do_set_servo, "
                   f"rc_override")
    bad.write_text("vehicel: udpin:127.0.0.1:14551\n")
    assert main(["--config", str(bad)]) == 2
    assert "unknown key 'vehicel'" in capsys.readouterr().err


def test_port_in_use_is_one_line(capsys):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    try:
        assert main(["--vehicle", f"udpin:127.0.0.1:{port}"]) == 2
    finally:
        s.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"UDP port {port} on 127.0.0.1 is already in use" in err[0]
