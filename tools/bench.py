"""Benchmark (not a test) of this machine: the control core and the MAVLink SITL.

    .venv/bin/python tools/bench.py [--section core|sitl|all] [--json FILE] [--latency-s 20]

sitl section:
  * lockstep real-time factor at 50 Hz: simulated seconds per wall second of the stepping phase (measured
    by sim-vehicle from its first to its last period; process start-up is reported separately), `weak`
    scenario, two processes talking MAVLink 2 over UDP on 127.0.0.1, for vbac and pid-paper;
  * ATTITUDE-in -> servo-command-out latency in realtime mode, measured on the autopilot's side: from the
    moment the ATTITUDE datagram is readable (select returns) to the moment the rudder command has been
    written to the socket, p50/p99/max over every ATTITUDE of a realtime run.
flood section:
  * the same latency while a ground station floods the service's GCS endpoint with --flood-hz messages a second
    (half COMMAND_LONG REQUEST_MESSAGE, the rest PARAM_REQUEST_READ by index with a PARAM_REQUEST_LIST every
    tenth message), beside a run without it.
junk section:
  * the same latency (and its p99 from the kernel's arrival time of the ATTITUDE) while --junk-senders one-datagram
    senders, each its own 127.0.0.0/8 address listening for an answer (usv_mav/testing/flood.py), hit the
    autopilot's vehicle port at --junk-hz, beside a quiet run: ITAE, how many senders were answered (0 wanted).
stalls section:
  * how often this machine takes the core away from a thread that wants it: one thread at SCHED_FIFO
    --realtime-priority (where permitted) spins on the clock for --stalls-s seconds in 0.5 s bursts (under the
    kernel's real-time throttle) and counts the gaps between consecutive clock reads, with the VM's steal time
    (/proc/stat) over the same seconds. No process of ours can preempt that thread; what stops it is the
    hypervisor or an interrupt. The share of 1 ms windows hit by a gap of 3 ms or more bounds how often a
    command that needs 1 ms of CPU can wait 3 ms more, at any priority.
core section: tools/bench_core.py (controller update cost, in-process simulation speed).
campaign section: tools/bench_campaign.py (the compiled in-process run against the plain one: CPU per 100 s
run, runs/s/core, the speed-up and the agreement, on the same machine in the same run).

Prints a table, then the same numbers as JSON (also written to --json FILE).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("MAVLINK20", "1")  # pymavlink picks the wire protocol at import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

import bench_campaign  # noqa: E402
import bench_core  # noqa: E402
import usv_mav.cli.autopilot  # noqa: E402,F401  (the daemon's imports: the heap full_collection_ms measures)
from sim_vehicle.scenario import load_scenario  # noqa: E402
from usv_mav.autopilot.presets import load_preset  # noqa: E402
from usv_mav.common.scheduling import freeze_startup_heap, realtime_scheduling  # noqa: E402
from usv_mav.experiments.sitl import run_sitl  # noqa: E402
from usv_mav.mavlink.link import free_udp_port  # noqa: E402
from usv_mav.testing.flood import JunkFlood, wait_for_relayed_attitude  # noqa: E402

TARGETS = {"lockstep_rtf_min": 100.0, "latency_p99_us_max": 2000.0, "flood_latency_p99_us_max": 5000.0}


def flood_section(duration_s: float, flood_hz: float, preset_name: str = "vbac") -> dict:
    """Realtime SITL with and without a ground station flooding the GCS endpoint at ``flood_hz``."""

    scen = load_scenario("weak").with_overrides(duration_s=duration_s, control_rate_hz=50.0)
    preset = load_preset(preset_name, scen.name)
    out = {"preset": preset_name, "duration_s": duration_s, "flood_hz": flood_hz}
    for label, rate in (("quiet", 0.0), ("flooded", flood_hz)):
        port = free_udp_port()
        stop = threading.Event()
        sent = [0]

        def flood() -> None:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            enc = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
            def msg(i: int):  # never byte-identical within the link's 2 s duplicate window
                if i % 2 == 0:
                    return mavlink.MAVLink_command_long_message(1, 0, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                                                mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, i, 0, 0, 0,
                                                                0, 0)
                if i % 10 == 1:
                    return mavlink.MAVLink_param_request_list_message(1, 0)
                return mavlink.MAVLink_param_request_read_message(1, 0, b"", i % 89)

            t_next = time.monotonic()
            i = 0
            while not stop.is_set():
                data = msg(i).pack(enc)
                enc.seq = (enc.seq + 1) % 256
                try:
                    sock.sendto(data, ("127.0.0.1", port))
                    sent[0] += 1
                except OSError:
                    pass
                i += 1
                t_next += 1.0 / rate
                time.sleep(max(0.0, t_next - time.monotonic()))
            sock.close()

        th = threading.Thread(target=flood, daemon=True) if rate > 0 else None
        if th is not None:
            th.start()
        try:
            res = run_sitl(scen, preset, None, argparse.Namespace(clock="realtime", gcs=f"udpin:127.0.0.1:{port}"))
        finally:
            stop.set()
            if th is not None:
                th.join(2.0)
        ast = res.sitl["autopilot"]
        out[label] = {**ast["latency_us"], "flood_sent": sent[0], "flood_rate_hz": sent[0] / duration_s,
                      "commands": ast.get("commands"), "attitudes": ast.get("attitudes"),
                      "gcs": ast.get("gcs"),
                      "itae_deg_s2": res.summary["itae_deg_s2"]}
    return out


def format_flood(res: dict) -> str:
    lines = [f"ground-station flood (realtime SITL, {res['preset']}, {res['duration_s']:g} s, GCS flooded at "
             f"{res['flood_hz']:g} msg/s)"]
    for label in ("quiet", "flooded"):
        r = res[label]
        lines.append(f"  {label:<8} latency p50 {r['p50']:.0f} us, p99 {r['p99']:.0f} us, max {r['max']:.0f} us over "
                     f"{r['samples']} commands; flood {r['flood_rate_hz']:.0f} msg/s; ITAE {r['itae_deg_s2']:.2f}")
    lines.append(f"  target: p99 < {TARGETS['flood_latency_p99_us_max']:g} us under the flood")
    return "\n".join(lines)


def cpu_hogs(n: int) -> list:
    """``n`` CPU-bound processes at the ordinary priority: what else a companion computer runs (a camera pipeline,
    a logger), or another job on the same cores."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def junk_section(duration_s: float, senders: int, rate_hz: float, preset_name: str = "vbac",
                 realtime_priority: int = 0, hogs: int = 0) -> dict:
    """Realtime SITL with and without junk from ``senders`` distinct addresses at the vehicle port, the daemon at
    SCHED_FIFO ``realtime_priority`` (0: the ordinary scheduler), beside ``hogs`` CPU-bound processes."""

    scen = load_scenario("weak").with_overrides(duration_s=duration_s)
    preset = load_preset(preset_name, scen.name)
    out = {"preset": preset_name, "duration_s": duration_s, "senders": senders, "rate_hz": rate_hz,
           "realtime_priority": realtime_priority, "hogs": hogs}
    for label in ("quiet", "junk"):
        port, gport = free_udp_port(), free_udp_port()
        flood = JunkFlood(("127.0.0.1", port), senders, rate_hz, seed=12) if label == "junk" else None

        def start_when_steered() -> None:  # once the autopilot relays the boat's ATTITUDE, it has learned it
            if wait_for_relayed_attitude(("127.0.0.1", gport)) is not None and flood is not None:
                flood.run()

        th = threading.Thread(target=start_when_steered, daemon=True)
        th.start()
        load = cpu_hogs(hogs)
        try:
            res = run_sitl(scen, preset, None, argparse.Namespace(clock="realtime", port=port,
                                                                  gcs=f"udpin:127.0.0.1:{gport}"),
                           autopilot_extra=("--realtime-priority", str(realtime_priority)))
        finally:
            for h in load:
                h.kill()
                h.wait()
        th.join(60.0)
        ast = res.sitl["autopilot"]
        out[label] = {**ast["latency_us"], "arrival_p99": ast["arrival_latency_us"]["p99"],
                      "cpu_p99": ast["cpu_latency_us"]["p99"],
                      "itae_deg_s2": res.summary["itae_deg_s2"], "attitudes": ast["attitudes"],
                      "commands": ast["commands"], "vehicle_link": ast["vehicle_link"],
                      "flood": flood.stats if flood is not None else None, "scheduling": ast.get("scheduling")}
    return out


