"""MAVLink SITL: the simulated boat (``sim-vehicle``) and the autopilot (``usv-autopilot``) as two separate
processes talking MAVLink 2 over UDP on 127.0.0.1, the way the autopilot runs on a boat.

``run_sitl`` writes the exact inputs of both processes (scenario, vehicle model, controller preset, service
config) into ``OUT/sitl/``, starts the autopilot listening on a UDP port and the vehicle sending to it, waits
for the vehicle to finish the scenario (or for Ctrl-C when the duration is 0), stops the autopilot and builds
the same :class:`~usv_mav.experiments.sim.RunResult` as the in-process run from the vehicle's truth trace (one row per
control period) and the autopilot's signal trace (joined on ``time_boot_ms``), with the same
``trace_row``/``finish``, so both runs compute ITAE the same way. The MAVLink traffic of the link, both
directions, is in ``OUT/sitl.tlog`` (read it with pymavlink's ``mavlogdump.py``).

The processes are stopped on success, on failure and on Ctrl-C; each also stops by itself when its standard
input (a pipe from this process) closes, so none outlives a killed parent.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from sim_vehicle.scenario import Scenario

from ..autopilot.presets import Preset
from ..autopilot.tables import LINK_PARAMS
from ..common.cli import StopRequest
from ..common.configfiles import load_yaml
from ..common.errors import PortInUseError, UsageError, UsvError
from ..common.netaddr import parse_url
from ..mavlink.config import DEFAULT_GCS_URL, default_config_path, load_service_config
from ..mavlink.link import check_udp_free, free_udp_port
from ..mavlink.router import Endpoint, Router
from ..mavlink.signing import load_key
from ..testing.link_faults import relay_from_spec
from . import report
from .sim import RunResult, TraceRecorder, finish, trace_row

STOP_WAIT_S = 5.0
POLL_S = 0.05  # how often the run loop looks at both processes and at a stop request
TOPOLOGIES = ("routed", "standalone")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The SITL-only options of ``usv-sitl run`` and ``usv-sitl compare``."""
    g = p.add_argument_group("MAVLink SITL (without --inprocess)")
    clock = g.add_mutually_exclusive_group()
    clock.add_argument("--lockstep", dest="clock", action="store_const", const="lockstep", default="lockstep",
                       help="the boat advances one period per answered ATTITUDE: deterministic, fast (default)")
    clock.add_argument("--realtime", dest="clock", action="store_const", const="realtime",
                       help="the boat is paced by the wall clock, as on the water")
    g.add_argument("--actuator", choices=("do_set_servo", "rc_override"), default=None,
                   help="rudder command path (default: the autopilot config's, do_set_servo)")
    g.add_argument("--port", type=_port, default=None,
                   help="UDP port on 127.0.0.1 the autopilot listens on (default: a free one)")
    g.add_argument("--sim-out", action="append", default=[], metavar="URL",
                   help="another pymavlink URL the simulated boat talks on, e.g. udpout:127.0.0.1:14550 for a "
                        "ground station")
    g.add_argument("--lockstep-wait", type=_pos("--lockstep-wait"), default=None,
                   help="lockstep: wall seconds the boat waits for a command before going on (default 0.5)")
    g.add_argument("--link-faults", default=None, metavar="SPEC",
                   help="put the seeded fault-injection relay on the vehicle link, e.g. "
                        "'loss=0.2,delay_ms=20,jitter_ms=10,seed=1' or 'outage=8-10' (docs/reliability.md)")
    g.add_argument("--autopilot-config", type=Path, default=None,
                   help="service YAML to start from (default: configs/autopilot.yaml)")
    gcs = g.add_mutually_exclusive_group()
    gcs.add_argument("--gcs", default=None, metavar="URL",
                     help="the autopilot's ground-station link (docs/ground-station.md); usv-sitl run brings up "
                          f"{DEFAULT_GCS_URL} by default, where MAVProxy and QGroundControl listen")
    gcs.add_argument("--no-gcs", action="store_true", help="no ground-station link")
    g.add_argument("--topology", choices=TOPOLOGIES, default="routed",
                   help="what a ground station sees (docs/ground-station.md): routed (default) = a real boat's, the "
                        "simulated flight controller as component 1 and the autopilot as component 191 beside it, "
                        "joined by a router as mavlink-router would; standalone = the autopilot alone, as "
                        "component 1, where no flight controller is on the link")
    g.add_argument("--gcs-key-file", default=None, metavar="FILE",
                   help="sign the ground-station link (MAVLink 2 signing): 32 raw bytes or a passphrase")
    g.add_argument("--params-file", type=Path, default=None,
                   help="the autopilot persists parameters set from a ground station here, and loads them at the "
                        "next start (default: nowhere, every run starts from the files it was given)")


