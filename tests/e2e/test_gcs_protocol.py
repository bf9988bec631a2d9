"""The ground-station interface of usv-autopilot, edge by edge, with pymavlink as the ground station.

Real processes on real UDP sockets on 127.0.0.1 with free ports: the service (`python -m usv_mav.cli.autopilot`,
GCS link `udpin:`), and, where the boat must move, `sim-vehicle --realtime` as its vehicle. The ground
stations are :class:`usv_mav.gcs_client.GcsClient` objects in this process. Every wait has a timeout; no
sleep decides a result.
"""

from __future__ import annotations

import json
import math
import re
import struct
import time

import pytest

from tests.helpers import (START_S, Boat, bandwidth, cmd, heartbeat, is_t, nvf, nvf_settles, read, statustext,
                           until_barrier)
from usv_mav.mavlink.config import load_service_config
from usv_mav.mavlink.gcs.metadata import GENERAL_PATH
from usv_mav.mavlink.gcs.station import nvf_name
from usv_mav.mavlink.link import mavlink as M

N_PARAMS = len(load_service_config(None).store)
IDS = load_service_config(None).store.ids()


@pytest.fixture(scope="module")
def boat(tmp_path_factory):
    # up to 16 ground stations at once: this module opens a new one per test
    b = Boat(tmp_path_factory.mktemp("gcs") / "boat", "--set", "gcs.max_peers=16")
    c = b.client()
    # the boat is moving: the vehicle streams and the controller answers
    c.wait(lambda m: m.get_type() == "ATTITUDE", START_S)
    yield b
    b.stats = b.stop()


def test_heartbeat_identity_and_rate(boat):
    c = boat.client()
    hbs = [heartbeat(c, timeout=3.0) for _ in range(4)]
    hb = hbs[-1]
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 191
    # GCS_PRESENT companion (the default): a component beside the flight controller, as the spec asks
    assert hb.type == M.MAV_TYPE_ONBOARD_CONTROLLER and hb.autopilot == M.MAV_AUTOPILOT_INVALID
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == 10  # armed in AUTO at start
    assert hb.system_status == M.MAV_STATE_ACTIVE
    gaps = [b._rx_mono - a._rx_mono for a, b in zip(hbs[1:], hbs[2:])]
    print(f"heartbeat gaps {gaps}")
    assert all(0.8 < g < 1.25 for g in gaps)  # 1 Hz


def test_param_list_every_value_with_index_and_count_paced(boat):
    c = boat.client()
    t0 = time.monotonic()
    start = c.mark()
    c.send(M.MAVLink_param_request_list_message(1, 191))
    got = [c.wait(is_t("PARAM_VALUE"), 5.0) for _ in range(N_PARAMS)]
    elapsed = got[-1]._rx_mono - got[0]._rx_mono
    assert sorted(m.param_index for m in got) == list(range(N_PARAMS))
    assert {m.param_count for m in got} == {N_PARAMS}
    assert [m.param_id for m in sorted(got, key=lambda m: m.param_index)] == IDS
    assert all(m.param_type == M.MAV_PARAM_TYPE_REAL32 for m in got)
    assert [m for m in until_barrier(c, start) if m.get_type() == "PARAM_VALUE"] == got  # once each, nothing more
    print(f"{N_PARAMS} parameters in {elapsed:.3f} s after the first ({time.monotonic() - t0:.3f} s in all)")
    # paced at GCS_PRM_RATE = 200/s: about (N - 1) / 200 s, not one burst
    assert (N_PARAMS - 1) / 200.0 * 0.8 < elapsed < (N_PARAMS - 1) / 200.0 * 3.0


def test_read_by_index_and_by_name(boat):
    c = boat.client()
    i = IDS.index("VB_WN_MAX")
    read(c, index=i)
    m = c.wait(is_t("PARAM_VALUE"))
    assert (m.param_id, m.param_index, m.param_count, m.param_value) == ("VB_WN_MAX", i, N_PARAMS, 0.5)
    read(c, "SERVO_PWM_MAX")
    m = c.wait(is_t("PARAM_VALUE"))
    assert (m.param_id, m.param_index, m.param_value) == ("SERVO_PWM_MAX", IDS.index("SERVO_PWM_MAX"), 1900.0)
    read(c, "servo_pwm_min")  # case does not matter
    assert c.wait(is_t("PARAM_VALUE")).param_value == 1100.0
    read(c, "CTRL_TYPE")
    m = c.wait(is_t("PARAM_VALUE"))
    assert m.param_value == ["adrc", "cascade", "pid", "vbac"].index("vbac")
    read(c, "NOT_USED_NAME", index=0)  # an index >= 0 wins over the name, as the spec says
    assert c.wait(is_t("PARAM_VALUE")).param_id == IDS[0]


