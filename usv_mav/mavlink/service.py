"""``usv-autopilot``: the course-keeping autopilot as a MAVLink service, a thin pymavlink adapter around the
pure autopilot core (:mod:`usv_mav.autopilot.core`) and the control laws.

    usv-autopilot --vehicle udpin:127.0.0.1:14551 --config configs/autopilot.yaml

For every ATTITUDE from the flight controller (or the simulator) the core runs one controller update, with the
time taken from ``ATTITUDE.time_boot_ms`` and never from the wall clock, and the service answers at once with
the rudder command on the configured actuator path (:mod:`usv_mav.mavlink.actuators`). The wall clock is only
used for the service's own HEARTBEAT, the failsafe timeouts, the link-lost report and the latency measurement.

The main loop polls the vehicle link first, with a bound on the messages handled per poll, then the
ground-station endpoint (:mod:`usv_mav.mavlink.gcs`), then periodic work.
"""

from __future__ import annotations

import select
import sys
import time
from array import array
from pathlib import Path

from ..autopilot.core import WARNING_OR_WORSE, Autopilot
from ..autopilot.modes import BY_NAME
from ..autopilot.vetting import VET_REJECTS
from ..common.errors import ConfigError
from ..common.scheduling import ThreadSchedStat
from ..common.units import rad_to_deg
from ..autopilot import jit
from ..guidance.geo import e7_to_rad
from .actuators import ACTUATORS
from .config import ServiceConfig
from .gcs.station import GroundStation
from .link import CommandPacer, Link, Tlog, Warner, install_stop_handlers, read_control_fds
from .link import mavlink as M
from .vehicle_watch import VehicleWatch

PROG = "usv-autopilot"
PROJECT_PACKAGES = ("usv_mav", "sim_vehicle")
LATENCY_SAMPLES_MAX = 1_000_000


def loaded_modules() -> dict[str, list[str]]:
    """What this process has imported: the top-level packages, and the project's own modules (the daemon's
    footprint: it never loads the simulator, the experiments or a plotting library)."""
    names = list(sys.modules)
    return {"packages": sorted({n.split(".")[0] for n in names if not n.startswith("_")}),
            "project": sorted(n for n in names if n.split(".")[0] in PROJECT_PACKAGES)}


def latency_summary_us(samples_ns) -> dict:
    """samples, p50, p99 and max of latencies given in ns, in us (NaN without samples)."""
    lat = sorted(samples_ns)
    nan = float("nan")

    def pct(q: float) -> float:
        return lat[min(len(lat) - 1, int(round(q / 100.0 * (len(lat) - 1))))] / 1000.0 if lat else nan

    return {"samples": len(lat), "p50": pct(50), "p99": pct(99), "max": lat[-1] / 1000.0 if lat else nan}


def _fc_identity(lk) -> tuple[int, int]:
    """(sysid, compid) of the flight controller, whose valid frames alone make a UDP address a peer."""
    return (lk.target_sysid, lk.target_compid)


def _autopilot(cfg: ServiceConfig) -> Autopilot:
    """The autopilot core, its controllers on compiled kernels with compiled_kernels on, or auto and numba
    installed (compiled or loaded from numba's cache now, before any link opens: seconds once per machine)."""
    mode = cfg.compiled_kernels
    if mode == "auto" and not jit.available():
        print(f"{PROG}: compiled_kernels = auto: numba is not installed; the control laws run as plain Python "
              f"(pip install 'usv-autopilot[fast]')", file=sys.stderr, flush=True)
        mode = "off"
    if mode != "off":
        t0 = time.monotonic()
        try:
            ap = Autopilot(cfg.store, cfg.preset, cfg.fallback, compiled_kernels=True)
        except Exception as exc:  # numba's compiler or its cache directory
            why = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            if mode == "on":
                raise ConfigError(f"compiled_kernels = on: compiling the control kernels failed ({why}); cache "
                                  f"{jit.cache_root()} ($USV_JIT_CACHE)") from None
            print(f"{PROG}: warning: compiled_kernels = auto: compiling the control kernels failed ({why}); the "
                  f"control laws run as plain Python", file=sys.stderr, flush=True)
        else:
            print(f"{PROG}: control kernels compiled (numba, cache {jit.cache_root()}) in "
                  f"{time.monotonic() - t0:.1f} s", file=sys.stderr, flush=True)
            return ap
    return Autopilot(cfg.store, cfg.preset, cfg.fallback)


