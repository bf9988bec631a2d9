"""``usv-autopilot``: the course-keeping autopilot as a MAVLink service, a thin pymavlink adapter around the
pure control core.

    usv-autopilot --vehicle udpin:127.0.0.1:14551 --config configs/autopilot.yaml

For every ATTITUDE from the flight controller (or the simulator) it runs one controller update, with the
time taken from ``ATTITUDE.time_boot_ms`` and never from the wall clock, and answers at once with the rudder
command on the configured actuator path: COMMAND_LONG MAV_CMD_DO_SET_SERVO (PWM carried as a float, so the
command is not quantised to whole microseconds) or RC_CHANNELS_OVERRIDE (whole microseconds, as the message
defines them). When the vehicle's time goes backwards (a reboot) the controller is reset. The wall clock is
only used for the service's own HEARTBEAT, the link-lost report and the latency measurement.

The state a ground station will later read and change lives in :class:`Autopilot` (mode, armed, target
course, the live :class:`~usv_mav.param_store.ParamStore`, the last attitude, command and signals). The main
loop polls the vehicle link first, with a bound on the messages handled per poll, then any other endpoint
(none yet: the ground-station link comes with the next issue). For now the service starts armed in AUTO,
tracking the configured target course, so the SITL needs no ground station.
"""

from __future__ import annotations

import argparse
import math
import select
import sys
import time
from array import array
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import config as cfgmod
from .errors import ConfigError, UsageError, UsvError
from .failsafe import DROP_REASONS, StaleWatch, attitude_drop_reason
from .param_store import ParamStore, tables_of
from .params import ParamSet
from .service_params import SERVICE_TABLES, ServoMap, parse_set
from .units import rad_to_deg, wrap_2pi

PROG = "usv-autopilot"
CONFIG_KEYS = ("description", "vehicle", "controller", "gains_scenario", "vehicle_model", "params_file",
               "fallback_controller", "link", "actuator", "servo", "autopilot", "failsafe",
               "gcs_url", "gcs_key_file", "gcs_sign_state_file", "gcs")
MODES = ("MANUAL", "HOLD", "AUTO")
MODE_NUMBERS = {"MANUAL": 0, "HOLD": 4, "AUTO": 10}  # custom_mode: ArduPilot Rover's numbers, which GCSs name
DEFAULT_GCS_URL = "udpout:127.0.0.1:14550"  # where QGroundControl and MAVProxy listen
SEV_CRITICAL, SEV_WARNING, SEV_NOTICE, SEV_INFO = 2, 4, 5, 6  # MAV_SEVERITY
LATENCY_SAMPLES_MAX = 1_000_000


# -- configuration ------------------------------------------------------------------------------------
@dataclass
class ServiceConfig:
    vehicle_url: str
    preset: Any  # usv_mav.config.Preset
    store: ParamStore
    source: str
    fallback: Any = None  # usv_mav.config.Preset of the controller that takes over from an insane one
    gcs_url: str | None = None  # the ground-station link (None: none)
    gcs_key: bytes | None = None  # MAVLink 2 signing key of the GCS link (None: signing off)
    gcs_sign_state: Path | None = None  # where the signing timestamp persists


def default_config_path() -> Path:
    return cfgmod.configs_dir() / "autopilot.yaml"


def _str_or_none(data: dict, key: str, src: str, default: str | None) -> str | None:
    v = data.get(key, default)
    if v is not None and not isinstance(v, str):
        raise ConfigError(f"{src}: {key} = {v!r}: expected a string")
    return v


