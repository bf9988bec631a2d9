"""The daemon asks the flight controller for its streams and checks what arrives: against a sim-vehicle that,
like ArduPilot on a port whose SRn_ rates are 0, streams nothing until asked (``streams: requested``), it gets
ATTITUDE at 50 Hz by itself; when the vehicle delivers less (``max_stream_hz``), it says so within 2 s; with no
vehicle it says what it waits for, and on which link, until the vehicle is found."""

from __future__ import annotations

import json
import queue
import subprocess
import threading
import time

import pytest

from tests.helpers import AUTOPILOT, VEHICLE, finish, stop
from usv_mav.mavlink.link import free_udp_port
from usv_mav.mavlink.link import mavlink as M

pytestmark = pytest.mark.serial  # rates and warnings timed in wall-clock seconds

SAFETY_S = 30.0  # a safety net only


class Lines:
    """A process's stderr, line by line, each with the monotonic time it arrived."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.q: "queue.Queue[tuple[float, str] | None]" = queue.Queue()
        self.seen: list[tuple[float, str]] = []
        threading.Thread(target=self._read, args=(proc,), daemon=True).start()

    def _read(self, proc) -> None:
        for line in proc.stderr:
            self.q.put((time.monotonic(), line.rstrip("\n")))
        self.q.put(None)

    def wait(self, needle: str, timeout: float = SAFETY_S) -> tuple[float, str]:
        for t, line in self.seen:
            if needle in line:
                return t, line
        deadline = time.monotonic() + timeout
        while True:
            try:
                item = self.q.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(f"no line with {needle!r}; got:\n" + "\n".join(s for _, s in self.seen))
            if item is None:
                raise AssertionError(f"the process ended without {needle!r}:\n" + "\n".join(s for _, s in self.seen))
            self.seen.append(item)
            if needle in item[1]:
                return item


def autopilot(tmp_path, port, *extra):
    p = subprocess.Popen([*AUTOPILOT, "--no-gcs", "--vehicle", f"udpin:127.0.0.1:{port}", "--controller",
                          "pid-paper", "--stats", str(tmp_path / "ap.json"), "--exit-on-stdin-eof", *extra],
                         stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    return p, Lines(p)


def vehicle(tmp_path, port, *extra):
    return subprocess.Popen([*VEHICLE, "--out", f"udpout:127.0.0.1:{port}", "--stats", str(tmp_path / "veh.json"),
                             "--exit-on-stdin-eof", "--set", "peer_timeout_s=30", "--set", "streams=requested",
                             *extra], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_against_a_vehicle_that_streams_nothing_until_asked_the_daemon_gets_50_hz_attitude(tmp_path):
    port = free_udp_port()
    ap, lines = autopilot(tmp_path, port)
    veh = vehicle(tmp_path, port, "--lockstep", "--duration", "5")
    try:
        assert finish(veh, SAFETY_S) == 0  # 5 s of vehicle time: it only starts once ATTITUDE was asked for
        lines.wait("vehicle found on udpin:127.0.0.1")
    finally:
        stop(ap)
    v, a = json.loads((tmp_path / "veh.json").read_text()), json.loads((tmp_path / "ap.json").read_text())
    assert v["flight_controller"]["attitude_interval_us"] == [20000]  # as asked: 50 Hz
    assert v["sent"]["ATTITUDE"] == 250 == a["attitudes"] and a["commands"] == 250  # every period, from t = 0
    assert v["lockstep_timeouts"] == 0
    w = a["vehicle_watch"]
    assert w["requests"]["ATTITUDE"] == {"hz": 50.0, "tries": 1, "result": M.MAV_RESULT_ACCEPTED}
    assert all(r["result"] == M.MAV_RESULT_ACCEPTED for r in w["requests"].values())
    assert w["attitude_rate_hz"] == 50.0 and w["rate_warnings"] == 0
    # telemetry at the 4 Hz asked: every 12th of the 250 periods, from the one its request arrived in; the
    # navigator's position at LNK_POS_HZ (10 Hz): every 5th, from the period its request arrived in (within
    # the first ten: a period is 20 ms of lockstep, and the request follows ATTITUDE's)
    assert abs(v["sent"]["VFR_HUD"] - 250 / 12) < 1.0
    assert 250 / 5 - 2 <= v["sent"]["GLOBAL_POSITION_INT"] <= 250 / 5


def test_the_daemon_warns_within_2_s_when_the_vehicle_delivers_less_than_asked(tmp_path):
    port = free_udp_port()
    ap, lines = autopilot(tmp_path, port)
    veh = vehicle(tmp_path, port, "--realtime", "--duration", "0", "--set", "max_stream_hz=10")
    try:
        t_found, _ = lines.wait("vehicle found on udpin:127.0.0.1")
        t_warn, warn = lines.wait("warning: the vehicle sends ATTITUDE at")
        print(f"rate warning {t_warn - t_found:.2f} s after 'vehicle found': {warn}")
        assert t_warn - t_found <= 2.0, (t_warn - t_found, warn)
        assert "ATTITUDE at 10 Hz" in warn and "50 Hz the controller needs (LNK_ATT_HZ)" in warn
    finally:
        stop(veh)
        stop(ap)
    a = json.loads((tmp_path / "ap.json").read_text())
    assert a["vehicle_watch"]["rate_low"] is True and a["vehicle_watch"]["rate_warnings"] == 1


def test_with_no_vehicle_the_daemon_says_what_it_waits_for_and_when_it_is_found(tmp_path):
    port = free_udp_port()
    ap, lines = autopilot(tmp_path, port)
    try:
        t0, _ = lines.wait("usv-autopilot: pid-paper")  # the start line
        t1, line = lines.wait("waiting for the vehicle")
        assert 1.5 <= t1 - t0 <= 4.0, t1 - t0
        assert f"(system 1, component 1: HEARTBEAT and ATTITUDE) on udpin:127.0.0.1:{port}" in line
        assert not any("the gains are scaled to" in s for _, s in lines.seen)  # lanxin's gear: the hull's tau
        veh = vehicle(tmp_path, port, "--realtime", "--duration", "0")
        try:
            _, found = lines.wait("vehicle found")
            assert "system 1, component 1, MAV_TYPE_SURFACE_BOAT, MAV_AUTOPILOT_ARDUPILOTMEGA" in found
        finally:
            stop(veh)
    finally:
        stop(ap)


def test_a_flight_controller_that_forgets_the_request_is_asked_again(tmp_path):
    """A reboot: the vehicle's time starts again and its streams are off until asked. sim-vehicle restarted
    (streams: requested) on the same port stands for it; the daemon, finding ATTITUDE short, asks again."""
    port = free_udp_port()
    ap, lines = autopilot(tmp_path, port)
    try:
        veh = vehicle(tmp_path, port, "--realtime", "--duration", "3")
        assert finish(veh, SAFETY_S) == 0
        veh = vehicle(tmp_path, port, "--realtime", "--duration", "0")  # the "rebooted" flight controller
        try:
            lines.wait("warning: the vehicle sends no ATTITUDE")  # the first one never went out: the gap
            lines.wait("ATTITUDE at 50 Hz again", 15)
        finally:
            stop(veh)
    finally:
        stop(ap)
    v, a = json.loads((tmp_path / "veh.json").read_text()), json.loads((tmp_path / "ap.json").read_text())
    assert v["flight_controller"]["attitude_interval_us"] == [20000]  # the second one was asked, and streams
    assert a["vehicle_watch"]["asked_again"] >= 1


def test_the_daemon_says_when_the_steering_gear_sets_the_gains_time_scale(tmp_path):
    """A told gear slower than GEAR_LAG_SHARE_MAX x the hull's tau (usv_mav.autopilot.scaling.loop_scales): one
    line at start names the field, the value and the time scale the gains are scaled to."""
    (tmp_path / "slow-gear.yaml").write_text("K_per_s: 0.4\nT_s: 0.6\nalpha_s2_rad2: 1.0\nrudder_max_deg: 35.0\n"
                                            "rudder_rate_max_deg_s: 20.0\nrudder_lag_s: 0.5\n")
    port = free_udp_port()
    ap, lines = autopilot(tmp_path, port, "--vehicle-model", str(tmp_path / "slow-gear.yaml"))
    try:
        _, note = lines.wait("the gains are scaled to")
        # lanxin's hull: tau = T = 0.6 s; 0.5 s / 0.22 = 2.27 s
        assert "vehicle_model.rudder_lag_s = 0.5 s is over 0.22 x the hull's time scale (0.6 s)" in note
        assert "steering gear's 2.27 s" in note
        lines.wait("waiting for the vehicle")
    finally:
        stop(ap)