class Service:
    """The event loop: the vehicle link first, then other endpoints, then periodic work."""

    def __init__(self, cfg: ServiceConfig, tlog_path: Path | None = None, trace_path: Path | None = None,
                 watch_fds: tuple[int, ...] = (), gcs_tlog_path: Path | None = None) -> None:
        self.M = M
        self._read_control_fds = read_control_fds
        self.cfg = cfg
        self.store = cfg.store
        self.autopilot = _autopilot(cfg)
        self.autopilot.event_listeners.append(self._print_event)
        self.autopilot.nav.set_plan(cfg.plan)
        self.speed_commands = 0
        self.wrong_source = 0
        self._next_neutral = 0.0
        self.warn = Warner(PROG)
        lk = self.store.paramset("link")
        self.vehicle = Link(cfg.vehicle_url, lk.sysid, lk.compid, "--vehicle", accept=_fc_identity(lk),
                            max_peers=lk.max_peers, peer_timeout_s=lk.vehicle_timeout_s)
        self.store.subscribe(self._on_param)
        self.tlog = Tlog(tlog_path) if tlog_path else None  # after the link opened
        self.vehicle.tlog = self.tlog
        self.endpoints: list = []  # ground stations etc.: objects with .fd and .service_poll(service, budget)
        self.vehicle_msgs: dict = {}  # the last message of each type from the vehicle (relayed to ground stations)
        self.watch = VehicleWatch(self, PROG)  # waiting/found lines, stream requests, the arriving rate
        self._endpoint_due = 0.0
        self.gcs = None
        if cfg.gcs_url:
            self.gcs = GroundStation(self, cfg.gcs_url, cfg.gcs_key, cfg.gcs_sign_state, gcs_tlog_path)
            self.endpoints.append(self.gcs)
        self.watch_fds = tuple(watch_fds)
        self._wake_r: int | None = None
        self.stop_requested = False
        self.vehicle_seen = False
        self.link_lost_reported = False
        self.commanding = False
        self.attitudes = 0
        self.commands = 0
        self.pacer = CommandPacer()  # LNK_CMD_HZ, on the vehicle's time
        self.releases = 0
        self.neutral_sends = 0
        self._event_lines: dict[str, float] = {}
        self.acks = {"accepted": 0, "denied": 0, "other": 0}
        self.latency_ns = array("q")  # from select() returning to the command written
        self.arrival_latency_ns = array("q")  # from the ATTITUDE's arrival in the socket to the command written
        self.cpu_latency_ns = array("q")  # the CPU time of this process within latency_ns: its own work
        self._cpu0_ns = 0
        # Where the rest of latency_ns went (Linux): waiting for a core, and stretches on the core not running
        self._schedstat = ThreadSchedStat()
        self._ss0: tuple[int, int, int] | None = None
        self.runqueue_wait_ns = array("q")  # within latency_ns, runnable but waiting for a core
        self.switched = 0  # commands during which the loop was taken off its core at least once
        self.unaccounted_ns = array("q")  # wall - CPU - wait of the commands never taken off their core
        self.guest_latency_ns = array("q")  # latency_ns less that unaccounted time: what this machine's OS made it
        self._next_hb = 0.0
        self._trace = None
        self._trace_keys: list[str] | None = None
        if trace_path is not None:  # after the link opened: a taken port leaves no empty trace behind
            Path(trace_path).parent.mkdir(parents=True, exist_ok=True)
            self._trace = open(trace_path, "w", buffering=1 << 16)

    def _on_param(self, table: str, ps) -> None:
        if table == "link" and self.vehicle.udp is not None:  # who the vehicle link talks to, at once
            self.vehicle.udp.set_accept(_fc_identity(ps), ps.max_peers, ps.vehicle_timeout_s)

    @property
    def dropped(self) -> dict[str, int]:
        """ATTITUDEs the core rejected, per reason, and messages from another system or component."""
        ap = self.autopilot
        return {**ap.rejected, "wrong_source": ap.rejected["wrong_source"] + self.wrong_source}

    @property
    def actuator(self):
        path = self.store.paramset("actuator").path
        act = getattr(self, "_act", None)
        if act is None or act.name != path:
            act = self._act = ACTUATORS[path](self.vehicle, self.store)
        return act

    def install_signal_handlers(self) -> None:
        """SIGTERM, SIGINT, SIGHUP and SIGQUIT stop the loop at the next message or period (a wake-up pipe
        interrupts select); the shutdown then releases the rudder and writes stats, tlog and signing state."""
        self._wake_r = install_stop_handlers(self)

    # -- vehicle messages -----------------------------------------------------------------------------
    def _heartbeat(self) -> None:
        M = self.M
        ap = self.autopilot
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (M.MAV_MODE_FLAG_SAFETY_ARMED if ap.armed else 0)
        self.vehicle.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID,
                                                      base, BY_NAME[ap.mode].number, M.MAV_STATE_ACTIVE, 3))

    def _on_vehicle(self, msg, t0_ns: int) -> None:
        t = msg.get_type()
        lk = self.store.paramset("link")
        if (lk.target_sysid and msg.get_srcSystem() != lk.target_sysid) or (
                lk.target_compid and msg.get_srcComponent() != lk.target_compid):
            self.wrong_source += 1  # another system or component on the same link
            return
        self.vehicle_msgs[t] = msg
        self.watch.on_message(msg, time.monotonic())
        if not self.vehicle_seen:
            self.vehicle_seen = True
            self._heartbeat()  # let the vehicle know at once that someone is listening
        if t == "ATTITUDE":
            self.attitudes += 1
            yaw, rate, t_ms = msg.yaw, msg.yawspeed, msg.time_boot_ms
            reason, rudder = self.autopilot.attitude(time.monotonic(), t_ms * 1e-3, yaw, rate,
                                                     (msg.get_srcSystem(), msg.get_srcComponent()))
            if reason is not None:
                fs, lk = self.store.paramset("failsafe"), self.store.paramset("link")
                if reason in VET_REJECTS:  # plausible values, implausible for this hull or out of order
                    self.warn(reason, f"ATTITUDE yaw = {yaw!r}, yawspeed = {rate!r} at time_boot_ms = {t_ms}: "
                                      f"dropped ({reason}): {self.autopilot.last_reject_why}")
                    return
                self.warn("attitude", f"ATTITUDE yaw = {yaw!r}, yawspeed = {rate!r} from {msg.get_srcSystem()}/"
                                      f"{msg.get_srcComponent()} at time_boot_ms = {t_ms}: dropped ({reason}); "
                                      f"expected finite, abs(yaw) <= pi, abs(yawspeed) <= "
                                      f"{rad_to_deg(fs.rate_max_rad_s):g} deg/s, from "
                                      f"{lk.target_sysid}/{lk.target_compid}")
                return
            self._forward_speeds()  # a speed the step asked for reaches the vehicle before the rudder answer
            if rudder is None:
                if self.commanding:
                    self.actuator.release()
                    self.releases += 1
                    self.commanding = False
                return
            if not self.pacer.allow(self.autopilot.last_attitude[0], lk.cmd_rate_max_hz):
                return  # LNK_CMD_HZ: the next ATTITUDE's command goes out instead
            self.actuator.send(rudder)
            self.commanding = True
            self.commands += 1
            if len(self.latency_ns) < LATENCY_SAMPLES_MAX:
                wall = time.perf_counter_ns() - t0_ns
                self.latency_ns.append(wall)
                self.cpu_latency_ns.append(time.thread_time_ns() - self._cpu0_ns)
                self._account_schedule(wall)
                arrived = getattr(msg, "_arrival_ns", None)  # the kernel's arrival time of the datagram
                if arrived is not None:
                    self.arrival_latency_ns.append(max(0, time.time_ns() - arrived))
            if self._trace is not None:
                self._trace_row(t_ms, rudder)
        elif t == "GLOBAL_POSITION_INT":  # the navigator's position (missions, RTL, GUIDED)
            self.autopilot.position(msg.time_boot_ms * 1e-3, e7_to_rad(msg.lat), e7_to_rad(msg.lon), msg.vx / 100.0,
                                    msg.vy / 100.0)
        elif t == "COMMAND_ACK":
            if msg.command != self.M.MAV_CMD_DO_SET_SERVO:
                return
            if msg.result == self.M.MAV_RESULT_ACCEPTED:
                self.acks["accepted"] += 1
            elif msg.result == self.M.MAV_RESULT_DENIED:
                self.acks["denied"] += 1
                self.warn("denied", "the vehicle DENIED DO_SET_SERVO: check the servo channel and PWM range "
                                    "(servo.channel, servo.pwm_min_us, servo.pwm_max_us)")
            else:
                self.acks["other"] += 1
                self.warn("ack", f"the vehicle answered DO_SET_SERVO with result {msg.result}")

    def _account_schedule(self, wall_ns: int) -> None:
        """Split a command's wall-clock latency into the CPU time, the wait for a core and, when the loop was never
        taken off its core, what neither explains (docs/reliability.md)."""
        ss1, ss0 = self._schedstat.read(), self._ss0
        if ss1 is None or ss0 is None:
            return
        cpu, wait, slices = ss1[0] - ss0[0], ss1[1] - ss0[1], ss1[2] - ss0[2]
        self.runqueue_wait_ns.append(wait)
        lost = 0
        if slices:
            self.switched += 1
        else:
            lost = max(0, wall_ns - cpu - wait)
            self.unaccounted_ns.append(lost)
        self.guest_latency_ns.append(wall_ns - lost)

    def _trace_row(self, t_ms: int, rudder: float) -> None:
        sig = self.autopilot.last_signals
        if self._trace_keys is None:
            self._trace_keys = list(sig)
            self._trace.write(",".join(["t_ms", "rudder_rad", "target_rad"] + self._trace_keys) + "\n")
        nan = float("nan")
        target = self.autopilot.last_target_rad
        self._trace.write(f"{t_ms},{rudder!r},{nan if target is None else target!r}"
                          + "".join("," + repr(float(sig.get(k, nan))) for k in self._trace_keys) + "\n")

    # -- the loop -------------------------------------------------------------------------------------
    def poll_once(self, timeout_s: float) -> None:
        fds = [self.vehicle.fd] + [e.fd for e in self.endpoints] + list(self.watch_fds)
        if self._wake_r is not None:
            fds.append(self._wake_r)
        try:
            ready, _, _ = select.select(fds, [], [], max(0.0, timeout_s))
        except InterruptedError:
            ready = []
        t0 = time.perf_counter_ns()
        self._ss0 = self._schedstat.read()
        self._cpu0_ns = time.thread_time_ns()  # the loop's own work from here, whatever else the machine runs
        budget = self.store.paramset("link").max_msgs_per_poll
        if self.vehicle.fd in ready:
            for msg in self.vehicle.poll(budget):
                self._on_vehicle(msg, t0)
        for e in self.endpoints:
            if e.fd in ready:
                e.service_poll(self, budget)
        if self._read_control_fds(ready, self.watch_fds, self._wake_r):
            self.stop_requested = True
        self._periodic()

    def _print_event(self, severity: str, text: str) -> None:
        """Events on stderr (the journal on a boat): the same text at most once a second, so a ground station
        hammering mode or arm commands cannot flood the log; every event still goes out as STATUSTEXT."""
        now = time.monotonic()
        if now - self._event_lines.get(text, -1e9) < 1.0:
            return
        if len(self._event_lines) > 256:
            self._event_lines.clear()
        self._event_lines[text] = now
        print(f"{PROG}: {'warning: ' if severity in WARNING_OR_WORSE else ''}{text}", file=sys.stderr, flush=True)

    def _attitude_failsafe(self, now: float) -> None:
        """Rudder to neutral while the attitude is stale (repeated at FS_NEUTRAL_HZ)."""
        fs = self.store.paramset("failsafe")
        if self.autopilot.check_stale(now):
            self._next_neutral = now
        if self.autopilot.att_watch.stale and self.commanding and now >= self._next_neutral:
            self._next_neutral = now + 1.0 / fs.neutral_hz
            self.actuator.send(0.0)
            self.neutral_sends += 1
            self.autopilot.last_command_rad = 0.0

    def _next_wakeup(self) -> float:
        """Seconds until the loop must run even if no message arrives."""
        now = time.monotonic()
        fs = self.store.paramset("failsafe")
        t = self._next_hb
        dl = self.autopilot.att_watch.deadline(fs.att_timeout_s)
        if dl is not None:
            t = min(t, dl + 1e-3)
        if self.autopilot.att_watch.stale and self.commanding:
            t = min(t, self._next_neutral)
        t = min(t, self._endpoint_due)
        return max(0.0, min(0.5, t - now))

    def _gcs_failsafe(self, now: float) -> None:
        """Ground station silent for FS_GCS_TMO (after one was heard): FS_GCS_ACT (continue, or HOLD)."""
        heard = getattr(self.gcs, "last_heard_mono", None) if self.gcs is not None else None
        self.autopilot.check_gcs(now, heard)

    def _forward_speeds(self) -> None:
        """Speeds the navigator asks for (DO_CHANGE_SPEED items and commands) go to the vehicle as
        MAV_CMD_DO_CHANGE_SPEED (param1 1 = ground speed, ArduPilot Rover's reading; -1 throttle: no change)."""
        reqs = self.autopilot.nav.speed_requests
        lk = self.store.paramset("link")
        while reqs:
            v = reqs.popleft()
            self.vehicle.send(self.M.MAVLink_command_long_message(lk.target_sysid, lk.target_compid,
                                                                  self.M.MAV_CMD_DO_CHANGE_SPEED, 0, 1.0, float(v),
                                                                  -1.0, 0.0, 0.0, 0.0, 0.0))
            self.speed_commands += 1

    def _periodic(self) -> None:
        now = time.monotonic()
        self._forward_speeds()
        self._attitude_failsafe(now)
        self._gcs_failsafe(now)
        if self.vehicle.udp is not None:  # a vanished flight controller's kernel filter must not outlive it
            self.vehicle.udp.expire(now)
        lk = self.store.paramset("link")
        if now >= self._next_hb:
            self._next_hb = now + 1.0 / lk.heartbeat_hz
            if self.vehicle_seen or self.vehicle.kind not in ("udpin", "tcpin"):
                self._heartbeat()
        last = self.vehicle.last_rx_mono
        if last is not None:
            lost = now - last > lk.vehicle_timeout_s
            if lost and not self.link_lost_reported:
                print(f"{PROG}: warning: no message from the vehicle for {lk.vehicle_timeout_s:g} s "
                      f"(link lost?)", file=sys.stderr, flush=True)
            self.link_lost_reported = lost
        due = min(now + 0.5, self.watch.periodic(now))
        for e in self.endpoints:  # ground stations: heartbeat, telemetry, paced parameter lists
            tick = getattr(e, "service_periodic", None)
            if tick is not None:
                due = min(due, tick(self, now))
        self._endpoint_due = due

    def run(self) -> None:
        self._cpu0 = time.process_time()
        while not self.stop_requested:
            self.poll_once(self._next_wakeup())

    def shutdown(self) -> None:
        self._schedstat.close()
        try:  # what already arrived is still logged and counted
            for msg in self.vehicle.poll(self.store.paramset("link").max_msgs_per_poll):
                if msg.get_type() == "COMMAND_ACK":
                    self._on_vehicle(msg, 0)
        except OSError:
            pass
        if self.commanding and self.store.paramset("actuator").release_on_exit:
            try:
                self.actuator.release()
                self.releases += 1
            except OSError:
                pass
        if self._trace is not None:
            self._trace.close()
            self._trace = None
        if self.tlog is not None:
            self.tlog.close()
        self.vehicle.close()
        for e in self.endpoints:
            try:
                e.close()
            except OSError:
                pass

    def mission_stats(self) -> dict:
        nav = self.autopilot.nav
        return {"items": len(nav.plan), "current": nav.current_seq, "state": nav.state,
                "reached": [[seq, t] for seq, t in nav.reached_log], "fixes": nav.fixes,
                "home_deg": [rad_to_deg(v) for v in nav.home] if nav.home else None,
                "position_failsafes": nav.pos_failsafes, "speed_commands": self.speed_commands,
                "mission_file": str(self.cfg.mission_file) if self.cfg.mission_file else None}

    def stats(self) -> dict:
        ap = self.autopilot
        return {"actuator": self.actuator.name, "controller": self.cfg.preset.name, "attitudes": self.attitudes,
                "commands": self.commands, "commands_held": self.pacer.held, "releases": self.releases,
                "acks": dict(self.acks),
                "resets": ap.resets, "faults": ap.faults, "controller_restarts": ap.controller.resets,
                "dropped": self.dropped, "stale_episodes": ap.att_watch.episodes,
                "neutral_sends": self.neutral_sends, "fallback_active": ap.fallback_active,
                "gcs_failsafes": ap.gcs_failsafes,
                "chatter": {"episodes": ap.chatter.episodes, "max_travel_deg": rad_to_deg(ap.chatter.max_travel_rad),
                            "max_rate_deg_s": rad_to_deg(ap.chatter.max_rate_rad_s),
                            "window_s": self.store.paramset("chatter").window_s},
                "vetting": {"wraps": ap.vetting.wraps, "rebases": ap.vetting.rebases},
                "mode": ap.mode, "armed": ap.armed,
                "cpu_s": time.process_time() - getattr(self, "_cpu0", 0.0),
                "latency_us": latency_summary_us(self.latency_ns),
                "arrival_latency_us": latency_summary_us(self.arrival_latency_ns),
                "cpu_latency_us": latency_summary_us(self.cpu_latency_ns),
                "latency_schedule": {"available": self._schedstat.available,
                                     "runqueue_wait_us": latency_summary_us(self.runqueue_wait_ns),
                                     "switched_commands": self.switched,
                                     "unaccounted_unswitched_us": latency_summary_us(self.unaccounted_ns),
                                     "unaccounted_over_1ms": sum(1 for v in self.unaccounted_ns if v > 1_000_000),
                                     "latency_less_unaccounted_us": latency_summary_us(self.guest_latency_ns)},
                "sent": dict(self.vehicle.sent), "received": dict(self.vehicle.received),
                "bad_packets": self.vehicle.bad, "unknown_packets": self.vehicle.unknown,
                "rejected_datagrams": self.vehicle.rejected, "warnings": dict(self.warn.counts),
                "vehicle_link": self.vehicle.udp.stats() if self.vehicle.udp is not None else None,
                "controller_kind": ap.ctrl_kind, "compiled_kernel": ap.controller.advance_kernel is not None,
                "target_course_deg": rad_to_deg(ap.target_course_rad),
                "gcs": self.gcs.stats() if self.gcs is not None else None, "vehicle_watch": self.watch.stats(),
                "mission": self.mission_stats(),
                "loaded": loaded_modules()}
