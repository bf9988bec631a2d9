"""What a SITL run reports when it does not go as the scenario says: a ground station changes the target (the
results are scored against the target as it changed: CSV, summary, plots), and Ctrl-C or SIGTERM ends a run
that had a duration (what ran is written, complete and marked interrupted). A reused output folder starts
clean. Real processes: usv-sitl (with the router of the routed topology), sim-vehicle, usv-autopilot, and a
pymavlink ground station where QGroundControl would be."""

from __future__ import annotations

import csv
import json
import math
import signal
import subprocess
import time

import numpy as np
import pytest

from tests.helpers import SITL
from usv_mav.mavlink.link import free_udp_port
from usv_mav.mavlink.link import mavlink as M
from usv_mav.testing.gcs_client import GcsClient

SAFETY_S = 60.0  # a safety net only
PNG = b"\x89PNG\r\n\x1a\n"


def _csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return {k: np.array([float(r[i]) for r in rows[1:]]) for i, k in enumerate(rows[0])}


def _wait_line(path, needle, proc, timeout=SAFETY_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = path.read_text(errors="replace") if path.exists() else ""
        if needle in text:
            return text
        assert proc.poll() is None, text
        time.sleep(0.05)
    raise AssertionError(f"no {needle!r} in {path}")


def _png_ok(path):
    data = path.read_bytes()
    return data[:8] == PNG and len(data) > 10_000


def test_a_target_changed_from_a_ground_station_is_scored_and_ctrl_c_leaves_a_complete_interrupted_run(tmp_path):
    port = free_udp_port()
    gcs = GcsClient(listen=("127.0.0.1", port))  # where QGroundControl listens; the router sends to it
    out, log = tmp_path / "run", tmp_path / "usv-sitl.log"
    p = subprocess.Popen([*SITL, "run", "--realtime", "--duration", "60", "--gcs", f"udpout:127.0.0.1:{port}",
                          "--out", str(out)], stdout=subprocess.PIPE, stderr=open(log, "wb"), text=True)
    try:
        gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 191, 30)
        # two seconds into the run (the flight controller's ATTITUDE, component 1, through the router)
        gcs.wait(lambda m: m.get_type() == "ATTITUDE" and m.get_srcComponent() == 1 and m.time_boot_ms >= 2000, 30)
        gcs.send(M.MAVLink_command_long_message(1, 191, M.MAV_CMD_CONDITION_YAW, 0, 90.0, 0, 0, 0, 0, 0, 0))
        ack = gcs.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_CONDITION_YAW, 10)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        t0 = time.monotonic()
        # the flight controller's ATTITUDE (component 1, through the router): the boat turns to 90 deg
        while True:
            att = gcs.wait(lambda m: m.get_type() == "ATTITUDE" and m.get_srcComponent() == 1, 5)
            if abs(math.degrees(att.yaw) - 90.0) < 1.0:
                break
            assert time.monotonic() - t0 < 40, "the boat never reached the new target"
        # as long at the new course as the turn took, and more: the steady error is measured over the second
        # half of the time since the change; then Ctrl-C, as a person would
        time.sleep(time.monotonic() - t0 + 3.0)
        p.send_signal(signal.SIGINT)
        rc = p.wait(SAFETY_S)
        stdout = p.stdout.read()
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        gcs.close()
    text = log.read_text()
    assert rc == 130, text
    # realtime feedback: what runs, how to stop it, where ground stations connect, progress
    assert "usv-sitl: weak / vbac in real time for 60 s; Ctrl-C stops it and writes what ran to" in text
    assert f"ground stations: the link sends to 127.0.0.1:{port}" in text and "component 191" in text
    assert "usv-autopilot: vehicle found on udpin:127.0.0.1" in text and "sim-vehicle: t = 10 s: course" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] is True and s["topology"] == "routed"
    assert 10.0 < s["duration_s"] < 55.0
    tc = s["target_changes"]
    assert [round(c["target_deg"], 6) for c in tc] == [10.0, 90.0] and tc[0]["t_s"] == 0.0 and tc[1]["t_s"] >= 2.0
    assert s["steady_error_deg"] < 5.0  # against 90 deg; against the scenario's 10 it would be about 80
    tr = _csv(out / "timeseries.csv")  # complete: one row per control period up to the interruption
    assert np.allclose(np.diff(tr["t_s"]), 0.02) and tr["t_s"][-1] == pytest.approx(s["duration_s"])
    before, after = tr["t_s"] < tc[1]["t_s"], tr["t_s"] >= tc[1]["t_s"]
    assert np.all(tr["target_deg"][before] == 10.0) and np.allclose(tr["target_deg"][after], 90.0)
    err = (tr["course_deg"] - tr["target_deg"] + 180.0) % 360.0 - 180.0
    assert np.allclose(err, tr["error_deg"], atol=1e-6)
    t = tr["t_s"]
    itae = float(np.sum(0.5 * (t[1:] * np.abs(err[1:]) + t[:-1] * np.abs(err[:-1])) * np.diff(t)))
    assert s["itae_deg_s2"] == pytest.approx(itae, rel=1e-6)
    stale = np.abs(tr["course_deg"] - 10.0)  # what the old report did: score against the scenario's 10 deg
    itae_10 = float(np.sum(0.5 * (t[1:] * stale[1:] + t[:-1] * stale[:-1]) * np.diff(t)))
    assert itae_10 > 5 * s["itae_deg_s2"]
    for f in ("course.png", "rudder.png", "disturbance.png"):
        assert _png_ok(out / f), f
    assert "interrupted at t =" in stdout and "against the target as it changed (10.0 -> 90.0 deg)" in stdout
    assert (out / "sitl.tlog").stat().st_size > 0 and (out / "gcs.tlog").stat().st_size > 0