def load_service_config(path: Path | None, *, vehicle: str | None = None, controller: str | None = None,
                        gains_scenario: str | None = None, vehicle_model: str | None = None,
                        params_file: str | None = None, sets: list[str] = (), gcs_url: str | None = None,
                        gcs_key_file: str | None = None, gcs_sign_state_file: str | None = None) -> ServiceConfig:
    """Defaults, then the YAML file, then the persisted parameter file, then the command line."""
    from sim_vehicle.model import VEHICLE_PARAMS

    path = Path(path) if path is not None else default_config_path()
    src = str(path)
    data = cfgmod.load_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{src}: expected a mapping at the top level")
    for key in data:
        if key not in CONFIG_KEYS:
            raise ConfigError(f"{src}: unknown key {key!r}; allowed: {', '.join(CONFIG_KEYS)}")
    url = vehicle or _str_or_none(data, "vehicle", src, "udpin:127.0.0.1:14551")
    preset_name = controller or _str_or_none(data, "controller", src, "vbac")
    gains = gains_scenario if gains_scenario is not None else _str_or_none(data, "gains_scenario", src, None)
    preset = cfgmod.load_preset(preset_name, gains or None)
    vm = vehicle_model if vehicle_model is not None else data.get("vehicle_model", "lanxin")
    if isinstance(vm, dict):
        vparams = VEHICLE_PARAMS.parse({k: v for k, v in vm.items() if k != "description"},
                                       f"{src}: vehicle_model")
    elif isinstance(vm, str):
        vparams = cfgmod.load_vehicle(vm)
    else:
        raise ConfigError(f"{src}: vehicle_model = {vm!r}: expected a vehicle name, a YAML path or a mapping")
    pfile = params_file if params_file is not None else _str_or_none(data, "params_file", src, None)
    sets_by = parse_set(list(sets), {t.name: t for t in SERVICE_TABLES})
    sets_ = [t.parse(data.get(t.name), f"{src}: {t.name}") for t in SERVICE_TABLES]
    ServoMap(sets_[2], f"{src}: servo")
    from .gcs_params import CONTROL_PARAMS, controller_paramsets

    fb_name = _str_or_none(data, "fallback_controller", src, "pid-tuned")
    fallback = cfgmod.load_preset(fb_name, gains or None) if fb_name else None
    control = CONTROL_PARAMS.parse({"kind": preset.kind}, f"{src}: controller")
    store = ParamStore([*sets_, control, *controller_paramsets(preset, gains or None, fallback), vparams],
                       Path(pfile) if pfile else None)
    store.load()
    for t in SERVICE_TABLES:  # the command line last, not persisted
        for key, value in sets_by[t.name].items():
            p = t.by_key[key]
            store.set_edge(p.mav, p.check(value, "--set"), persist=False)
    ServoMap(store.paramset("servo"), "servo")
    from .mavlink_link import parse_url

    parse_url(url, "--vehicle" if vehicle else f"{src}: vehicle")
    gurl = gcs_url if gcs_url is not None else _str_or_none(data, "gcs_url", src, DEFAULT_GCS_URL)
    gurl = None if gurl in (None, "", "none") else gurl
    if gurl is not None:
        what = "--gcs" if gcs_url is not None else f"{src}: gcs_url"
        kind = parse_url(gurl, what)[0]
        if kind not in ("udpin", "udpout"):
            raise UsageError(f"{what} = {gurl!r}: expected udpout:HOST:PORT (send to a ground station, default "
                             f"{DEFAULT_GCS_URL}) or udpin:HOST:PORT (listen for ground stations)")
    kfile = gcs_key_file if gcs_key_file is not None else _str_or_none(data, "gcs_key_file", src, None)
    key = None
    if kfile:
        from .gcs_signing import load_key

        key = load_key(kfile, "--gcs-key-file" if gcs_key_file is not None else f"{src}: gcs_key_file")
    sfile = (gcs_sign_state_file if gcs_sign_state_file is not None
             else _str_or_none(data, "gcs_sign_state_file", src, None))
    from .gcs_link import signing_state_default

    sstate = Path(sfile) if sfile else signing_state_default(pfile)
    return ServiceConfig(url, preset, store, src, fallback, gurl, key, sstate)