def test_unknown_name_and_index(boat):
    c = boat.client()
    read(c, "NO_SUCH_PARAM")
    e = c.wait(is_t("PARAM_ERROR"))
    assert (e.param_id, e.param_index, e.error) == ("NO_SUCH_PARAM", -1, M.MAV_PARAM_ERROR_DOES_NOT_EXIST)
    read(c, index=N_PARAMS + 5)
    e = c.wait(is_t("PARAM_ERROR"))
    assert (e.param_index, e.error) == (N_PARAMS + 5, M.MAV_PARAM_ERROR_DOES_NOT_EXIST)
    start = c.mark()
    c.send(M.MAVLink_param_set_message(1, 191, b"NO_SUCH_PARAM", 1.0, M.MAV_PARAM_TYPE_REAL32))
    assert c.wait(is_t("PARAM_ERROR")).error == M.MAV_PARAM_ERROR_DOES_NOT_EXIST
    assert "unknown parameter" in statustext(c, "NO_SUCH_PARAM")
    assert not any(m.get_type() == "PARAM_VALUE" for m in until_barrier(c, start))


@pytest.mark.parametrize("name, value, needle", [
    ("SERVO_CH", 17.0, "expected an integer in [1, 16]"),
    ("SERVO_CH", 2.5, "expected an integer in [1, 16]"),
    ("SERVO_PWM_MIN", 1600.0, "expected pwm_min_us < pwm_trim_us < pwm_max_us"),
    ("ACT_RELEASE", 0.5, "expected 0 or 1"),
    ("CTRL_TYPE", 4.0, "expected one of 0 = adrc, 1 = cascade, 2 = pid, 3 = vbac"),
    ("VB_WN_MAX", float("nan"), "expected a number in [0.001, 20]"),
    ("GCS_PRM_RATE", 0.0, "expected a number in [1, 10000]"),
])
def test_out_of_range_set_answers_the_old_value_and_says_why(boat, name, value, needle):
    c = boat.client()
    read(c, name)
    old = c.wait(is_t("PARAM_VALUE")).param_value
    c.send(M.MAVLink_param_set_message(1, 191, name.encode(), value, M.MAV_PARAM_TYPE_REAL32))
    pv = c.wait(is_t("PARAM_VALUE"))
    assert (pv.param_id, pv.param_value, pv.param_index) == (name, old, IDS.index(name))
    assert c.wait(is_t("PARAM_ERROR")).error == M.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
    text = statustext(c, f"{name} kept at")
    assert needle in text, text
    read(c, name)
    assert c.wait(is_t("PARAM_VALUE")).param_value == old


def test_accepted_set_is_echoed_to_every_ground_station_takes_effect_and_persists(boat):
    a, b = boat.client(), boat.client()
    # vbac's continuous bandwidth: w_n = VB_WN_MIN + (VB_WN_MAX - VB_WN_MIN) min(|e| / VB_E_SW, 1)
    wn, e = bandwidth(a)
    assert wn == pytest.approx(0.3255 + (0.5 - 0.3255) * min(abs(e) / 10.0, 1.0), abs=2e-4)
    b.mark()
    a.send(M.MAVLink_param_set_message(1, 191, b"VB_WN_MIN", 0.4, M.MAV_PARAM_TYPE_REAL32))
    for c in (a, b):  # broadcast, so both lists stay right
        pv = c.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "VB_WN_MIN")
        assert pv.param_value == pytest.approx(0.4, abs=1e-7) and pv.param_index == IDS.index("VB_WN_MIN")
    a.mark()
    wn, e = bandwidth(a)
    print(f"w_n after VB_WN_MIN = 0.4: {wn:.5f} at a course error of {e:.3f} deg")
    assert wn == pytest.approx(0.4 + (0.5 - 0.4) * min(abs(e) / 10.0, 1.0), abs=2e-4)  # in effect at once
    saved = json.loads((boat.d / "params.json").read_text())["params"]
    assert saved["VB_WN_MIN"] == 0.4  # persisted as the value the ground station meant, not float32's neighbour
    a.send(M.MAVLink_param_set_message(1, 191, b"VB_WN_MIN", 0.3255, M.MAV_PARAM_TYPE_REAL32))
    a.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "VB_WN_MIN")


