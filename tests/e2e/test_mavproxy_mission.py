"""The issue's must-show with MAVProxy from PyPI (installed and driven headless as in
tests/e2e/test_mavproxy_sitl.py, the standalone topology: the service is 1:1), against ``usv-sitl run
--realtime``: ``wp load`` uploads a 6-waypoint plan (MAVProxy's .waypoints: home, DO_CHANGE_SPEED, 6
waypoints), ``wp list`` downloads it (and it equals the file, item by item), ``mode AUTO`` starts it, the boat
completes it and MAVProxy receives every MISSION_ITEM_REACHED (in its telemetry log) and prints each one's
STATUSTEXT; the simulated boat's truth says it came within the acceptance radius of every waypoint, the plan is
persisted beside the parameter file (that it survives a restart is tests/integration/test_mission_protocol.py's),
and the QGroundControl .plan of the same route sails the same course in process.

To fit the suite's budget in real time the plan is compact: ``arc6`` (six 20 m legs, a 20 deg turn at each
waypoint, 6 m/s from its DO_CHANGE_SPEED), and the boat waits at home with no way on (surge 0) until then,
reaching the plan's speed with a 1 s time constant (``SIM_SPEED_TAU``; 5 s in the bundled scenarios): about
21 s of boat time, which here is wall time. Nothing is timed: every wait is for a message or a line, with a
deadline only, so the test is not ``serial``."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
from pathlib import Path

import numpy as np

from sim_vehicle.scenario import load_scenario
from tests.e2e.test_mavproxy_sitl import (MavProxy, TlogReader, from_boat, mavproxy_exe,  # noqa: F401
                                          start_sitl, stop_sitl)
from usv_mav.autopilot.presets import load_preset
from usv_mav.common.configfiles import load_yaml, resolve
from usv_mav.experiments.missions import bundled_plan, run_mission_inprocess
from usv_mav.guidance.geo import e7_to_rad, llh_to_flat_m
from usv_mav.mavlink.link import free_udp_port
from usv_mav.mavlink.link import mavlink as M
from usv_mav.mavlink.plan import load_plan_file, read_waypoints

PLAN = bundled_plan("arc6.waypoints")
PLAN_QGC = bundled_plan("arc6.plan")  # the same route as QGroundControl writes it (no home item)
RADIUS_M = 5.0  # WP_RADIUS
CONTROLLER = "pid-tuned"


def at_rest(tmp_path: Path) -> Path:
    """mission-calm with no way on and a 1 s speed response: the boat stays at home until the plan's
    DO_CHANGE_SPEED, then is at the plan's speed within a few seconds."""
    data = load_yaml(resolve("scenarios", "mission-calm"))
    data["motion"] = {**data["motion"], "surge_speed_m_s": 0.0, "speed_tau_s": 1.0}
    path = tmp_path / "mission-calm-at-rest.yaml"
    path.write_text(json.dumps(data))  # JSON is YAML
    return path


def quit_mavproxy(mp: MavProxy) -> None:
    """End of input, as Ctrl-D: MAVProxy's input loop stops it at once (its ``exit``, which MavProxy.stop
    types, is honoured only with ``requireexit`` set, so stop() waits 10 s and kills it)."""
    mp.p.stdin.close()
    try:
        mp.p.wait(10)
    except subprocess.TimeoutExpired:
        os.killpg(mp.p.pid, signal.SIGKILL)
        mp.p.wait()
        raise AssertionError("MAVProxy did not exit 10 s after the end of its input") from None


def closest_m(north_m: np.ndarray, east_m: np.ndarray, waypoints_ne: list[tuple[float, float]]) -> list[float]:
    return [float(np.min(np.hypot(north_m - n, east_m - e))) for n, e in waypoints_ne]