def _port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--port = {text!r}: expected an integer in [1, 65535]") from None
    if not 1 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"--port = {text!r}: expected an integer in [1, 65535]")
    return v


def _pos(name: str):
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a number") from None
        if not (math.isfinite(v) and 0.001 <= v <= 60.0):
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a number in [0.001, 60]")
        return v

    return conv


def _opt(args, name: str, default=None):
    return getattr(args, name, default) if args is not None else default


# -- inputs of the two processes ------------------------------------------------------------------------
def _write_inputs(d: Path, scenario: Scenario, preset: Preset, url: str, args) -> dict[str, Path]:
    """The exact scenario, vehicle model, preset and service config, as files the processes load."""
    d.mkdir(parents=True, exist_ok=True)
    vehicle_yaml = d / "vehicle.yaml"
    vehicle_yaml.write_text(yaml.safe_dump(dict(scenario.controller_vehicle().edge), sort_keys=False))
    scen_yaml = d / f"{scenario.name}.yaml"
    scen_yaml.write_text(yaml.safe_dump({
        "description": scenario.description, "vehicle": str(vehicle_yaml), "run": dict(scenario.run.edge),
        "plant": dict(scenario.plant.edge), "disturbance": scenario.disturbance_spec,
        "motion": dict(scenario.motion.edge)}, sort_keys=False))
    preset_yaml = d / f"{preset.name}.yaml"
    preset_yaml.write_text(yaml.safe_dump({"description": preset.description, "kind": preset.kind,
                                           "params": dict(preset.params.edge)}, sort_keys=False))
    base_path = _opt(args, "autopilot_config") or default_config_path()
    # A bad file stops here, with its own name in the one line. The ground-station link and its key are the
    # command line's (_gcs_argv): the config's key file is not read here, so --gcs-key-file K or --no-gcs
    # start a config whose key (e.g. /etc/usv-autopilot/signing.key) is not on this machine.
    load_service_config(Path(base_path), gcs_url="none")
    base = load_yaml(Path(base_path)) or {}
    if not isinstance(base, dict):
        raise UsageError(f"--autopilot-config = {str(base_path)!r}: expected a YAML mapping")
    cfg = dict(base)
    cfg.update({"vehicle": url, "controller": str(preset_yaml), "gains_scenario": None,
                "vehicle_model": str(vehicle_yaml), "params_file": None, "gcs_url": None, "gcs_key_file": None,
                "gcs_sign_state_file": None})
    ap = dict(cfg.get("autopilot") or {})
    ap.update({"start_mode": "AUTO", "start_armed": True,
               "target_course_deg": float(scenario.run.edge["target_course_deg"])})
    cfg["autopilot"] = ap
    if getattr(scenario, "manoeuvre", None) is not None:  # a commissioning manoeuvre from the first ATTITUDE
        ap["start_mode"] = "MANOEUVRE"
        cfg["manoeuvre"] = dict(scenario.manoeuvre.edge)
    if _gcs_url(args) is not None:  # how the autopilot shows itself to ground stations
        gcs = dict(cfg.get("gcs") or {})
        if _topology(args) == "routed":  # beside the flight controller, whose own telemetry the router relays
            gcs.update({"present": "companion", "attitude_hz": 0.0, "position_hz": 0.0, "servo_hz": 0.0})
            cfg["link"] = {**(cfg.get("link") or {}), "follow_fc": True}
        else:
            gcs["present"] = "autopilot"
        cfg["gcs"] = gcs
    lk = LINK_PARAMS.parse(cfg.get("link"), f"{base_path}: link")
    if lk.cmd_rate_max_hz < scenario.run.control_rate_hz:  # LNK_CMD_HZ must let every period's command out
        cfg["link"] = {**(cfg.get("link") or {}), "cmd_rate_max_hz": scenario.run.control_rate_hz}
    if _opt(args, "actuator"):
        cfg["actuator"] = {**(cfg.get("actuator") or {}), "path": args.actuator}
    # The daemon asks the boat for ATTITUDE at the scenario's control rate (one ATTITUDE per control period).
    cfg["link"] = {**(cfg.get("link") or {}), "attitude_hz": float(scenario.run.control_rate_hz)}
    ap_yaml = d / "autopilot.yaml"
    ap_yaml.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return {"scenario": scen_yaml, "autopilot": ap_yaml, "servo": cfg.get("servo") or {}, "start": ap,
            "gcs_key_file": base.get("gcs_key_file"), "base": str(base_path)}