def test_lost_param_values_are_fetched_again_by_index(boat):
    c = boat.client()
    c.send(M.MAVLink_param_request_list_message(1, 191))
    got = [c.wait(is_t("PARAM_VALUE")) for _ in range(N_PARAMS)]
    have = {m.param_index for m in got if m.param_index % 7 != 3}  # "lose" one value in seven
    missing = sorted(set(range(N_PARAMS)) - have)
    assert len(missing) == len([i for i in range(N_PARAMS) if i % 7 == 3])
    for i in missing:  # what a ground station does after a timeout
        read(c, index=i)
    again = [c.wait(is_t("PARAM_VALUE")) for _ in missing]
    assert sorted(m.param_index for m in again) == missing
    assert have | {m.param_index for m in again} == set(range(N_PARAMS))


def test_duplicate_requests(boat):
    c = boat.client()
    # the same datagram twice (a duplicating link): answered once
    frame = c.pack(M.MAVLink_param_request_read_message(1, 191, b"VB_ZETA", -1))
    start = c.mark()
    c.send_raw(frame)
    c.send_raw(frame)
    assert [m.param_id for m in until_barrier(c, start) if m.get_type() == "PARAM_VALUE"] == ["VB_ZETA"]
    # the same request twice (two frames): answered twice, harmless
    read(c, "VB_ZETA")
    read(c, "VB_ZETA")
    assert [c.wait(is_t("PARAM_VALUE")).param_id for _ in range(2)] == ["VB_ZETA"] * 2
    # a second PARAM_REQUEST_LIST while the first streams restarts it; every value still arrives
    c.send(M.MAVLink_param_request_list_message(1, 191))
    c.wait(is_t("PARAM_VALUE"))
    c.send(M.MAVLink_param_request_list_message(1, 191))
    seen = {m.param_index for m in c.collect(is_t("PARAM_VALUE"), N_PARAMS / 200.0 * 2 + 0.5)}
    assert seen == set(range(N_PARAMS))
    # a relative turn sent twice in one duplicated datagram turns once
    assert cmd(c, M.MAV_CMD_CONDITION_YAW, 30.0, 0, 0, 0).result == M.MAV_RESULT_ACCEPTED
    start = c.mark()
    frame = c.pack(M.MAVLink_command_long_message(1, 191, M.MAV_CMD_CONDITION_YAW, 0, 10.0, 0, 1, 1, 0, 0, 0))
    c.send_raw(frame)
    c.send_raw(frame)
    acks = [m for m in until_barrier(c, start) if m.get_type() == "COMMAND_ACK"]
    assert [a.command for a in acks] == [M.MAV_CMD_CONDITION_YAW]  # answered once
    c.mark()
    nvf_settles(c, "target", 40.0, 1e-4)
    assert cmd(c, M.MAV_CMD_CONDITION_YAW, 10.0, 0, 0, 0).result == M.MAV_RESULT_ACCEPTED


def test_lost_command_ack_retransmission_acts_once(boat):
    c = boat.client()
    assert cmd(c, M.MAV_CMD_CONDITION_YAW, 20.0, 0, 0, 0).result == M.MAV_RESULT_ACCEPTED
    # +15 deg relative, clockwise; the ACK "is lost", so the ground station sends it again with confirmation 1
    c.send(M.MAVLink_command_long_message(1, 191, M.MAV_CMD_CONDITION_YAW, 0, 15.0, 0, 1, 1, 0, 0, 0))
    c.send(M.MAVLink_command_long_message(1, 191, M.MAV_CMD_CONDITION_YAW, 1, 15.0, 0, 1, 1, 0, 0, 0))
    acks = [c.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_CONDITION_YAW)
            for _ in range(2)]
    assert [a.result for a in acks] == [M.MAV_RESULT_ACCEPTED] * 2
    c.mark()
    nvf_settles(c, "target", 35.0, 1e-4)  # 20 + 15, not 20 + 30
    # relative counter-clockwise (direction -1) from there
    assert cmd(c, M.MAV_CMD_CONDITION_YAW, 45.0, 0, -1, 1).result == M.MAV_RESULT_ACCEPTED
    c.mark()
    nvf_settles(c, "target", 350.0, 1e-4)  # 35 - 45, as a compass course
    assert cmd(c, M.MAV_CMD_CONDITION_YAW, 10.0, 0, 0, 0).result == M.MAV_RESULT_ACCEPTED