def test_mavproxy_uploads_lists_and_runs_a_six_waypoint_plan_in_real_time(mavproxy_exe, tmp_path):
    port = free_udp_port()
    params = tmp_path / "params.json"
    scenario = at_rest(tmp_path)
    sitl = start_sitl(tmp_path / "run", port, "--scenario", str(scenario), "--controller", CONTROLLER,
                      "--params-file", str(params))
    mp = MavProxy(mavproxy_exe, port, tmp_path / "mavproxy")
    tl = TlogReader(mp.tlog)
    planned = load_plan_file(PLAN)
    nav_seqs = [i for i, it in enumerate(planned.items) if it.command == M.MAV_CMD_NAV_WAYPOINT]
    speed = next(it.param2 for it in planned.items if it.command == M.MAV_CMD_DO_CHANGE_SPEED)
    assert len(nav_seqs) == 7 and speed == 6.0  # home and the 6 waypoints
    try:
        mp.expect(r"Detected vehicle 1:1 on link 0", 30)
        mp.expect(r"Received \d+ parameters", 30)
        mp.send("mode HOLD")  # usv-sitl run starts in AUTO on its target course; the plan starts on mode AUTO
        mp.expect(r"DO_SET_MODE: ACCEPTED", 5)

        n = tl.mark()  # before the upload: the boat's MISSION_ACK may reach the tlog before MAVProxy says "Sent all"
        mp.send(f"wp load {PLAN}")
        mp.expect(rf"Loaded {len(planned.items)} waypoints from", 10)
        mp.expect(rf"Sent all {len(planned.items)} waypoints", 10)
        ack = tl.wait(lambda m: from_boat(m) and m.get_type() == "MISSION_ACK", 5, n)
        assert ack.type == M.MAV_MISSION_ACCEPTED

        n = tl.mark()
        mp.send("wp list")
        mp.expect(rf"Requesting {len(planned.items)} waypoints", 10)
        lines = [mp.expect(r"(\d+) (\d+) (-?[\d.]+) (-?[\d.]+) (-?[\d.]+) p1=(-?[\d.]+) p2=(-?[\d.]+) "
                           r"p3=(-?[\d.]+) p4=(-?[\d.]+) cur=(\d) auto=(\d)", 10) for _ in planned.items]
        for got, want in zip(lines, planned.items):  # MAVProxy's printout of what it downloaded
            cmd, frame, x, y, z, p1, p2, p3, p4, cur, auto = (float(v) for v in got.groups())
            wx, wy = (want.x / 1e7, want.y / 1e7) if want.command == M.MAV_CMD_NAV_WAYPOINT else (want.x, want.y)
            assert (cmd, frame, p1, p2, p3, auto) == (want.command, want.frame, round(want.param1, 1),
                                                      round(want.param2, 1), round(want.param3, 1), want.autocontinue)
            assert abs(x - wx) < 2e-7 and abs(y - wy) < 2e-7 and z == want.z  # MAVProxy truncates to 1e-7 deg
        saved = mp.expect(rf"Saved {len(planned.items)} waypoints to (\S+)", 10).group(1)
        # what the boat sent, item by item, exactly (the MISSION_ITEM_INTs in MAVProxy's log)
        sent = {}
        tl.wait(lambda m: from_boat(m) and m.get_type() == "MISSION_ITEM_INT"
                and len({x.seq for x in tl.msgs[n:] if from_boat(x) and x.get_type() == "MISSION_ITEM_INT"})
                == len(planned.items), 5, n)
        for m in tl.msgs[n:]:
            if from_boat(m) and m.get_type() == "MISSION_ITEM_INT":
                sent[m.seq] = m
        assert sorted(sent) == list(range(len(planned.items)))
        for seq, want in enumerate(planned.items):
            got = sent[seq]
            assert (got.command, got.frame, got.x, got.y, got.autocontinue) == \
                   (want.command, want.frame, want.x, want.y, want.autocontinue), seq
            assert [got.param1, got.param2, got.param3, got.param4, got.z] == \
                   [np.float32(v) for v in (want.param1, want.param2, want.param3, want.param4, want.z)], seq
        back = read_waypoints(saved)  # the file MAVProxy saves what it downloaded to: the uploaded plan
        assert [(i.command, i.frame, i.param1, i.param2, i.param3, i.autocontinue) for i in back.items] == \
               [(i.command, i.frame, i.param1, i.param2, i.param3, i.autocontinue) for i in planned.items]
        assert max(max(abs(a.x - b.x), abs(a.y - b.y)) for a, b in zip(back.items, planned.items)) <= 10  # 1e-6 deg

        n = tl.mark()
        mp.send("mode AUTO")
        mp.expect(r"DO_SET_MODE: ACCEPTED", 5)
        reached = []
        for seq in nav_seqs:  # MAVProxy gets each MISSION_ITEM_REACHED, and prints the STATUSTEXT
            m = tl.wait(lambda m, s=seq: from_boat(m) and m.get_type() == "MISSION_ITEM_REACHED" and m.seq == s,
                        60, n)
            reached.append(m.seq)
            mp.expect(rf"Reached waypoint #{seq}\b", 10)
        mp.expect(r"mission complete", 10)
        cur = tl.wait(lambda m: from_boat(m) and m.get_type() == "MISSION_CURRENT"
                      and m.mission_state == M.MISSION_STATE_COMPLETE, 5, n)
        all_reached = [m.seq for m in tl.msgs[n:] if from_boat(m) and m.get_type() == "MISSION_ITEM_REACHED"]
        assert reached == nav_seqs and sorted(set(all_reached)) == nav_seqs and cur.total == len(planned.items)
        speeds = [m.airspeed for m in tl.msgs[n:] if m.get_type() == "VFR_HUD" and from_boat(m)]
        assert max(speeds) > speed - 0.1  # DO_CHANGE_SPEED 6 m/s went to the boat
        quit_mavproxy(mp)
        assert stop_sitl(sitl) == 0
    finally:
        mp.stop()
        if sitl.poll() is None:
            stop_sitl(sitl)
    log = (tmp_path / "run" / "sitl" / "autopilot.log").read_text()
    assert "Traceback" not in log and re.search(rf"mission: {len(planned.items)} items accepted", log)

    # the truth: the boat came within the acceptance radius of every waypoint (below, with the .plan's run)
    tr = np.genfromtxt(tmp_path / "run" / "sitl" / "vehicle-trace.csv", delimiter=",", names=True)
    home = (e7_to_rad(planned.items[0].x), e7_to_rad(planned.items[0].y))
    wps = [llh_to_flat_m(e7_to_rad(planned.items[s].x), e7_to_rad(planned.items[s].y), *home) for s in nav_seqs[1:]]
    st = json.loads((tmp_path / "run" / "sitl" / "autopilot-stats.json").read_text())
    times = [t for _, t in st["mission"]["reached"]]
    assert st["mission"]["state"] == "complete" and [s for s, _ in st["mission"]["reached"]] == nav_seqs
    assert st["mission"]["speed_commands"] >= 1
    assert json.loads((tmp_path / "mission.json").read_text())["items"][1]["param2"] == speed  # persisted

    # the .plan of the same route, in process on the same boat: the same course. AUTO began at times[0]
    # (item 0, home, reached at once), the in-process run at t = 0; the real-time boat's messages took
    # whatever the wall clock gave them, so the two agree to decimetres, not to the micrometre of two runs
    # in process (tests/unit/test_mission_runs.py)
    scen = load_scenario(scenario)
    inproc = run_mission_inprocess(scen, load_preset(CONTROLLER, scen.gains_scenario), load_plan_file(PLAN_QGC))
    ip = inproc.trace
    assert inproc.summary["completed"] and [s for s, _ in inproc.summary["reached"]] == list(range(1, 7))
    t_ip = [t for _, t in inproc.summary["reached"]]
    sel = (tr["t_s"] >= times[0]) & (tr["t_s"] <= times[-1])  # from mode AUTO to the plan's end
    rt = closest_m(tr["north_m"][sel], tr["east_m"][sel], wps)
    upto = ip["t_s"] <= t_ip[-1]
    ip_closest = closest_m(ip["north_m"][upto], ip["east_m"][upto], wps)
    t_rel = tr["t_s"][sel] - times[0]
    dev = np.hypot(np.interp(t_rel, ip["t_s"], ip["north_m"]) - tr["north_m"][sel],
                   np.interp(t_rel, ip["t_s"], ip["east_m"]) - tr["east_m"][sel])
    print(f"real time: closest approach to each waypoint [m] {[round(c, 2) for c in rt]}, the plan "
          f"{times[-1] - times[0]:.2f} s of boat time from mode AUTO; the .plan in process: "
          f"{[round(c, 2) for c in ip_closest]}, {t_ip[-1]:.2f} s; the tracks at most {dev.max():.3f} m apart")
    assert max(rt) < RADIUS_M and max(ip_closest) < RADIUS_M
    assert abs((times[-1] - times[0]) - t_ip[-1]) < 0.5
    assert dev.max() < 1.0