# -- processes ------------------------------------------------------------------------------------------
class _Proc:
    def __init__(self, name: str, argv: list[str], log: Path) -> None:
        self.name = name
        self.log = log
        self._logf = open(log, "wb")
        env = dict(os.environ, PYTHONUNBUFFERED="1", MAVLINK20="1")
        self.p = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=self._logf, stderr=subprocess.STDOUT,
                                  env=env, start_new_session=True)

    def poll(self):
        return self.p.poll()

    def new_lines(self) -> list[str]:
        """Complete lines written to the log since the last call (the realtime feedback relays them)."""
        try:
            with open(self.log, "rb") as f:
                f.seek(getattr(self, "_tail", 0))
                data = f.read()
        except OSError:
            return []
        end = data.rfind(b"\n") + 1
        self._tail = getattr(self, "_tail", 0) + end
        return [ln for ln in data[:end].decode(errors="replace").splitlines() if ln.strip()]

    def last_line(self) -> str:
        try:
            lines = [ln for ln in self.log.read_text(errors="replace").splitlines() if ln.strip()]
        except OSError:
            return ""
        errs = [ln for ln in lines if ": error:" in ln]
        return (errs or lines or [""])[-1].strip()

    def stop(self, wait_s: float = STOP_WAIT_S) -> None:
        """SIGTERM (each process then writes its files and exits), SIGKILL if it does not."""
        if self.p.poll() is None:
            try:
                self.p.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                self.p.wait(wait_s)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        try:
            if self.p.stdin:
                self.p.stdin.close()
        except OSError:
            pass
        self._logf.close()


def _run_processes(vehicle_argv: list[str], autopilot_argv: list[str], d: Path, duration_s: float,
                   relay_logs: bool = False, stop: StopRequest | None = None):
    """Start both, wait for the vehicle to finish or for a stop (``stop``, which ``usv-sitl`` sets on SIGINT
    and SIGTERM; a library caller's Ctrl-C is a KeyboardInterrupt), always stop both; returns whether the
    run was interrupted (the traces then hold what ran, and the result is built from them). ``relay_logs``:
    print what both processes say as it comes."""
    ap = _Proc("usv-autopilot", autopilot_argv, d / "autopilot.log")
    veh = None
    interrupted = False
    try:
        veh = _Proc("sim-vehicle", vehicle_argv, d / "vehicle.log")
        while not stop:
            if relay_logs:
                for line in ap.new_lines() + veh.new_lines():
                    print(line, file=sys.stderr, flush=True)
            rv, ra = veh.poll(), ap.poll()
            if ra is not None:
                line = ap.last_line()
                if "already in use" in line:
                    raise PortInUseError(line.split(": error: ", 1)[-1])
                raise UsvError(f"usv-autopilot stopped (exit status {ra}): {line or 'no output'} "
                               f"(log: {ap.log})")
            if rv is not None:
                if rv != 0:
                    raise UsvError(f"sim-vehicle stopped (exit status {rv}): {veh.last_line() or 'no output'} "
                                   f"(log: {veh.log})")
                break
            time.sleep(POLL_S)
        else:
            interrupted = True
    except KeyboardInterrupt:
        interrupted = True  # the results of what ran are written, marked interrupted
    finally:
        if veh is not None:
            veh.stop()
        ap.stop()
    return interrupted