def format_junk(res: dict) -> str:
    lines = [f"junk at the vehicle port (realtime SITL, {res['preset']}, {res['duration_s']:g} s, {res['senders']} "
             f"one-datagram senders at {res['rate_hz']:g}/s, each its own loopback address; daemon "
             f"{'SCHED_FIFO ' + str(res['realtime_priority']) if res['realtime_priority'] else 'ordinary scheduler'}"
             f", beside {res['hogs']} CPU-bound processes)"]
    for label in ("quiet", "junk"):
        r = res[label]
        fl = r["flood"] or {}
        lines.append(f"  {label:<6} latency p50 {r['p50']:.0f} us, p99 {r['p99']:.0f} us (from arrival {r['arrival_p99']:.0f}"
                     f" us; the daemon's own CPU {r['cpu_p99']:.0f} us), max {r['max']:.0f} us; ITAE "
                     f"{r['itae_deg_s2']:.3f}; {r['commands']} commands for "
                     f"{r['attitudes']} ATTITUDEs" + (f"; {fl.get('answered_senders')} of {fl.get('sent')} senders "
                                                      f"answered" if fl else ""))
    q, j = res["quiet"], res["junk"]
    lines.append(f"  ITAE junk / quiet {j['itae_deg_s2'] / q['itae_deg_s2']:.4f} (goal: within 5 %), latency p99 under "
                 f"junk {j['p99']:.0f} us (goal < {TARGETS['flood_latency_p99_us_max']:g} us)")
    return "\n".join(lines)