# -- the autopilot state ------------------------------------------------------------------------------
class Autopilot:
    """What the autopilot is doing: mode, armed, target, the live parameters, the controller and its last
    input and output. Pure: no sockets, no clock (time comes in with each attitude)."""

    def __init__(self, store: ParamStore, preset, fallback=None) -> None:
        self.params = store
        self.preset = preset
        self.fallback_preset = fallback
        self.fallback_active = False  # the fallback controller has taken over from an insane one
        self.attitude_stale = False   # set by the service's stale-attitude failsafe
        self.events: deque[tuple[int, str]] = deque(maxlen=256)  # (MAV_SEVERITY, text) for STATUSTEXT
        self.event_listeners: list = []
        from .control import CONTROLLERS

        # The kind that runs is CTRL_TYPE (the config's preset, or what a ground station chose and persisted).
        self.ctrl_kind: str = store.get("CTRL_TYPE") if "CTRL_TYPE" in store else preset.kind
        self._ctrl_cls = CONTROLLERS.get(self.ctrl_kind, "CTRL_TYPE")
        self._ctrl_table = self._ctrl_cls.TABLE.name
        self.controller = self._ctrl_cls(store.paramset(self._ctrl_table), store.paramset("vehicle"))
        ap = store.paramset("autopilot")
        self.mode: str = ap.start_mode
        self.armed: bool = ap.start_armed
        self.target_course_rad: float = ap.target_course_rad
        self.hold_course_rad: float | None = None
        self.last_attitude: tuple[float, float, float] | None = None  # (t_s, course_rad, yaw_rate_rad_s)
        self.last_command_rad: float | None = None
        self.last_signals: dict[str, float] = {}
        self.resets = 0   # vehicle time went backwards
        self.faults = 0   # controller produced a non-finite or insane state: neutral rudder, reset
        store.subscribe(self._on_param)

    def report(self, severity: int, text: str) -> None:
        """An event for the operator (STATUSTEXT on the ground-station link, a line on stderr)."""
        self.events.append((severity, text))
        for cb in self.event_listeners:
            cb(severity, text)

    @property
    def controller_name(self) -> str:
        """The configured preset's name while its kind runs, else the kind a ground station chose."""
        return self.preset.name if self.ctrl_kind == self.preset.kind else self.ctrl_kind

    def select_controller(self, kind: str) -> None:
        """Run a controller of this kind (CTRL_TYPE) with the gains of its own table; ends a fallback."""
        from .control import CONTROLLERS

        was = self.fallback_preset.name if self.fallback_active and self.fallback_preset else self.controller_name
        self._ctrl_cls = CONTROLLERS.get(kind, "CTRL_TYPE")
        self.ctrl_kind, self._ctrl_table = kind, self._ctrl_cls.TABLE.name
        self.controller = self._ctrl_cls(self.params.paramset(self._ctrl_table), self.params.paramset("vehicle"))
        self.fallback_active = False
        self.report(SEV_NOTICE, f"controller {self.controller_name} (was {was})")

    def set_target_course(self, course_rad: float, report: bool = True) -> None:
        """The course to track in AUTO (MAV_CMD_CONDITION_YAW)."""
        self.target_course_rad = course_rad
        if report:
            where = "" if self.mode == "AUTO" else f" (tracked in AUTO; now {self.mode})"
            self.report(SEV_INFO, f"target course {rad_to_deg(course_rad):.1f} deg{where}")

    def _switch_to_fallback(self, why: str) -> None:
        fb = self.fallback_preset
        ps = self.params.paramset("failsafe")
        if fb is None or not ps.ctrl_fallback or self.fallback_active:
            self.report(SEV_CRITICAL, f"controller {self.controller_name} {why}: reset")
            return
        fb_table = fb.cls.TABLE.name  # the store's table of that kind, so the fallback is tunable too
        fb_params = self.params.paramset(fb_table) if fb.kind != self.ctrl_kind and any(
            t.name == fb_table for t in tables_of(self.params)) else fb.params
        self.controller = fb.cls(fb_params, self.params.paramset("vehicle"))
        self.fallback_active = True
        self.report(SEV_CRITICAL, f"controller {self.controller_name} {why}: switched to {fb.name} until "
                                  f"commanded otherwise")

    def clear_fallback(self) -> None:
        """Go back to the configured controller (a ground-station command, or a new controller choice)."""
        if self.fallback_active:
            self.controller = self._ctrl_cls(self.params.paramset(self._ctrl_table), self.params.paramset("vehicle"))
            self.fallback_active = False
            self.report(SEV_NOTICE, f"controller back to {self.controller_name}")

    def _on_param(self, table: str, ps: ParamSet) -> None:
        if table == type(self.controller).TABLE.name and ps.table is type(self.controller).TABLE:
            self.controller.set_params(ps)  # the running controller (the fallback too) retuned at once
        elif table == "vehicle":
            ctrl = type(self.controller)
            self.controller = ctrl(self.controller.p, ps)
        elif table == "autopilot":
            self.target_course_rad = ps.target_course_rad
        elif table == "control":
            self.select_controller(ps.kind)

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise UsageError(f"mode = {mode!r}: expected one of {', '.join(MODES)}")
        if mode == "HOLD" and self.mode != "HOLD":
            self.hold_course_rad = self.last_attitude[1] if self.last_attitude else None
        if mode != self.mode:
            self.controller.reset()
            held = ""
            if mode == "HOLD":
                held = (f": holding {rad_to_deg(wrap_2pi(self.hold_course_rad)):.1f} deg" if self.hold_course_rad
                        is not None else ": holding the course of the next ATTITUDE")
            self.mode = mode
            self.report(SEV_NOTICE, f"mode {mode}{held}")
        self.mode = mode

    def set_armed(self, armed: bool) -> None:
        if armed and not self.armed:
            self.controller.reset()
        if bool(armed) != self.armed:
            self.armed = bool(armed)
            self.report(SEV_NOTICE, "armed" if armed else "disarmed: rudder neutral")
        self.armed = bool(armed)

    def on_attitude(self, t_s: float, course_rad: float, yaw_rate_rad_s: float) -> float | None:
        """One measurement in, the rudder to command out (None: command nothing, the channel is released)."""
        last = self.last_attitude
        if last is not None and t_s < last[0]:
            self.controller.reset()  # the vehicle rebooted: start afresh from this measurement
            self.resets += 1
        self.last_attitude = (t_s, course_rad, yaw_rate_rad_s)
        if not self.armed or self.mode == "MANUAL":
            self.last_command_rad = None
            return None
        if self.mode == "HOLD":
            if self.hold_course_rad is None:
                self.hold_course_rad = course_rad
            target = self.hold_course_rad
        else:
            target = self.target_course_rad
        cmd = self.controller.update(t_s, course_rad, yaw_rate_rad_s, target)
        rudder = cmd.rudder_rad
        if not (math.isfinite(rudder) and self.controller.state_is_sane()):
            self.faults += 1
            self.controller.reset()
            self._switch_to_fallback("state went non-finite or past its bounds")
            rudder = 0.0
        self.last_command_rad = rudder
        self.last_signals = cmd.signals
        return rudder