def _topology(args) -> str:
    return _opt(args, "topology") or "routed"


def _gcs_url(args) -> str | None:
    """Where ground stations are: ``--gcs``, or for ``usv-sitl run`` the default where QGroundControl and
    MAVProxy listen; None for ``--no-gcs``, ``compare`` and library callers."""
    url = _opt(args, "gcs")
    if _opt(args, "no_gcs"):
        return None
    if url is None and _opt(args, "command") == "run":
        return DEFAULT_GCS_URL
    return url


def _gcs_argv(args, base: Path, files: dict | None = None, via: str | None = None) -> list[str]:
    """The autopilot's ground-station options: on by default for ``usv-sitl run`` only (``compare`` and library
    callers get none unless they ask), validated here so a bad one is one line before anything starts. The
    signing key is ``--gcs-key-file``'s, else the autopilot config's ``gcs_key_file`` (read only when there is
    a link); the signing state stays in the run's folder unless ``--params-file`` says where state lives.
    ``via``: the URL the autopilot's link really goes to (the router's, in the routed topology)."""
    url = _gcs_url(args)
    out = []
    if url is None:
        out.append("--no-gcs")
    else:
        if parse_url(url, "--gcs")[0] not in ("udpin", "udpout"):
            raise UsageError(f"--gcs = {url!r}: expected udpout:HOST:PORT (send to a ground station, default "
                             f"{DEFAULT_GCS_URL}) or udpin:HOST:PORT (listen for ground stations)")
        out += ["--gcs", via or url, "--gcs-tlog", str(base / "gcs.tlog")]
    key = _opt(args, "gcs_key_file")
    if key:
        load_key(key, "--gcs-key-file")
    elif url is not None and files and files.get("gcs_key_file"):
        key = files["gcs_key_file"]
        try:
            load_key(key, f"{files['base']}: gcs_key_file")
        except UsageError as exc:
            raise UsageError(f"{exc} (pass --gcs-key-file FILE, or --no-gcs)") from None
    if key and url is not None:
        out += ["--gcs-key-file", str(Path(key).resolve())]
    pfile = _opt(args, "params_file")
    if pfile:
        out += ["--params-file", str(Path(pfile).resolve())]
    elif key and url is not None:
        out += ["--gcs-sign-state-file", str(base / "sitl" / "signing-state.json")]
    return out


def _say_where(scenario: Scenario, preset: Preset, gcs_url: str | None, topology: str, out: Path | None) -> None:
    """A realtime run's first lines: what runs, how to stop it, where a ground station connects."""
    dur = f"for {scenario.run.duration_s:g} s" if scenario.run.duration_s > 0 else "until Ctrl-C"
    where = f"; Ctrl-C stops it and writes what ran to {out}" if out is not None else "; Ctrl-C stops it"
    print(f"usv-sitl: {scenario.name} / {preset.name} in real time {dur}{where}", file=sys.stderr, flush=True)
    if gcs_url is None:
        print("usv-sitl: no ground-station link (--no-gcs)", file=sys.stderr, flush=True)
        return
    kind, host, port = parse_url(gcs_url, "--gcs")
    if kind == "udpout":
        qgc = "QGroundControl (it listens there), " if port == 14550 else ""
        how = (f"sends to {host}:{port}: {qgc}mavproxy.py --master=udpin:{host}:{port}, MAVSDK "
               f"udpin://0.0.0.0:{port}")
    else:
        how = f"listens on {host}:{port}: mavproxy.py --master=udpout:{host}:{port}, MAVSDK udpout://{host}:{port}"
    who = ("system 1: the flight controller (component 1) and the autopilot (component 191, our parameters)"
           if topology == "routed" else "system 1: the autopilot alone, as component 1")
    print(f"usv-sitl: ground stations: the link {how}; they see {who}", file=sys.stderr, flush=True)


# -- the result -----------------------------------------------------------------------------------------
def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        header = f.readline().strip().split(",")
    if not header or header == [""]:
        return [], np.empty((0, 0))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, data