def test_unknown_and_bad_commands(boat):
    c = boat.client()
    assert cmd(c, 31000, 1.0).result == M.MAV_RESULT_UNSUPPORTED  # MAV_CMD_USER_1
    assert cmd(c, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0).result == M.MAV_RESULT_UNSUPPORTED
    c.send(M.MAVLink_command_int_message(1, 191, 0, 31001, 0, 0, 0, 0, 0, 0, 0, 0, 0.0))
    assert c.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == 31001).result == M.MAV_RESULT_UNSUPPORTED
    assert cmd(c, M.MAV_CMD_CONDITION_YAW, 400.0, 0, 0, 0).result == M.MAV_RESULT_DENIED
    assert "[0, 360]" in statustext(c, "CONDITION_YAW param1 = 400")
    assert cmd(c, M.MAV_CMD_CONDITION_YAW, 200.0, 0, 1, 1).result == M.MAV_RESULT_DENIED
    assert cmd(c, M.MAV_CMD_DO_SET_MODE, 1, 3).result == M.MAV_RESULT_DENIED
    assert "0 (MANUAL), 4 (HOLD), 10 (AUTO), 11 (RTL), 15 (GUIDED) or 13 (MANOEUVRE)" in statustext(c, "custom_mode = 3")
    assert cmd(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 0.5).result == M.MAV_RESULT_DENIED
    # a command for another component is not ours to answer
    start = c.mark()
    c.send(M.MAVLink_command_long_message(1, 1, 31000, 0, 0, 0, 0, 0, 0, 0, 0))
    assert not any(m.get_type() == "COMMAND_ACK" for m in until_barrier(c, start))