# -- actuator paths -----------------------------------------------------------------------------------
class _Actuator:
    name = ""

    def __init__(self, link, store: ParamStore) -> None:
        self.link, self.store = link, store
        self._servo_ps: ParamSet | None = None
        self._servo: ServoMap | None = None

    @property
    def servo(self) -> ServoMap:
        ps = self.store.paramset("servo")
        if ps is not self._servo_ps:  # rebuilt only when the servo parameters changed
            self._servo, self._servo_ps = ServoMap(ps), ps
        return self._servo


class DoSetServoActuator(_Actuator):
    """COMMAND_LONG MAV_CMD_DO_SET_SERVO: param1 = servo channel, param2 = PWM [us] as a float."""

    name = "do_set_servo"

    def send(self, rudder_rad: float) -> None:
        from .mavlink_link import mavlink as M

        lk, servo = self.store.paramset("link"), self.servo
        self.link.send(M.MAVLink_command_long_message(lk.target_sysid, lk.target_compid, M.MAV_CMD_DO_SET_SERVO,
                                                      0, float(servo.channel), servo.to_pwm(rudder_rad),
                                                      0.0, 0.0, 0.0, 0.0, 0.0))

    def release(self) -> None:
        self.send(0.0)


class RcOverrideActuator(_Actuator):
    """RC_CHANNELS_OVERRIDE: the rudder channel in whole microseconds, every other channel left alone."""

    name = "rc_override"

    def _send(self, value: int, ch: int) -> None:
        from .mavlink_link import mavlink as M

        lk = self.store.paramset("link")
        chans = [65535] * 8 + [0] * 10  # 1-8: UINT16_MAX = ignore; 9-18: 0 = ignore
        chans[ch - 1] = value
        self.link.send(M.MAVLink_rc_channels_override_message(lk.target_sysid, lk.target_compid, *chans))

    def send(self, rudder_rad: float) -> None:
        servo = self.servo
        self._send(int(round(servo.to_pwm(rudder_rad))), servo.channel)

    def release(self) -> None:
        ch = self.store.paramset("servo").channel
        self._send(0 if ch <= 8 else 65534, ch)