def build_result(scenario: Scenario, preset_name: str, vehicle_trace: Path, autopilot_trace: Path) -> RunResult:
    """RunResult from the vehicle's truth rows and the autopilot's signals, joined on time_boot_ms."""
    if not vehicle_trace.exists():
        raise UsvError(f"the boat never ran a control period ({vehicle_trace} was not written): nothing to report")
    vh, v = _read_csv(vehicle_trace)
    if v.shape[0] < 2:
        raise UsvError(f"the run produced {v.shape[0]} control periods; nothing to report ({vehicle_trace})")
    col = {k: i for i, k in enumerate(vh)}
    signals_by_ms: dict[int, dict[str, float]] = {}
    targets_by_ms: dict[int, float] = {}  # the target each command steered to (a ground station may change it)
    if autopilot_trace.exists() and autopilot_trace.stat().st_size > 0:
        ah, a = _read_csv(autopilot_trace)
        cols = [(k, j) for j, k in enumerate(ah) if k not in ("t_ms", "rudder_rad", "target_rad")]
        ti = ah.index("target_rad") if "target_rad" in ah else None
        for row in a:
            signals_by_ms[int(row[0])] = {k: float(row[j]) for k, j in cols}
            if ti is not None and math.isfinite(row[ti]):
                targets_by_ms[int(row[0])] = float(row[ti])
    target = scenario.run.target_course_rad
    rec = TraceRecorder()
    last_sig: dict[str, float] = {}
    nan_sig = {k: float("nan") for k in (next(iter(signals_by_ms.values())) if signals_by_ms else {})}
    last_i = v.shape[0] - 1
    for i, r in enumerate(v):
        t_ms = int(r[col["t_ms"]])
        info = {"t_s": r[col["t_s"]], "course_rad": r[col["course_rad"]], "yaw_rate_rad_s": r[col["yaw_rate_rad_s"]],
                "rudder_rad": r[col["rudder_rad"]], "d_rad_s2": r[col["d_rad_s2"]],
                "lumped_d_rad_s2": r[col["lumped_d_rad_s2"]]}
        target = targets_by_ms.get(t_ms, target)
        sig = signals_by_ms.get(t_ms)
        if sig is not None:
            last_sig = sig
        elif i == last_i:
            sig = last_sig  # the final row: the in-process run repeats the last command's signals
        rec.add(trace_row(info, target, float(r[col["rudder_cmd_rad"]]), sig if sig is not None else nan_sig))
    return finish(scenario, preset_name, rec)