def steal_ticks() -> int:
    """The VM's steal time so far, in USER_HZ ticks summed over the cores (0 where /proc/stat has none)."""
    try:
        with open("/proc/stat") as f:
            cpu = f.readline().split()
        return int(cpu[8]) if len(cpu) > 8 else 0
    except OSError:
        return 0


def full_collection_ms(repeats: int = 5) -> dict:
    """A full garbage collection with the daemon's modules loaded, before and after freeze_startup_heap (the
    daemon's start-up), median of ``repeats`` [ms]."""

    def timed() -> float:
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter_ns()
            gc.collect()
            out.append((time.perf_counter_ns() - t0) / 1e6)
        return statistics.median(out)

    before, objects = timed(), len(gc.get_objects())
    frozen = freeze_startup_heap()
    after = timed()
    gc.unfreeze()
    return {"objects": objects, "frozen": frozen, "full_collection_ms": before, "after_freeze_ms": after}


def stalls_section(duration_s: float, realtime_priority: int) -> dict:
    """Gaps in a spinning thread at SCHED_FIFO ``realtime_priority`` (usv_mav.common.scheduling)."""

    heap = full_collection_ms()
    sched = realtime_scheduling(realtime_priority) if realtime_priority else {"policy": "other", "refused": []}
    clock = time.perf_counter_ns
    edges_us = (100, 300, 1000, 3000, 10000)
    counts = [0] * len(edges_us)
    worst_ns = spun_ns = 0
    big_gaps_ns = []
    ticks0, hz = steal_ticks(), os.sysconf("SC_CLK_TCK")
    t_end = clock() + int(duration_s * 1e9)
    while clock() < t_end:
        last = t0 = clock()
        burst_end = t0 + 500_000_000
        while last < burst_end:
            now = clock()
            gap = now - last
            if gap > 100_000:
                for i, e in enumerate(edges_us):
                    if gap >= e * 1000:
                        counts[i] += 1
                if gap >= 3_000_000:
                    big_gaps_ns.append(gap)
                worst_ns = max(worst_ns, gap)
            last = now
        spun_ns += last - t0
        time.sleep(0.1)  # below the real-time throttle (95 % of each second), so the kernel never stops it
    steal_s = (steal_ticks() - ticks0) / hz
    spun_s = spun_ns / 1e9
    # a 1 ms stretch of work is hit by a gap of >= 3 ms if the gap starts inside it: one window per gap
    hit_share = len(big_gaps_ns) * 1e-3 / spun_s if spun_s else float("nan")
    return {"duration_s": duration_s, "spun_s": spun_s, "scheduling": sched,
            "gaps_at_least_us": dict(zip([str(e) for e in edges_us], counts)), "worst_gap_us": worst_ns / 1e3,
            "gaps_3ms_per_s": len(big_gaps_ns) / spun_s if spun_s else float("nan"),
            "stalled_share_3ms": sum(big_gaps_ns) / 1e9 / spun_s if spun_s else float("nan"),
            "one_ms_windows_hit_share": hit_share, "steal_s": steal_s, "cores": os.cpu_count(), "gc": heap}