ACTUATORS = {"do_set_servo": DoSetServoActuator, "rc_override": RcOverrideActuator}


# -- the service --------------------------------------------------------------------------------------
class Service:
    """The event loop: the vehicle link first, then other endpoints, then periodic work."""

    def __init__(self, cfg: ServiceConfig, tlog_path: Path | None = None, trace_path: Path | None = None,
                 watch_fds: tuple[int, ...] = (), gcs_tlog_path: Path | None = None) -> None:
        from . import mavlink_link

        self.M = mavlink_link.mavlink
        self._read_control_fds = mavlink_link.read_control_fds
        self.cfg = cfg
        self.store = cfg.store
        self.autopilot = Autopilot(cfg.store, cfg.preset, cfg.fallback)
        self.autopilot.event_listeners.append(self._print_event)
        self.att_watch = StaleWatch()
        self.dropped = {r: 0 for r in DROP_REASONS}
        self._next_neutral = 0.0
        self.warn = mavlink_link.Warner(PROG)
        lk = self.store.paramset("link")
        self.vehicle = mavlink_link.Link(cfg.vehicle_url, lk.sysid, lk.compid, "--vehicle")
        self.tlog = mavlink_link.Tlog(tlog_path) if tlog_path else None  # after the link opened
        self.vehicle.tlog = self.tlog
        self.endpoints: list = []  # ground stations etc.: objects with .fd and .service_poll(service, budget)
        self.vehicle_msgs: dict = {}  # the last message of each type from the vehicle (relayed to ground stations)
        self._endpoint_due = 0.0
        self.gcs = None
        if cfg.gcs_url:
            from .gcs import GroundStation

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
        self.releases = 0
        self.neutral_sends = 0
        self.gcs_lost = False
        self.gcs_failsafes = 0
        self._event_lines: dict[str, float] = {}
        self.acks = {"accepted": 0, "denied": 0, "other": 0}
        self.latency_ns = array("q")
        self._next_hb = 0.0
        self._trace = None
        self._trace_keys: list[str] | None = None
        if trace_path is not None:  # after the link opened: a taken port leaves no empty trace behind
            Path(trace_path).parent.mkdir(parents=True, exist_ok=True)
            self._trace = open(trace_path, "w", buffering=1 << 16)

    @property
    def actuator(self):
        path = self.store.paramset("actuator").path
        act = getattr(self, "_act", None)
        if act is None or act.name != path:
            act = self._act = ACTUATORS[path](self.vehicle, self.store)
        return act

    def install_signal_handlers(self) -> None:
        """SIGTERM/SIGINT stop the loop at the next message or period (a wake-up pipe interrupts select)."""
        from usv_mav.mavlink_link import install_stop_handlers

        self._wake_r = install_stop_handlers(self)

    # -- vehicle messages -----------------------------------------------------------------------------
    def _heartbeat(self) -> None:
        M = self.M
        ap = self.autopilot
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (M.MAV_MODE_FLAG_SAFETY_ARMED if ap.armed else 0)
        self.vehicle.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID,
                                                      base, MODE_NUMBERS[ap.mode], M.MAV_STATE_ACTIVE, 3))

    def _on_vehicle(self, msg, t0_ns: int) -> None:
        t = msg.get_type()
        lk = self.store.paramset("link")
        if (lk.target_sysid and msg.get_srcSystem() != lk.target_sysid) or (
                lk.target_compid and msg.get_srcComponent() != lk.target_compid):
            self.dropped["wrong_source"] += 1  # another system or component on the same link
            return
        self.vehicle_msgs[t] = msg
        if not self.vehicle_seen:
            self.vehicle_seen = True
            self._heartbeat()  # let the vehicle know at once that someone is listening
        if t == "ATTITUDE":
            self.attitudes += 1
            yaw, rate, t_ms = msg.yaw, msg.yawspeed, msg.time_boot_ms
            fs = self.store.paramset("failsafe")
            reason = attitude_drop_reason(yaw, rate, msg.get_srcSystem(), msg.get_srcComponent(), lk.target_sysid,
                                          lk.target_compid, fs.rate_max_rad_s)
            if reason is not None:
                self.dropped[reason] += 1
                self.warn("attitude", f"ATTITUDE yaw = {yaw!r}, yawspeed = {rate!r} from {msg.get_srcSystem()}/"
                                      f"{msg.get_srcComponent()} at time_boot_ms = {t_ms}: dropped ({reason}); "
                                      f"expected finite, abs(yaw) <= pi, abs(yawspeed) <= "
                                      f"{rad_to_deg(fs.rate_max_rad_s):g} deg/s, from "
                                      f"{lk.target_sysid}/{lk.target_compid}")
                return
            if self.att_watch.fresh(time.monotonic()):
                self.autopilot.controller.reset()  # start afresh from the first fresh measurement
                self.autopilot.attitude_stale = False
                self.autopilot.report(SEV_NOTICE, "ATTITUDE fresh again: controller reset, control resumed")
            rudder = self.autopilot.on_attitude(t_ms * 1e-3, yaw, rate)
            if rudder is None:
                if self.commanding:
                    self.actuator.release()
                    self.releases += 1
                    self.commanding = False
                return
            self.actuator.send(rudder)
            self.commanding = True
            self.commands += 1
            if len(self.latency_ns) < LATENCY_SAMPLES_MAX:
                self.latency_ns.append(time.perf_counter_ns() - t0_ns)
            if self._trace is not None:
                self._trace_row(t_ms, rudder)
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

    def _trace_row(self, t_ms: int, rudder: float) -> None:
        sig = self.autopilot.last_signals
        if self._trace_keys is None:
            self._trace_keys = list(sig)
            self._trace.write(",".join(["t_ms", "rudder_rad"] + self._trace_keys) + "\n")
        nan = float("nan")
        self._trace.write(f"{t_ms},{rudder!r}," + ",".join(repr(float(sig.get(k, nan))) for k in self._trace_keys)
                          + "\n")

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

    def _print_event(self, severity: int, text: str) -> None:
        """Events on stderr (the journal on a boat): the same text at most once a second, so a ground station
        hammering mode or arm commands cannot flood the log; every event still goes out as STATUSTEXT."""
        now = time.monotonic()
        if now - self._event_lines.get(text, -1e9) < 1.0:
            return
        if len(self._event_lines) > 256:
            self._event_lines.clear()
        self._event_lines[text] = now
        print(f"{PROG}: {'warning: ' if severity <= SEV_WARNING else ''}{text}", file=sys.stderr, flush=True)

    def _attitude_failsafe(self, now: float) -> None:
        """Rudder to neutral while the attitude is stale (repeated at FS_NEUTRAL_HZ)."""
        fs = self.store.paramset("failsafe")
        if self.att_watch.check(now, fs.att_timeout_s):
            self.autopilot.attitude_stale = True
            self.autopilot.report(SEV_CRITICAL, f"ATTITUDE stale for {fs.att_timeout_s:g} s: rudder to neutral")
            self._next_neutral = now
        if self.att_watch.stale and self.commanding and now >= self._next_neutral:
            self._next_neutral = now + 1.0 / fs.neutral_hz
            self.actuator.send(0.0)
            self.neutral_sends += 1
            self.autopilot.last_command_rad = 0.0

    def _next_wakeup(self) -> float:
        """Seconds until the loop must run even if no message arrives."""
        now = time.monotonic()
        fs = self.store.paramset("failsafe")
        t = self._next_hb
        dl = self.att_watch.deadline(fs.att_timeout_s)
        if dl is not None:
            t = min(t, dl + 1e-3)
        if self.att_watch.stale and self.commanding:
            t = min(t, self._next_neutral)
        if self.endpoints:
            t = min(t, self._endpoint_due)
        return max(0.0, min(0.5, t - now))

    def _gcs_failsafe(self, now: float) -> None:
        """Ground station silent for FS_GCS_TMO (after one was heard): FS_GCS_ACT (continue, or HOLD)."""
        heard = getattr(self.gcs, "last_heard_mono", None) if self.gcs is not None else None
        fs = self.store.paramset("failsafe")
        if heard is None or fs.gcs_timeout_s <= 0:
            return
        silent = now - heard > fs.gcs_timeout_s
        ap = self.autopilot
        if silent and not self.gcs_lost:
            self.gcs_lost = True
            self.gcs_failsafes += 1
            if fs.gcs_action == "hold" and ap.armed and ap.mode == "AUTO":
                ap.report(SEV_CRITICAL, f"ground station silent for {fs.gcs_timeout_s:g} s: HOLD")
                ap.set_mode("HOLD")
            else:
                ap.report(SEV_WARNING, f"ground station silent for {fs.gcs_timeout_s:g} s: continuing in {ap.mode}")
        elif not silent and self.gcs_lost:
            self.gcs_lost = False
            ap.report(SEV_NOTICE, "ground station heard again")

    def _periodic(self) -> None:
        now = time.monotonic()
        self._attitude_failsafe(now)
        self._gcs_failsafe(now)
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
        due = now + 0.5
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

    def stats(self) -> dict:
        lat = sorted(self.latency_ns)

        def pct(q: float) -> float:
            if not lat:
                return float("nan")
            return lat[min(len(lat) - 1, int(round(q / 100.0 * (len(lat) - 1))))] / 1000.0

        ap = self.autopilot
        return {"actuator": self.actuator.name, "controller": self.cfg.preset.name, "attitudes": self.attitudes,
                "commands": self.commands, "releases": self.releases, "acks": dict(self.acks),
                "resets": ap.resets, "faults": ap.faults, "controller_restarts": ap.controller.resets,
                "dropped": dict(self.dropped), "stale_episodes": self.att_watch.episodes,
                "neutral_sends": self.neutral_sends, "fallback_active": ap.fallback_active,
                "gcs_failsafes": self.gcs_failsafes,
                "mode": ap.mode, "armed": ap.armed,
                "cpu_s": time.process_time() - getattr(self, "_cpu0", 0.0),
                "latency_us": {"samples": len(lat), "p50": pct(50), "p99": pct(99),
                               "max": lat[-1] / 1000.0 if lat else float("nan")},
                "sent": dict(self.vehicle.sent), "received": dict(self.vehicle.received),
                "bad_packets": self.vehicle.bad, "unknown_packets": self.vehicle.unknown,
                "rejected_datagrams": self.vehicle.rejected, "warnings": dict(self.warn.counts),
                "controller_kind": ap.ctrl_kind, "target_course_deg": rad_to_deg(ap.target_course_rad),
                "gcs": self.gcs.stats() if self.gcs is not None else None}