def _load_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def run_sitl(scenario: Scenario, preset: Preset, out_dir: Path | None, args=None,
             autopilot_extra: tuple[str, ...] = ()) -> RunResult:
    """Run ``scenario`` with ``preset`` over MAVLink/UDP between two processes; write the report into
    ``out_dir`` (None: nothing written, e.g. for ``compare``). ``autopilot_extra``: more usv-autopilot
    arguments (a mission: ``--mission FILE``)."""
    clock = _opt(args, "clock", "lockstep") or "lockstep"
    duration = scenario.run.duration_s
    host = "127.0.0.1"
    port = _opt(args, "port")
    if port is not None:
        check_udp_free(host, port, f"--port {port}")
    else:
        port = free_udp_port(host)
    tmp = None
    if out_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="usv-sitl-")
        base = Path(tmp.name)
    else:
        base = Path(out_dir)
    try:
        d = base / "sitl"
        url_in = f"udpin:{host}:{port}"
        files = _write_inputs(d, scenario, preset, url_in, args)
        tlog = base / "sitl.tlog"
        py = sys.executable
        relay = None
        vehicle_port = port
        spec = _opt(args, "link_faults")
        if spec:
            relay = relay_from_spec((host, 0), (host, port), spec, name="vehicle-link-faults")
            vehicle_port = relay.address[1]
        vehicle_argv = [py, "-m", "usv_mav.cli.vehicle", "--scenario", str(files["scenario"]),
                        "--out", f"udpout:{host}:{vehicle_port}", f"--{clock}", "--duration", repr(duration),
                        "--trace", str(d / "vehicle-trace.csv"), "--stats", str(d / "vehicle-stats.json"),
                        "--exit-on-stdin-eof", "--set", "peer_timeout_s=60"]
        for u in _opt(args, "sim_out", []) or []:
            vehicle_argv += ["--out", u]
        if _opt(args, "lockstep_wait") is not None:
            vehicle_argv += ["--set", f"lockstep_wait_s={args.lockstep_wait!r}"]
        for k, val in (files["servo"] or {}).items():  # the boat's servo configured as the autopilot's
            vehicle_argv += ["--set", f"servo.{k}={json.dumps(val)}"]
        gcs_url, router, via = _gcs_url(args), None, None
        gcs_opts = _gcs_argv(args, base, files)  # validates the ground-station options before anything opens
        if gcs_url is not None and _topology(args) == "routed":
            # The flight controller's telemetry port and the autopilot's ground-station link meet the ground
            # stations in the router; the flight controller starts in the autopilot's state, which follows it.
            router = Router([Endpoint("fc", f"udpin:{host}:0"),
                             Endpoint("companion", f"udpin:{host}:0", frozenset({1})),
                             Endpoint("gcs", gcs_url)])
            via = f"udpout:{host}:{router['companion'].address[1]}"
            start = files["start"]
            vehicle_argv += ["--out", f"udpout:{host}:{router['fc'].address[1]}", "--set",
                             f"start_mode={start['start_mode']}", "--set",
                             f"start_armed={'true' if start['start_armed'] else 'false'}"]
            gcs_opts = _gcs_argv(args, base, files, via)
        autopilot_argv = [py, "-m", "usv_mav.cli.autopilot", "--config", str(files["autopilot"]), "--tlog", str(tlog),
                          "--trace", str(d / "autopilot-trace.csv"), "--stats", str(d / "autopilot-stats.json"),
                          "--exit-on-stdin-eof"] + gcs_opts + list(autopilot_extra)
        realtime = clock == "realtime"
        if realtime:
            vehicle_argv += ["--progress", "10"]
        for stale in ("vehicle-trace.csv", "autopilot-trace.csv", "vehicle-stats.json", "autopilot-stats.json"):
            (d / stale).unlink(missing_ok=True)
        t0 = time.monotonic()
        if relay is not None:
            relay.start()
        if router is not None:
            router.start()
        if realtime:
            _say_where(scenario, preset, gcs_url, _topology(args), base if out_dir is not None else None)
        try:
            interrupted = _run_processes(vehicle_argv, autopilot_argv, d, duration, relay_logs=realtime,
                                         stop=_opt(args, "stop_request"))
        finally:
            fault_stats = relay.stop() if relay is not None else None
            router_stats = router.stop() if router is not None else None
        wall = time.monotonic() - t0
        result = build_result(scenario, preset.name, d / "vehicle-trace.csv", d / "autopilot-trace.csv")
        vs, ast = _load_json(d / "vehicle-stats.json"), _load_json(d / "autopilot-stats.json")
        extra = {"mode": f"sitl-{clock}", "actuator": ast.get("actuator"), "udp_port": port,
                 "interrupted": interrupted, "wall_s": wall,
                 "realtime_factor": vs.get("realtime_factor"), "lockstep_timeouts": vs.get("lockstep_timeouts"),
                 "failsafes": vs.get("failsafes"), "attitudes_sent": vs.get("sent", {}).get("ATTITUDE"),
                 "commands_sent": ast.get("commands"), "latency_us": ast.get("latency_us"),
                 "controller_resets": ast.get("resets")}
        if relay is not None:
            extra["link_faults"] = {"spec": relay.spec.to_spec(), "stats": fault_stats}
        if gcs_url is not None:
            extra["topology"] = _topology(args)
        if router is not None:
            extra["router"] = router_stats
        result.sitl = {"vehicle": vs, "autopilot": ast, **extra}  # type: ignore[attr-defined]
        if out_dir is not None:
            report.write_run(result, base, extra, plots=not _opt(args, "no_plots", False))
        return result
    finally:
        if tmp is not None:
            tmp.cleanup()