def format_stalls(res: dict) -> str:
    g = res["gaps_at_least_us"]
    sch = res["scheduling"]
    who = (f"SCHED_FIFO {sch.get('priority')}" if sch.get("policy") == "fifo"
           else "the ordinary scheduler" + (f" (refused: {'; '.join(sch['refused'])})" if sch.get("refused") else ""))
    return "\n".join([
        f"stalls of a spinning thread under {who}, {res['spun_s']:.1f} s spun",
        "  gaps >= " + ", ".join(f"{k} us: {v}" for k, v in g.items()) + f"; worst {res['worst_gap_us']:.0f} us",
        f"  gaps >= 3 ms: {res['gaps_3ms_per_s']:.2f} per second, {100 * res['stalled_share_3ms']:.2f} % of the time; "
        f"a 1 ms stretch of work is hit by one {100 * res['one_ms_windows_hit_share']:.3f} % of the time",
        f"  steal time of the VM over the run: {res['steal_s']:.2f} s on {res['cores']} cores",
        f"  a full garbage collection with the daemon's {res['gc']['objects']} start-up objects: "
        f"{res['gc']['full_collection_ms']:.2f} ms; after freeze_startup_heap ({res['gc']['frozen']} frozen): "
        f"{res['gc']['after_freeze_ms']:.3f} ms"])