def test_modes_arming_and_reports(boat):
    c = boat.client()
    course = math.degrees(c.wait(is_t("ATTITUDE")).yaw) % 360.0
    assert cmd(c, M.MAV_CMD_DO_SET_MODE, 1, 4).result == M.MAV_RESULT_ACCEPTED
    held = float(re.search(r"holding (-?[0-9.]+) deg", statustext(c, "mode HOLD")).group(1))
    assert abs(held - course) < 0.5  # the course of the moment HOLD was entered (ATTITUDE relayed at 10 Hz)
    assert heartbeat(c, lambda m: m.custom_mode == 4).base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    c.mark()
    nvf_settles(c, "target", held, 0.05)  # HOLD tracks the held course, not AP_TARGET
    c.send(M.MAVLink_set_mode_message(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0))  # the SET_MODE message
    assert c.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == 11).result == M.MAV_RESULT_ACCEPTED
    statustext(c, "mode MANUAL")
    heartbeat(c, lambda m: m.custom_mode == 0)
    c.mark()
    srv = c.wait(is_t("SERVO_OUTPUT_RAW"))
    assert srv.servo1_raw == 1500  # MANUAL: rudder neutral
    assert cmd(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == M.MAV_RESULT_ACCEPTED
    statustext(c, "disarmed")
    hb = heartbeat(c, lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb.system_status == M.MAV_STATE_STANDBY
    assert cmd(c, M.MAV_CMD_DO_SET_MODE, 1, 10).result == M.MAV_RESULT_ACCEPTED
    c.mark()
    assert c.wait(is_t("SERVO_OUTPUT_RAW")).servo1_raw == 1500  # AUTO but disarmed: still neutral
    assert cmd(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    statustext(c, "armed")
    hb = heartbeat(c, lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb.custom_mode == 10 and hb.system_status == M.MAV_STATE_ACTIVE


def test_request_message_intervals_version_ping_timesync_ftp(boat):
    c = boat.client()
    ack = cmd(c, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    v = c.wait(is_t("AUTOPILOT_VERSION"))
    assert v.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 and v.capabilities & M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    assert v.flight_sw_version >> 24 == 0 and (v.flight_sw_version >> 16) & 0xFF == 1  # 0.1.0
    assert cmd(c, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1).result == M.MAV_RESULT_ACCEPTED
    c.wait(is_t("AUTOPILOT_VERSION"))
    assert cmd(c, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT).result == M.MAV_RESULT_ACCEPTED
    c.wait(is_t("GLOBAL_POSITION_INT"))
    assert cmd(c, M.MAV_CMD_REQUEST_MESSAGE, 9999).result == M.MAV_RESULT_DENIED
    # ATTITUDE at 20 Hz, then off, then the default (GCS_ATT_HZ = 10)
    assert cmd(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 50000).result == M.MAV_RESULT_ACCEPTED
    c.mark()
    n20 = len(c.collect(is_t("ATTITUDE"), 2.0))
    assert cmd(c, M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE).result == M.MAV_RESULT_ACCEPTED
    assert c.wait(is_t("MESSAGE_INTERVAL")).interval_us == 50000
    assert cmd(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1).result == M.MAV_RESULT_ACCEPTED
    c.mark()  # what was sent before the ACK arrived before it: from here on, none
    n_off = len(c.collect(is_t("ATTITUDE"), 1.0))
    assert cmd(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0).result == M.MAV_RESULT_ACCEPTED
    c.mark()
    n10 = len(c.collect(is_t("ATTITUDE"), 2.0))
    print(f"ATTITUDE in 2 s: {n20} at 50000 us, {n_off} in 1 s when off, {n10} in 2 s at the default 10 Hz")
    assert 34 <= n20 <= 42 and n_off == 0 and 16 <= n10 <= 22
    assert cmd(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 100).result == M.MAV_RESULT_DENIED
    assert cmd(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100000).result == M.MAV_RESULT_DENIED
    # PING and TIMESYNC
    c.send(M.MAVLink_ping_message(123456789, 42, 0, 0))
    p = c.wait(is_t("PING"))
    assert (p.time_usec, p.seq, p.target_system, p.target_component) == (123456789, 42, 255, 190)
    c.send(M.MAVLink_timesync_message(0, 987654321))
    ts = c.wait(is_t("TIMESYNC"))
    assert ts.ts1 == 987654321 and ts.tc1 > 0
    # MAVLink FTP (OpenFileRO of @PARAM/param.pck): a NAK, so the ground station uses the parameter protocol
    name = b"@PARAM/param.pck"
    req = struct.pack("<HBBBBBBI", 7, 0, 4, len(name), 0, 0, 0, 0) + name
    c.send(M.MAVLink_file_transfer_protocol_message(0, 1, 191, req.ljust(251, b"\x00")))
    f = c.wait(is_t("FILE_TRANSFER_PROTOCOL"))
    seq, session, opcode, size, req_op = struct.unpack_from("<HBBBB", bytes(f.payload))
    assert (f.target_system, f.target_component, seq, opcode, size, req_op) == (255, 190, 8, 129, 1, 4)


def test_telemetry(boat):
    c = boat.client()
    c.mark()
    att = c.wait(is_t("ATTITUDE"))
    gpi = c.wait(is_t("GLOBAL_POSITION_INT"))
    hud = c.wait(is_t("VFR_HUD"))
    srv = c.wait(is_t("SERVO_OUTPUT_RAW"))
    st = c.wait(is_t("SYS_STATUS"))
    assert abs(att.yaw) <= math.pi and 380000000 < gpi.lat < 390000000 and gpi.hdg < 36000
    assert abs(((hud.heading - math.degrees(att.yaw)) + 180) % 360 - 180) <= 2 and hud.groundspeed == pytest.approx(2.0, abs=0.05)
    assert 1100 <= srv.servo1_raw <= 1900
    want = M.MAV_SYS_STATUS_AHRS | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    assert st.onboard_control_sensors_present & want == want
    assert st.onboard_control_sensors_enabled & want == want  # armed in AUTO and commanding
    assert st.onboard_control_sensors_health & want == want
    assert st.onboard_control_sensors_present & M.MAV_SYS_STATUS_SENSOR_3D_GYRO  # the vehicle's own, relayed
    c.mark()
    names = {m.name for m in c.collect(is_t("NAMED_VALUE_FLOAT"), 1.2)}
    print(f"NAMED_VALUE_FLOAT names: {sorted(names)}")
    assert {"e_course", "d_hat", "w_n", "alpha_u", "rudder", "target"} <= names and all(len(n) <= 10 for n in names)
    assert nvf_name("d_hat_rad_s2") == "d_hat" and nvf_name("wn_rad_per_s") == "w_n"
    rudder = nvf(c, "rudder")
    assert abs(rudder) <= 35.0  # degrees at the edge


def test_second_ground_station_at_the_same_time(boat):
    a, b = boat.client(sysid=255, compid=190), boat.client(sysid=254, compid=190)
    a_start, _ = a.mark(), b.mark()
    b.send(M.MAVLink_param_request_list_message(1, 191))
    read(a, "VB_ZETA")  # while b's list streams
    assert a.wait(is_t("PARAM_VALUE")).param_id == "VB_ZETA"
    got_b = {b.wait(is_t("PARAM_VALUE")).param_index for _ in range(N_PARAMS)}
    assert got_b == set(range(N_PARAMS))
    a_values = [m for m in until_barrier(a, a_start) if m.get_type() == "PARAM_VALUE"]
    assert [m.param_id for m in a_values] == ["VB_ZETA"]  # the list went to b only
    b_start = b.mark()
    assert cmd(a, M.MAV_CMD_CONDITION_YAW, 12.0, 0, 0, 0).result == M.MAV_RESULT_ACCEPTED
    for c in (a, b):  # the event goes to both
        statustext(c, "target course 12.0 deg")
        c.wait(is_t("HEARTBEAT"))
    assert not any(m.get_type() == "COMMAND_ACK" for m in until_barrier(b, b_start))  # the answer only to a
    assert cmd(b, M.MAV_CMD_CONDITION_YAW, 10.0, 0, 0, 0).result == M.MAV_RESULT_ACCEPTED


def test_hostile_datagrams_cost_nothing(boat):
    c = boat.client()
    good = c.pack(M.MAVLink_param_request_read_message(1, 191, b"VB_DELTA", -1))
    start = c.mark()
    c.send_raw(good[:9])  # truncated: must not swallow the next datagram
    c.send(M.MAVLink_param_request_read_message(1, 191, b"VB_DELTA", -1))
    assert c.wait(is_t("PARAM_VALUE")).param_id == "VB_DELTA"
    # a payload longer than PARAM_REQUEST_READ's 20 bytes, with a valid CRC: dropped, not truncated
    from usv_mav.testing.fuzz import frame_v2

    c.send_raw(frame_v2(20, struct.pack("<hBB16s", -1, 1, 191, b"VB_DELTA") + b"\x01" * 30, 9, 255, 190,
                        M.MAVLink_param_request_read_message.crc_extra))
    c.send_raw(frame_v2(44444, b"\x01\x02\x03", 10, 255, 190, 0))  # unknown message id
    assert [m.param_id for m in until_barrier(c, start) if m.get_type() == "PARAM_VALUE"] == ["VB_DELTA"]


def test_accounting_at_exit(tmp_path):
    """The counters the service writes to --stats at exit, for what this test alone does to a boat of its own:
    exact, whichever other tests ran, in whatever order, or in parallel."""
    from usv_mav.testing.fuzz import frame_v2

    b = Boat(tmp_path / "boat")
    try:
        c = b.client()
        t0_ms = c.wait(is_t("ATTITUDE"), START_S).time_boot_ms  # the boat is steered
        assert heartbeat(c).system_status == M.MAV_STATE_ACTIVE
        start = c.mark()
        frame = c.pack(M.MAVLink_param_request_read_message(1, 191, b"VB_ZETA", -1))
        for _ in range(3):
            c.send_raw(frame)  # a duplicating link: 2 duplicates
        c.send_raw(frame[:9])  # truncated: no frame
        c.send_raw(frame_v2(20, struct.pack("<hBB16s", -1, 1, 191, b"VB_DELTA") + b"\x01" * 30, 9, 255, 190,
                            M.MAVLink_param_request_read_message.crc_extra))  # oversized
        c.send_raw(frame_v2(44444, b"\x01\x02\x03", 10, 255, 190, 0))  # unknown message id
        for command in (31000, 31001, M.MAV_CMD_NAV_TAKEOFF):  # 3 unsupported
            assert cmd(c, command).result == M.MAV_RESULT_UNSUPPORTED
        c.send(M.MAVLink_command_long_message(1, 191, M.MAV_CMD_CONDITION_YAW, 0, 10.0, 0, 0, 0, 0, 0, 0))
        c.send(M.MAVLink_command_long_message(1, 191, M.MAV_CMD_CONDITION_YAW, 1, 10.0, 0, 0, 0, 0, 0, 0))
        req = struct.pack("<HBBBBBBI", 7, 0, 4, 4, 0, 0, 0, 0) + b"@PAR"
        c.send(M.MAVLink_file_transfer_protocol_message(0, 1, 191, req.ljust(251, b"\x00")))
        got = until_barrier(c, start)
        assert [m.param_id for m in got if m.get_type() == "PARAM_VALUE"] == ["VB_ZETA"]
        assert sum(m.get_type() == "FILE_TRANSFER_PROTOCOL" for m in got) == 1
        assert [m.result for m in got if m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_CONDITION_YAW] \
            == [M.MAV_RESULT_ACCEPTED] * 2  # the retransmission answered again, not acted on twice
        # at least 1.5 s of the boat's time steered (however fast this machine ran the above), then the vehicle
        # goes silent: armed with a stale ATTITUDE is CRITICAL, and says so
        c.wait(lambda m: is_t("ATTITUDE")(m) and m.time_boot_ms >= t0_ms + 1500, START_S)
        b.veh.terminate()
        b.veh.wait(20)
        assert "ATTITUDE stale" in statustext(c, "rudder to neutral")
        hb = heartbeat(c, lambda m: m.system_status == M.MAV_STATE_CRITICAL, timeout=5.0)
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        c.mark()
        st = c.wait(is_t("SYS_STATUS"))
        assert not st.onboard_control_sensors_health & M.MAV_SYS_STATUS_AHRS
        assert not st.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    finally:
        stats = b.stop()
    g = stats["gcs"]
    print(json.dumps({k: g[k] for k in ("datagrams", "accepted", "dropped", "params")}, indent=1))
    assert g["dropped"]["duplicate"] == 2 and g["dropped"]["oversized"] == 1 and g["dropped"]["unknown_id"] == 1
    assert g["dropped"]["no_frame"] == 1
    assert g["retransmissions"] == 1 and g["unsupported"] == 3 and g["ftp_nak"] == 1
    # the boat was steered all along: every acceptable ATTITUDE answered
    assert stats["attitudes"] >= 50
    assert stats["commands"] + stats["commands_held"] == stats["attitudes"] - sum(stats["dropped"].values())
    assert "Traceback" not in b.log()


def test_the_standalone_presentation_is_component_1_and_serves_the_parameter_metadata(tmp_path):
    """GCS_PRESENT autopilot: where no flight controller is on the link the service is component 1, the surface
    boat a ground station makes a vehicle of; component 191 is then nobody. COMPONENT_METADATA (asked for as
    QGroundControl does, of component 1) gives the general metadata file, readable over MAVLink FTP."""
    b = Boat(tmp_path / "alone", "--set", "gcs.present=autopilot", vehicle=False)
    try:
        c = b.client()
        hb = heartbeat(c)
        assert (hb.get_srcSystem(), hb.get_srcComponent(), hb.type, hb.autopilot) == (
            1, 1, M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_GENERIC)
        c.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 397, 0, 0, 0, 0, 0, 0))
        ack = c.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_REQUEST_MESSAGE)
        meta = c.wait(lambda m: m.get_type() == "COMPONENT_METADATA")
        assert ack.result == M.MAV_RESULT_ACCEPTED and meta.uri == f"mftp://[;comp=1]{GENERAL_PATH}"
        req = struct.pack("<HBBBBBBI", 1, 0, 4, len(GENERAL_PATH), 0, 0, 0, 0) + GENERAL_PATH.encode()
        c.send(M.MAVLink_file_transfer_protocol_message(0, 1, 1, req.ljust(251, b"\x00")))
        f = c.wait(is_t("FILE_TRANSFER_PROTOCOL"))
        _, session, opcode, size = struct.unpack_from("<HBBB", bytes(f.payload))
        assert opcode == 128 and size == 4  # ACK with the file size
        c.send(M.MAVLink_param_request_read_message(1, 191, b"VB_ZETA", -1))  # 191 is nobody now
        assert c.collect(lambda m: m.get_type() == "PARAM_VALUE", 1.0) == []
        c.send(M.MAVLink_param_request_read_message(1, 1, b"VB_ZETA", -1))
        pv = c.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "VB_ZETA")
        assert pv.get_srcComponent() == 1
    finally:
        st = b.stop()
    assert st["gcs"]["not_for_us"] >= 1