def _start(argv, log, **kw):
    return subprocess.Popen([*SITL, *argv], stdout=subprocess.DEVNULL, stderr=open(log, "wb"), **kw)


def _exit_status(p, log, out, what: str) -> int:
    """p's exit status, or a failure that shows what every process of the run last said (its log and the
    run folder's autopilot and vehicle logs) when it is still running SAFETY_S after ``what``."""
    try:
        return p.wait(SAFETY_S)
    except subprocess.TimeoutExpired:
        said = [f"--- {f}:\n" + "\n".join(f.read_text(errors="replace").splitlines()[-15:])
                for f in (log, *sorted(out.glob("**/*.log"))) if f.is_file()]
        pytest.fail(f"usv-sitl still running {SAFETY_S:g} s after {what}\n" + "\n".join(said))


def test_sigterm_and_a_background_sigint_stop_a_run_with_its_results_and_a_reused_folder_starts_clean(tmp_path):
    out = tmp_path / "run"
    # a shell starts a background job with SIGINT ignored: usv-sitl still stops on it
    log = tmp_path / "a.log"
    p = _start(["run", "--realtime", "--duration", "60", "--out", str(out)], log,
               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        _wait_line(log, "sim-vehicle: t = 10 s", p)
        p.send_signal(signal.SIGINT)
        assert _exit_status(p, log, out, "SIGINT") == 130, log.read_text()
    finally:
        if p.poll() is None:
            p.kill()
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] is True and s["duration_s"] >= 10.0 and (out / "gcs.tlog").exists()
    # SIGTERM (kill, a service manager), into the same folder, with no ground-station link this time
    log = tmp_path / "b.log"
    p = _start(["run", "--realtime", "--duration", "60", "--no-gcs", "--out", str(out)], log)
    try:
        _wait_line(log, "vehicle found", p)
        time.sleep(2.0)
        p.send_signal(signal.SIGTERM)
        assert _exit_status(p, log, out, "SIGTERM") == 128 + signal.SIGTERM, log.read_text()
    finally:
        if p.poll() is None:
            p.kill()
    s2 = json.loads((out / "summary.json").read_text())
    assert s2["interrupted"] is True and 0.5 < s2["duration_s"] < s["duration_s"]
    assert not (out / "gcs.tlog").exists()  # the first run's file is gone: the folder started clean
    assert _png_ok(out / "course.png") and (out / "timeseries.csv").stat().st_size > 0
    # a folder that holds something else is refused, and nothing of it is deleted
    (out / "notes.txt").write_text("mine")
    r = subprocess.run([*SITL, "run", "--inprocess", "--duration", "5", "--out", str(out)], capture_output=True,
                       text=True, timeout=SAFETY_S)
    assert r.returncode == 2 and "holds 'notes.txt', which a run does not write" in r.stderr
    assert (out / "notes.txt").read_text() == "mine" and (out / "summary.json").exists()
