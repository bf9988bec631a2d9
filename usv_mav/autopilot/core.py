"""The autopilot's decisions, pure: mode and arming, the target, the live parameters, the controller and its
fallback, and the failsafes that act on measurements. No sockets, no clock: every call is given the time.

The daemon (``usv_mav.mavlink.service``) feeds it the flight controller's ATTITUDE and sends what it decides
to the rudder servo; the in-process simulation (``usv_mav.experiments.sim``) feeds it the simulated boat's
measurements directly. Both therefore run the same modes, arming, input validation, stale-data failsafe and
controller fallback, with only the transport replaced.

Events for the operator are ``(severity, text)`` with MAVLink's severity names (``critical``, ``warning``,
``notice``, ``info``); the MAVLink layer turns them into STATUSTEXT with pymavlink's numbers.
"""

from __future__ import annotations

import math
from collections import deque

from ..common.errors import ConfigError, UsageError
from ..common.params import ParamSet
from ..common.units import rad_to_deg, wrap_2pi
from ..control import CONTROLLERS
from . import jit
from .chatter import CHATTER_MODES, ChatterWatch
from .damper import damped_model, damped_rudder, damper_filter_s, damper_gain, filtered_rate
from .failsafe import ATTITUDE_REJECTS, StaleWatch, attitude_drop_reason
from .manoeuvre import Manoeuvre, spec_error
from .modes import BY_NAME, MODE_NAMES
from .navigator import Navigator
from .param_store import ParamStore, tables_of
from .presets import controller_paramsets
from .tables import CONTROL_PARAMS, SERVICE_TABLES
from .turn import CourseTurn
from .vetting import VET_REJECTS, Vetting

WARNING_OR_WORSE = ("emergency", "alert", "critical", "error", "warning")