# -- command line -------------------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Course-keeping autopilot: a MAVLink service around the control core.")
    p.add_argument("--vehicle", default=None, metavar="URL",
                   help="pymavlink URL of the flight controller: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
                        "/dev/ttyACM0,115200 (default: the config's, udpin:127.0.0.1:14551)")
    p.add_argument("--config", type=Path, default=None, help="service YAML (default: configs/autopilot.yaml)")
    p.add_argument("--controller", default=None, help="controller preset name or YAML path (default: the config's)")
    p.add_argument("--gains-scenario", default=None,
                   help="use the preset's per_scenario gains of this scenario (default: the config's, none)")
    p.add_argument("--vehicle-model", default=None, help="vehicle model name or YAML path the controller is told")
    p.add_argument("--actuator", choices=tuple(ACTUATORS), default=None, help="rudder command path")
    p.add_argument("--target-deg", type=float, default=None, help="target course [deg] in AUTO")
    p.add_argument("--params-file", default=None, help="persist live parameter changes here")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a service parameter, e.g. --set servo.channel=3 --set sysid=1")
    p.add_argument("--tlog", type=Path, default=None, help="write the vehicle link's MAVLink traffic here (.tlog)")
    p.add_argument("--trace", type=Path, default=None, help="write one CSV row per command (time, rudder, signals)")
    p.add_argument("--stats", type=Path, default=None, help="write a JSON summary here at exit")
    p.add_argument("--exit-on-stdin-eof", action="store_true", help="stop when standard input closes")
    g = p.add_argument_group("ground station (docs/ground-station.md)")
    gcs = g.add_mutually_exclusive_group()
    gcs.add_argument("--gcs", default=None, metavar="URL",
                     help=f"ground-station link: udpout:HOST:PORT sends to a ground station, udpin:HOST:PORT listens "
                          f"(default: the config's gcs_url, {DEFAULT_GCS_URL})")
    gcs.add_argument("--no-gcs", action="store_true", help="no ground-station link")
    g.add_argument("--gcs-key-file", default=None, metavar="FILE",
                   help="MAVLink 2 signing on the GCS link: 32 raw bytes or a passphrase (as MAVProxy's "
                        "'signing key PASSPHRASE')")
    g.add_argument("--gcs-sign-state-file", default=None, metavar="FILE",
                   help="where the signing timestamp persists (default: signing-state.json beside the params file)")
    g.add_argument("--gcs-tlog", type=Path, default=None, help="write the GCS link's MAVLink traffic here (.tlog)")
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        sets = list(args.set)
        if args.actuator:
            sets.append(f"actuator.path={args.actuator}")
        if args.target_deg is not None:
            sets.append(f"autopilot.target_course_deg={args.target_deg!r}")
        cfg = load_service_config(args.config, vehicle=args.vehicle, controller=args.controller,
                                  gains_scenario=args.gains_scenario, vehicle_model=args.vehicle_model,
                                  params_file=args.params_file, sets=sets,
                                  gcs_url="none" if args.no_gcs else args.gcs, gcs_key_file=args.gcs_key_file,
                                  gcs_sign_state_file=args.gcs_sign_state_file)
        watch = (sys.stdin.fileno(),) if args.exit_on_stdin_eof else ()
        service = Service(cfg, args.tlog, args.trace, watch, args.gcs_tlog)
    except UsvError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    service.install_signal_handlers()
    ap = service.autopilot
    print(f"{PROG}: {cfg.preset.name} ({cfg.preset.kind}), {ap.mode}{' armed' if ap.armed else ''}, target "
          f"{rad_to_deg(ap.target_course_rad):g} deg, rudder by {service.actuator.name} on servo "
          f"{cfg.store.paramset('servo').channel}, vehicle {cfg.vehicle_url}, ground station "
          f"{cfg.gcs_url or 'none'}{' (signed)' if cfg.gcs_key else ''}", file=sys.stderr, flush=True)
    try:
        service.run()
    except KeyboardInterrupt:
        pass
    finally:
        service.shutdown()
        if args.stats is not None:
            from .report import write_json

            write_json(args.stats, service.stats())
    return 0


if __name__ == "__main__":
    sys.exit(main())