def sitl_section(latency_s: float, presets: list[str]) -> dict:

    out: dict = {"lockstep": [], "realtime_latency": None, "targets": TARGETS,
                 "loadavg_before": [round(x, 2) for x in os.getloadavg()]}
    scen = load_scenario("weak").with_overrides(control_rate_hz=50.0)
    for name in presets:
        preset = load_preset(name, scen.name)
        t0 = time.perf_counter()
        res = run_sitl(scen, preset, None, argparse.Namespace(clock="lockstep"))
        wall = time.perf_counter() - t0
        v, a = res.sitl["vehicle"], res.sitl["autopilot"]
        cpu = v["cpu_s"] + a["cpu_s"]
        out["lockstep"].append({"preset": name, "rate_hz": v["rate_hz"], "sim_s": v["sim_s"],
                                "stepping_wall_s": v["wall_s"], "realtime_factor": v["realtime_factor"],
                                "cpu_s_vehicle": v["cpu_s"], "cpu_s_autopilot": a["cpu_s"],
                                "cpu_bound_realtime_factor": v["sim_s"] / cpu if cpu > 0 else None,
                                "end_to_end_wall_s": wall, "lockstep_timeouts": v["lockstep_timeouts"],
                                "itae_deg_s2": res.summary["itae_deg_s2"]})
    rt = scen.with_overrides(duration_s=latency_s)
    res = run_sitl(rt, load_preset(presets[0], rt.name), None, argparse.Namespace(clock="realtime"))
    lat = res.sitl["autopilot"]["latency_us"]
    out["realtime_latency"] = {"preset": presets[0], "duration_s": latency_s, **lat,
                               "realtime_factor": res.sitl["vehicle"]["realtime_factor"]}
    out["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    return out


def format_sitl(res: dict) -> str:
    lines = ["MAVLink SITL (two processes, MAVLink 2 over UDP on 127.0.0.1, weak, 50 Hz)",
             f"  {'lockstep':<12}{'RTF':>10}{'stepping s':>12}{'end-to-end s':>14}{'timeouts':>10}"
             f"{'CPU s (boat+ap)':>18}{'CPU-bound RTF':>15}"]
    for r in res["lockstep"]:
        lines.append(f"  {r['preset']:<12}{r['realtime_factor']:>9.1f}x{r['stepping_wall_s']:>12.2f}"
                     f"{r['end_to_end_wall_s']:>14.2f}{r['lockstep_timeouts']:>10d}"
                     f"{r['cpu_s_vehicle']:>9.2f}+{r['cpu_s_autopilot']:<8.2f}{r['cpu_bound_realtime_factor']:>14.1f}x")
    lat = res["realtime_latency"]
    lines.append(f"  realtime {lat['preset']}, {lat['duration_s']:g} s: ATTITUDE-in -> servo-command-out latency "
                 f"(autopilot side) p50 {lat['p50']:.0f} us, p99 {lat['p99']:.0f} us, max {lat['max']:.0f} us "
                 f"over {lat['samples']} commands")
    lines.append(f"  targets: lockstep >= {TARGETS['lockstep_rtf_min']:g}x, latency p99 < "
                 f"{TARGETS['latency_p99_us_max']:g} us")
    lines.append(f"  load average (1/5/15 min) before / after: {res['loadavg_before']} / {res['loadavg_after']} "
                 f"on {os.cpu_count()} cores (other work on the machine slows the lockstep ping-pong)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--section", choices=("core", "sitl", "flood", "campaign", "junk", "stalls", "all"), default="all")
    p.add_argument("--repeats", type=int, default=20, help="compiled runs per preset (campaign section)")
    p.add_argument("--junk-senders", type=int, default=20000, help="junk section: distinct one-datagram senders")
    p.add_argument("--junk-hz", type=float, default=1400.0, help="junk section: senders started per second")
    p.add_argument("--junk-s", type=float, default=20.0, help="length of each junk-section run [s]")
    p.add_argument("--realtime-priority", type=int, default=0,
                   help="junk and stalls sections: SCHED_FIFO priority (0: the ordinary scheduler)")
    p.add_argument("--stalls-s", type=float, default=20.0, help="stalls section: seconds of spinning")
    p.add_argument("--hogs", type=int, default=0, help="junk section: CPU-bound processes running beside it")
    p.add_argument("--flood-hz", type=float, default=500.0, help="ground-station flood rate [msg/s]")
    p.add_argument("--flood-s", type=float, default=20.0, help="length of each flood-section run [s]")
    p.add_argument("--json", type=Path, default=None, help="also write the JSON here")
    p.add_argument("--latency-s", type=float, default=20.0, help="length of the realtime run [s]")
    p.add_argument("--presets", default="vbac,pid-paper", help="presets for the lockstep runs (first: latency)")
    args = p.parse_args(argv)
    res: dict = {}
    tables = []
    if args.section in ("core", "all"):
        res["core"] = bench_core.run()
        tables.append(bench_core.format_table(res["core"]))
    if args.section in ("campaign", "all"):
        res["campaign"] = bench_campaign.run(args.repeats)
        tables.append(bench_campaign.format_table(res["campaign"]))
    if args.section in ("sitl", "all"):
        res["sitl"] = sitl_section(args.latency_s, [s for s in args.presets.split(",") if s])
        tables.append(format_sitl(res["sitl"]))
    if args.section in ("flood", "all"):
        res["flood"] = flood_section(args.flood_s, args.flood_hz)
        tables.append(format_flood(res["flood"]))
    if args.section in ("junk", "all"):
        res["junk"] = junk_section(args.junk_s, args.junk_senders, args.junk_hz,
                                   realtime_priority=args.realtime_priority, hogs=args.hogs)
        tables.append(format_junk(res["junk"]))
    if args.section == "stalls":  # not in all: it takes a core at real-time priority for its seconds
        res["stalls"] = stalls_section(args.stalls_s, args.realtime_priority)
        tables.append(format_stalls(res["stalls"]))
    print("\n\n".join(tables))
    text = json.dumps(res, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