class Autopilot:
    """What the autopilot is doing: mode, armed, target, the live parameters, the controller and its last
    input and output. Pure: no sockets, no clock (time comes in with each attitude)."""

    def __init__(self, store: ParamStore, preset, fallback=None, compiled_kernels: bool = False) -> None:
        """``compiled_kernels``: the controllers run their compiled kernel_advance (usv_mav.autopilot.jit; numba
        must be importable), compiled or loaded here for the configured kind and the fallback's, so that the
        loop never compiles; another kind, or constants of another type, run the plain kernels."""
        self.params = store
        self.compiled_kernels = compiled_kernels
        self.preset = preset
        self.fallback_preset = fallback
        self.fallback_active = False  # the fallback controller has taken over from an insane one
        self.attitude_stale = False   # set by the service's stale-attitude failsafe
        self.events: deque[tuple[str, str]] = deque(maxlen=256)  # (severity name, text) for STATUSTEXT
        self.event_listeners: list = []
        # The kind that runs is CTRL_TYPE (the config's preset, or what a ground station chose and persisted).
        self.ctrl_kind: str = store.get("CTRL_TYPE") if "CTRL_TYPE" in store else preset.kind
        self._ctrl_cls = CONTROLLERS.get(self.ctrl_kind, "CTRL_TYPE")
        self._ctrl_table = self._ctrl_cls.TABLE.name
        self.controller = self._build(self._ctrl_cls, store.paramset(self._ctrl_table))
        if compiled_kernels:
            jit.warm_up(self.controller)
            if fallback is not None:
                jit.warm_up(fallback.build(store.paramset("vehicle")))
            jit.bind(self.controller)
        ap = store.paramset("autopilot")
        self.mode: str = ap.start_mode
        self.armed: bool = ap.start_armed
        self.target_course_rad: float = ap.target_course_rad
        self.hold_course_rad: float | None = None
        self.last_attitude: tuple[float, float, float] | None = None  # (t_s, course_rad, yaw_rate_rad_s)
        self.last_command_rad: float | None = None
        self.last_target_rad: float | None = None
        self.last_signals: dict[str, float] = {}
        self.damper_rate: tuple[float, float] | None = None  # (t_s, the damper's filtered yaw rate [rad/s])
        self.resets = 0   # vehicle time went backwards
        self.faults = 0   # controller produced a non-finite or insane state: neutral rudder, reset
        self.att_watch = StaleWatch()
        self.rejected = {r: 0 for r in ATTITUDE_REJECTS + VET_REJECTS}
        self.vetting = Vetting()  # the hull's bounds, time order (usv_mav.autopilot.vetting)
        self.last_reject_why = ""  # the vetting's one line about the last sample it dropped
        self.chatter = ChatterWatch()  # rudder travel per window, reported (usv_mav.autopilot.chatter)
        self.gcs_lost = False
        self.gcs_failsafes = 0
        self.nav = Navigator(store)  # position, home, mission and guidance (AUTO with a plan, RTL, GUIDED)
        self.nav.enter(self.mode)
        self.turn = CourseTurn()  # a course change on a turn the hull can make (TRN_RATE > 0)
        self.manoeuvre: Manoeuvre | None = None    # the one running (or last run) in mode MANOEUVRE
        self._manoeuvre_spec = None                # what the next one runs (None: the manoeuvre table)
        store.subscribe(self._on_param)

    def _build(self, cls, params: ParamSet, vehicle: ParamSet | None = None):
        """A controller of ``cls`` on ``params`` and the vehicle model, on its compiled kernel when there is one."""
        ctrl = cls(params, self.model(vehicle))
        if self.compiled_kernels:
            jit.bind(ctrl)
        return ctrl

    def damper_gain_s(self, vehicle: ParamSet | None = None) -> float:
        """The yaw damper's k_d [rad of rudder per rad/s] for the vehicle model (or ``vehicle``): 0 while off."""
        return damper_gain(self.params.paramset("damper"),
                           self.params.paramset("vehicle") if vehicle is None else vehicle)

    def damper_filter_s(self) -> float:
        """The time constant [s] of the low-pass on the yaw rate the damper feeds back (YDMP_TF x tau)."""
        return damper_filter_s(self.params.paramset("damper"), self.params.paramset("vehicle"))

    def model(self, vehicle: ParamSet | None = None) -> ParamSet:
        """The model the controller and the course-change reference are told: the vehicle's (or ``vehicle``),
        with the yaw damper folded in (usv_mav.autopilot.damper; the vehicle itself while YDMP_SHARE is 0)."""
        v = self.params.paramset("vehicle") if vehicle is None else vehicle
        return damped_model(v, self.damper_gain_s(v))

    def report(self, severity: str, text: str) -> None:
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
        was = self.fallback_preset.name if self.fallback_active and self.fallback_preset else self.controller_name
        self._ctrl_cls = CONTROLLERS.get(kind, "CTRL_TYPE")
        self.ctrl_kind, self._ctrl_table = kind, self._ctrl_cls.TABLE.name
        self.controller = self._build(self._ctrl_cls, self.params.paramset(self._ctrl_table))
        self.fallback_active = False
        self.report("notice", f"controller {self.controller_name} (was {was})")

    def set_target_course(self, course_rad: float, report: bool = True) -> None:
        """The course to track in AUTO without a mission, and in GUIDED (MAV_CMD_CONDITION_YAW)."""
        if course_rad != self.target_course_rad:
            self.chatter.restart()
        self.target_course_rad = course_rad
        if self.mode == "GUIDED":
            self.nav.set_guided_course(course_rad)
        if report:
            self.report("info", f"target course {rad_to_deg(course_rad):.1f} deg{self.target_note()}")

    def target_note(self) -> str:
        """Where a new target course takes effect, for the operator's STATUSTEXT ('' when at once)."""
        if self.mode == "GUIDED" or (self.mode == "AUTO" and self.nav.run is None):
            return ""
        if self.mode == "AUTO":
            return " (tracked in AUTO once there is no mission; the mission steers now)"
        return f" (tracked in AUTO without a mission and in GUIDED; now {self.mode})"

    def position(self, t_s: float, lat_rad: float, lon_rad: float, vn_m_s: float, ve_m_s: float) -> None:
        """A position fix (GLOBAL_POSITION_INT; the simulated boat's in process) at vehicle time ``t_s``."""
        self.nav.on_position(t_s, lat_rad, lon_rad, vn_m_s, ve_m_s)
        self.nav_reports()

    def nav_reports(self) -> None:
        """The navigator's notes as events, its requests as mode changes."""
        nav = self.nav
        notes, nav.notes = nav.notes, []
        for sev, text in notes:
            self.report(sev, text)
        reqs, nav.requests = nav.requests, []
        for mode, why in reqs:
            if mode != self.mode:
                self.report("critical" if mode == "HOLD" and "position" in why else "notice", f"{why}: {mode}")
                self.set_mode(mode)

    def mode_refusal(self, mode: str) -> str | None:
        """Why ``mode`` cannot be entered now (None: it can)."""
        return self.nav.refusal(mode)

    def _switch_to_fallback(self, why: str) -> None:
        fb = self.fallback_preset
        ps = self.params.paramset("failsafe")
        if fb is None or not ps.ctrl_fallback or self.fallback_active:
            self.report("critical", f"controller {self.controller_name} {why}: reset")
            return
        fb_table = fb.cls.TABLE.name  # the store's table of that kind, so the fallback is tunable too
        fb_params = self.params.paramset(fb_table) if fb.kind != self.ctrl_kind and any(
            t.name == fb_table for t in tables_of(self.params)) else fb.params
        self.controller = self._build(fb.cls, fb_params)
        self.fallback_active = True
        self.report("critical", f"controller {self.controller_name} {why}: switched to {fb.name} until "
                                  f"commanded otherwise")

    def clear_fallback(self) -> None:
        """Go back to the configured controller (a ground-station command, or a new controller choice)."""
        if self.fallback_active:
            self.controller = self._build(self._ctrl_cls, self.params.paramset(self._ctrl_table))
            self.fallback_active = False
            self.report("notice", f"controller back to {self.controller_name}")

    def _on_param(self, table: str, ps: ParamSet) -> None:
        if table == type(self.controller).TABLE.name and ps.table is type(self.controller).TABLE:
            self.controller.set_params(ps)  # the running controller (the fallback too) retuned at once
            if self.compiled_kernels:
                jit.bind(self.controller)  # compiled only while its constants keep the types compiled for
        elif table == "vehicle":
            self.controller = self._build(type(self.controller), self.controller.p, ps)
        elif table == "damper":  # the controller is told the damped model: built again on the new one
            self.controller = self._build(type(self.controller), self.controller.p)
        elif table == "autopilot":
            if ps.target_course_rad != self.target_course_rad:
                self.chatter.restart()
            self.target_course_rad = ps.target_course_rad
        elif table == "control":
            self.select_controller(ps.kind)

    def restart_controller(self, resume: bool, yaw_rate_rad_s: float | None = None) -> None:
        """Reset the controller; with ``resume``, tell it the rudder it last commanded (or the failsafe's
        neutral) so that a controller that can start bumplessly starts there. With the yaw damper on, the
        controller's part is that rudder plus k_d r (``yaw_rate_rad_s``: the measurement it restarts on; else the
        last one), so the sum starts there."""
        self.controller.reset()
        self.turn.restart()
        self.damper_rate = None  # the damper's filter starts again on the next measurement
        if resume and self.last_command_rad is not None:
            u = self.last_command_rad
            r = yaw_rate_rad_s if yaw_rate_rad_s is not None else (
                self.last_attitude[2] if self.last_attitude is not None else 0.0)
            u += self.damper_gain_s() * r
            self.controller.resume_from(u)

    def set_mode(self, mode: str) -> None:
        if mode not in BY_NAME:
            raise UsageError(f"mode = {mode!r}: expected one of {', '.join(MODE_NAMES)}")
        if mode == "HOLD" and self.mode != "HOLD":
            self.hold_course_rad = self.last_attitude[1] if self.last_attitude else None
        if mode != self.mode and self.mode == "MANOEUVRE" and self.manoeuvre is not None and not self.manoeuvre.done:
            self.manoeuvre.done = self.manoeuvre.aborted = True
            self.report("warning", f"manoeuvre {self.manoeuvre.name()}: aborted by the change to {mode}")
        if mode == "MANOEUVRE" and self.mode != "MANOEUVRE":
            self.manoeuvre = None  # starts at the next attitude, from the heading then
        if mode != self.mode:
            self.restart_controller(resume=BY_NAME[self.mode].steers and self.armed)
            self.chatter.restart()
            self.nav.enter(mode)
            held = ""
            if mode == "HOLD":
                held = (f": holding {rad_to_deg(wrap_2pi(self.hold_course_rad)):.1f} deg" if self.hold_course_rad
                        is not None else ": holding the course of the next ATTITUDE")
            self.mode = mode
            self.report("notice", f"mode {mode}{held}")
        self.mode = mode

    def start_manoeuvre(self, **edge_overrides) -> None:
        """MANOEUVRE with the manoeuvre table's values and these overrides (edge units, e.g. rudder_deg=20)
        for this run only (MAV_CMD_USER_1); raises ConfigError (one line) for a bad value."""
        spec = self.params.paramset("manoeuvre").replace("manoeuvre", **edge_overrides)
        why = spec_error(spec, self.params.paramset("vehicle").rudder_max_rad)
        if why is not None:
            raise ConfigError(why)
        self._manoeuvre_spec = spec
        if self.mode == "MANOEUVRE":
            self.set_mode("HOLD")  # a new manoeuvre while one runs: the running one ends, the new one starts
        self.set_mode("MANOEUVRE")

    def _manoeuvre_rudder(self, t_s: float, course_rad: float) -> float:
        if self.manoeuvre is None:
            spec, self._manoeuvre_spec = self._manoeuvre_spec or self.params.paramset("manoeuvre"), None
            why = spec_error(spec, self.params.paramset("vehicle").rudder_max_rad)
            if why is not None:  # mode 13 set with MNV_* parameters that cannot run: say so and hold
                self.report("warning", f"manoeuvre not started: {why}")
                self.set_mode("HOLD")
                return 0.0
            self.manoeuvre = Manoeuvre(spec, self.params.paramset("vehicle").rudder_max_rad)
        m = self.manoeuvre
        rudder = m.update(t_s, course_rad)
        for sev, text in m.events:
            self.report(sev, text)
        m.events.clear()
        if m.done:
            self.set_mode("HOLD")
        return rudder

    def set_armed(self, armed: bool) -> None:
        if armed and not self.armed:
            self.controller.reset()
            self.turn.restart()
            self.chatter.restart()
        if bool(armed) != self.armed:
            self.armed = bool(armed)
            self.report("notice", "armed" if armed else "disarmed: rudder neutral")
        self.armed = bool(armed)

    def on_attitude(self, t_s: float, course_rad: float, yaw_rate_rad_s: float) -> float | None:
        """One measurement in, the rudder to command out (None: command nothing, the channel is released)."""
        last = self.last_attitude
        if last is not None and t_s < last[0]:
            self.restart_controller(True, yaw_rate_rad_s)  # the vehicle rebooted: afresh from this measurement
            self.resets += 1
        self.last_attitude = (t_s, course_rad, yaw_rate_rad_s)
        if not self.armed or not BY_NAME[self.mode].steers:
            self.last_command_rad = None
            self.last_target_rad = None  # nothing steered to: no stale reference (telemetry, a GUIDED entry)
            self.turn.restart()
            return None
        if self.mode == "MANOEUVRE":
            self.turn.restart()
            self.last_signals = {}
            self.last_command_rad = self._manoeuvre_rudder(t_s, course_rad)
            return self.last_command_rad
        if self.mode == "HOLD":
            if self.hold_course_rad is None:
                self.hold_course_rad = course_rad
            target = self.hold_course_rad
        else:
            target = self.target_course_rad
        nav_signals = None
        guided = False  # the course reference is the guidance's (a mission leg, RTL, GUIDED): already a path
        if BY_NAME[self.mode].navigates:
            ref = self.nav.course_ref(self.mode, t_s, course_rad)
            nav_signals = self.nav.signals
            self.nav_reports()  # may switch the mode (to HOLD: the course held is this one)
            if self.mode == "HOLD":
                target = self.hold_course_rad
            elif ref is not None:
                target = ref
                guided = True
        self.last_target_rad = target  # what this command steers to (recorded with it: results score against it)
        steer_to, steer_rate = target, 0.0
        turn = self.params.paramset("turn")
        if turn.rate_share > 0.0 and not guided:
            steer_to = self.turn.reference(t_s, course_rad, yaw_rate_rad_s, target, turn, self.model())
            steer_rate = self.turn.rate_ref_rad_s
        else:
            self.turn.restart()
        cmd = self.controller.update(t_s, course_rad, yaw_rate_rad_s, steer_to, steer_rate)
        rudder = cmd.rudder_rad
        k_d_s = self.damper_gain_s()
        if k_d_s > 0.0:
            rate_f = self._damper_rate(t_s, yaw_rate_rad_s)
            rudder = damped_rudder(rudder, rate_f, k_d_s, self.params.paramset("vehicle").rudder_max_rad)
        if not (math.isfinite(rudder) and self.controller.state_is_sane()):
            self.faults += 1
            self.controller.reset()
            self._switch_to_fallback("state went non-finite or past its bounds")
            rudder = 0.0
        self.last_command_rad = rudder
        self.last_signals = {**cmd.signals, **nav_signals} if nav_signals else cmd.signals
        if steer_to is not target:
            self.last_signals = {**self.last_signals, "turn_ref_rad": steer_to}
        if k_d_s > 0.0:
            self.last_signals = {**self.last_signals, "damper_rad": -k_d_s * rate_f}
        return rudder

    def _damper_rate(self, t_s: float, yaw_rate_rad_s: float) -> float:
        """The yaw rate the damper feeds back: the measurement through YDMP_TF's low-pass, stepped by the
        measurements' own clock (the raw one on the first after a restart)."""
        prev = self.damper_rate
        rate_f = yaw_rate_rad_s if prev is None else filtered_rate(prev[1], yaw_rate_rad_s, t_s - prev[0],
                                                                   self.damper_filter_s())
        self.damper_rate = (t_s, rate_f)
        return rate_f


    # -- measurements in, decisions out (the same for the daemon and the in-process simulation) --------
    def attitude(self, now_s: float, t_s: float, yaw_rad: float, yaw_rate_rad_s: float,
                 src: tuple[int, int] | None = None) -> tuple[str | None, float | None]:
        """One ATTITUDE: ``now_s`` the receiver's clock, ``t_s`` the vehicle's (time_boot_ms).

        ``src`` is the sender's (system, component) on a shared link (None: no link, the measurement comes
        straight from the vehicle, as in the in-process simulation). Returns ``(reject_reason, rudder_rad)``: a
        reason from ATTITUDE_REJECTS or VET_REJECTS (the hull's bounds, the time order:
        :mod:`usv_mav.autopilot.vetting`) when the measurement is dropped and counted (the controller never sees
        it), else None and the rudder to command (None: command nothing, the channel is released)."""
        lk = self.params.paramset("link")
        fs = self.params.paramset("failsafe")
        want = (lk.target_sysid, lk.target_compid) if src is not None else (0, 0)
        src = src if src is not None else (0, 0)
        reason = attitude_drop_reason(yaw_rad, yaw_rate_rad_s, src[0], src[1], want[0], want[1], fs.rate_max_rad_s)
        if reason is not None:
            self.rejected[reason] += 1
            return reason, None
        v = self.vetting.check(t_s, yaw_rad, yaw_rate_rad_s, self.params.paramset("vehicle"),
                               self.params.paramset("vetting"), fs.att_timeout_s)
        if v.reason is not None:
            self.rejected[v.reason] += 1
            self.last_reject_why = v.why
            return v.reason, None
        t_s = v.t_s
        if v.rebased:
            self.controller.reset()
            self.report("warning", f"ATTITUDE {v.why}: controller reset")
        if self.att_watch.fresh(now_s):
            self.restart_controller(True, yaw_rate_rad_s)  # afresh from the first fresh measurement, from neutral
            self.attitude_stale = False
            self.report("notice", "ATTITUDE fresh again: controller reset, control resumed")
        rudder = self.on_attitude(t_s, yaw_rad, yaw_rate_rad_s)
        if rudder is None or self.mode not in CHATTER_MODES:
            self.chatter.clear()
        else:
            ch = self.params.paramset("chatter")
            text = self.chatter.add(t_s, rudder, ch.rate_max_rad_s, ch.window_s, ch.play_rad, ch.settle_s)
            if text is not None:
                self.report("warning", text)
        return None, rudder

    def check_stale(self, now_s: float) -> bool:
        """The stale-attitude failsafe: True exactly when the attitude has just become stale (FS_ATT_TMO);
        from then until fresh data the rudder is to be held neutral."""
        fs = self.params.paramset("failsafe")
        if self.att_watch.check(now_s, fs.att_timeout_s):
            self.attitude_stale = True
            self.report("critical", f"ATTITUDE stale for {fs.att_timeout_s:g} s: rudder to neutral")
            return True
        return False

    def check_gcs(self, now_s: float, heard_s: float | None) -> None:
        """The silent-ground-station failsafe (FS_GCS_TMO, FS_GCS_ACT), once a ground station was heard."""
        fs = self.params.paramset("failsafe")
        if heard_s is None or fs.gcs_timeout_s <= 0:
            return
        silent = now_s - heard_s > fs.gcs_timeout_s
        if silent and not self.gcs_lost:
            self.gcs_lost = True
            self.gcs_failsafes += 1
            act = fs.gcs_action
            if act == "mission":  # mission-aware: a mission in AUTO goes on, anything else comes home
                act = "continue" if self.mode == "AUTO" and self.nav.run is not None else "rtl"
            if act == "rtl" and self.mode_refusal("RTL"):
                act = "hold"
            if act == "rtl" and self.mode == "MANOEUVRE":
                act = "hold"  # a commissioning manoeuvre is stopped where it is, not sailed home from
            if act in ("hold", "rtl") and self.armed and self.mode in ("AUTO", "GUIDED", "MANOEUVRE"):
                mode = act.upper()
                self.report("critical", f"ground station silent for {fs.gcs_timeout_s:g} s: {mode}")
                self.set_mode(mode)
            else:
                self.report("warning", f"ground station silent for {fs.gcs_timeout_s:g} s: continuing in "
                                       f"{self.mode}")
        elif not silent and self.gcs_lost:
            self.gcs_lost = False
            self.report("notice", "ground station heard again")


def build_store(preset, vehicle: ParamSet, *, gains_scenario: str | None = None, fallback=None,
                service_sets: list[ParamSet] | None = None, path=None) -> ParamStore:
    """The autopilot's live parameters: the service tables (``service_sets`` or their defaults), the controller
    choice, one table per controller kind (the preset's for its own kind), and the nominal vehicle model."""
    sets = service_sets if service_sets is not None else [t.parse({}, "<defaults>") for t in SERVICE_TABLES]
    control = CONTROL_PARAMS.parse({"kind": preset.kind}, "<controller>")
    return ParamStore([*sets, control, *controller_paramsets(preset, gains_scenario, fallback, vehicle), vehicle],
                      path)
