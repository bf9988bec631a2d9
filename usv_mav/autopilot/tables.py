"""Parameters of the autopilot service (``usv-autopilot``), each declared once with units, range and doc.

``GCS_PARAMS`` sets how the service talks to ground stations (parameter-list pacing, telemetry rates, how
long a silent ground station keeps getting telemetry). ``CONTROL_PARAMS`` holds ``CTRL_TYPE``, the controller
kind that runs: setting it over MAVLink switches the controller at once (the new one starts from the next
ATTITUDE, with the gains of its own table, which the store always holds for every kind). The GCS link itself
(its URL, the signing key file and the signing-state file) is configuration, not a parameter: see
``gcs_url``, ``gcs_key_file`` and ``gcs_sign_state_file`` in the service config and docs/ground-station.md.

``SERVO_PARAMS`` (the rudder servo: channel and PWM mapping) is shared with the simulated vehicle
(``sim-vehicle``), whose servo output is configured with the very same declaration, so the two ends of the
link cannot disagree about what a PWM value means unless they are configured differently on purpose.

The PWM <-> rudder-angle mapping is piecewise linear through the trim (neutral) point:

    pwm = trim + (angle / angle_max) * (max - trim)   for angle >= 0
    pwm = trim + (angle / angle_max) * (trim - min)   for angle <  0

(with the sign of the angle flipped when ``reversed``). 1100..1500..1900 us <-> -35..0..+35 deg by default.
"""

from __future__ import annotations

import math

import yaml

from ..common.errors import ConfigError, UsageError
from ..common.params import Param, ParamSet, ParamTable, deg
from ..control import CONTROLLERS
from ..guidance import GUIDANCE_PARAMS
from .chatter import CHATTER_PARAMS
from .damper import DAMPER_PARAMS
from .failsafe import FAILSAFE_PARAMS
from .manoeuvre import MANOEUVRE_PARAMS
from .mission import MISSION_PARAMS
from .modes import MODE_NAMES, MODES
from .turn import TURN_PARAMS
from .vetting import VETTING_PARAMS

GCS_PARAMS = ParamTable("gcs", [
    Param("present", "GCS_PRESENT", "companion", None, None, "-",
          "How the service shows itself on the ground-station link: companion = component LNK_COMPID (191), a "
          "MAV_TYPE_ONBOARD_CONTROLLER beside the flight controller (component 1) that a router such as "
          "mavlink-router puts on the same link; autopilot = component 1, the MAV_TYPE_SURFACE_BOAT itself, "
          "where no flight controller is on the link (QGroundControl and MAVSDK make a vehicle of component "
          "1 only).", kind="choice", choices=("companion", "autopilot")),
    Param("param_rate_hz", "GCS_PRM_RATE", 200.0, 1.0, 10000.0, "1/s",
          "PARAM_VALUE messages per second while the list is streamed after PARAM_REQUEST_LIST (paced, per "
          "ground station; a radio link wants 20 or fewer)."),
    Param("attitude_hz", "GCS_ATT_HZ", 10.0, 0.0, 50.0, "Hz",
          "ATTITUDE relayed from the vehicle (0 = off); MAV_CMD_SET_MESSAGE_INTERVAL overrides it until restart."),
    Param("position_hz", "GCS_POS_HZ", 4.0, 0.0, 50.0, "Hz",
          "GLOBAL_POSITION_INT (relayed from the vehicle) and VFR_HUD rate (0 = off)."),
    Param("servo_hz", "GCS_SRV_HZ", 4.0, 0.0, 50.0, "Hz",
          "SERVO_OUTPUT_RAW of the commanded rudder PWM (0 = off)."),
    Param("sys_status_hz", "GCS_SYS_HZ", 1.0, 0.0, 50.0, "Hz", "SYS_STATUS rate (0 = off)."),
    Param("signals_hz", "GCS_NVF_HZ", 2.0, 0.0, 50.0, "Hz",
          "NAMED_VALUE_FLOAT of the controller's internal signals (course error, d_hat, w_n, alpha_u, ...; "
          "one message per signal, degrees at the edge) (0 = off)."),
    Param("peer_timeout_s", "GCS_PEER_TOUT", 10.0, 1.0, 3600.0, "s",
          "A ground station that has sent nothing for this long gets no more telemetry (the udpout: "
          "destination always does)."),
    Param("max_peers", "GCS_MAX_PEERS", 4, 1, 16, "-",
          "Ground stations served at the same time on the GCS link; a further one is ignored until one "
          "times out.", kind="int"),
], doc="The ground-station interface of the autopilot service (docs/ground-station.md): parameter-list pacing "
       "and telemetry rates.")

CONTROL_PARAMS = ParamTable("control", [
    Param("kind", "CTRL_TYPE", "vbac", None, None, "-",
          "The controller that runs (MAVLink: the index in the list). Set at start from the config's "
          "controller preset; a change switches at once to that kind with the gains of its own table, "
          "which also ends a failsafe fallback.", kind="choice", choices=tuple(CONTROLLERS.names())),
], doc="The controller choice of the autopilot service.")

LINK_PARAMS = ParamTable("link", [
    Param("sysid", "LNK_SYSID", 1, 1, 255, "-",
          "MAVLink system id of the autopilot service (a companion computer shares the vehicle's, default 1).",
          kind="int"),
    Param("compid", "LNK_COMPID", 191, 1, 255, "-",
          "MAVLink component id of the service (191 = MAV_COMP_ID_ONBOARD_COMPUTER).", kind="int"),
    Param("target_sysid", "LNK_TGT_SYS", 1, 0, 255, "-",
          "System id of the flight controller the rudder commands are addressed to.", kind="int"),
    Param("target_compid", "LNK_TGT_COMP", 1, 0, 255, "-",
          "Component id of the flight controller (1 = MAV_COMP_ID_AUTOPILOT1).", kind="int"),
    Param("heartbeat_hz", "LNK_HB_HZ", 1.0, 0.1, 50.0, "Hz", "Rate of the service's own HEARTBEAT."),
    Param("vehicle_timeout_s", "LNK_TIMEOUT", 3.0, 0.1, 600.0, "s",
          "Wall time without any message from the vehicle after which the link is reported lost; on UDP, a "
          "flight-controller address silent this long makes room for another (a rebooted one)."),
    Param("max_msgs_per_poll", "LNK_MAX_MSGS", 64, 1, 10000, "-",
          "Bound on the messages handled from one endpoint before the next endpoint is polled.", kind="int"),
    Param("attitude_hz", "LNK_ATT_HZ", 50.0, 0.0, 1000.0, "Hz",
          "ATTITUDE rate asked of the flight controller (MAV_CMD_SET_MESSAGE_INTERVAL) when it is found: the "
          "controller runs once per ATTITUDE and the presets were designed at 50 Hz. 0 = ask nothing."),
    Param("telemetry_hz", "LNK_TLM_HZ", 4.0, 0.0, 50.0, "Hz",
          "VFR_HUD and SYS_STATUS rate asked of the flight controller (relayed to ground stations). 0 = ask "
          "nothing."),
    Param("position_hz", "LNK_POS_HZ", 10.0, 0.0, 50.0, "Hz",
          "GLOBAL_POSITION_INT rate asked of the flight controller: the navigator's position fix (missions, RTL, "
          "GUIDED; dead-reckoned to each ATTITUDE in between), also relayed to ground stations. 0 = ask nothing."),
    Param("rate_min_share", "LNK_RATE_MIN", 0.8, 0.05, 1.0, "-",
          "Warn when ATTITUDE arrives at less than this share of LNK_ATT_HZ (checked every second over the last "
          "second of vehicle time, first 1.25 s after the vehicle is found)."),
    Param("follow_fc", "LNK_FOLLOW", False, None, None, "-",
          "Follow the flight controller's mode and arming (its HEARTBEAT) when they change: its MANUAL, HOLD or "
          "AUTO becomes ours, any other mode of its own MANUAL (it steers); its arming ours.", kind="bool"),
    Param("max_peers", "LNK_MAX_PEERS", 1, 1, 16, "-",
          "UDP: addresses the vehicle link talks to, each learned from a valid frame of LNK_TGT_SYS/"
          "LNK_TGT_COMP; while they are live, datagrams from anywhere else are dropped unread and never "
          "answered.", kind="int"),
    Param("cmd_rate_max_hz", "LNK_CMD_HZ", 50.0, 1.0, 1000.0, "Hz",
          "Most rudder commands per second of vehicle time (ATTITUDE time_boot_ms) sent to the flight "
          "controller, whatever the ATTITUDE rate; set it at or above the control rate."),
], doc="The MAVLink link of the autopilot service to the flight controller (or the simulator).")

ACTUATOR_PARAMS = ParamTable("actuator", [
    Param("path", "ACT_PATH", "do_set_servo", None, None, "-",
          "How the rudder is commanded: COMMAND_LONG MAV_CMD_DO_SET_SERVO (PWM as a float, answered by "
          "COMMAND_ACK) or RC_CHANNELS_OVERRIDE (integer microseconds, no answer).",
          kind="choice", choices=("do_set_servo", "rc_override")),
    Param("release_on_exit", "ACT_RELEASE", True, None, None, "-",
          "On shutdown send the neutral PWM (do_set_servo) or release the channel (rc_override).", kind="bool"),
], doc="The actuator path of the rudder command.")

SERVO_PARAMS = ParamTable("servo", [
    Param("channel", "SERVO_CH", 1, 1, 16, "-",
          "Servo output (DO_SET_SERVO instance) or RC channel (RC_CHANNELS_OVERRIDE) of the rudder.", kind="int"),
    Param("pwm_min_us", "SERVO_PWM_MIN", 1100, 500, 2500, "us",
          "PWM at full rudder to the negative side (ArduPilot SERVOn_MIN).", kind="int"),
    Param("pwm_trim_us", "SERVO_PWM_TRIM", 1500, 500, 2500, "us",
          "PWM at neutral rudder (ArduPilot SERVOn_TRIM).", kind="int"),
    Param("pwm_max_us", "SERVO_PWM_MAX", 1900, 500, 2500, "us",
          "PWM at full rudder to the positive side (ArduPilot SERVOn_MAX).", kind="int"),
    deg("angle_max_deg", "SERVO_ANG_MAX", 35.0, 1.0, 90.0, "deg",
        "Rudder angle reached at pwm_max_us (and its negative at pwm_min_us); Section 2.1: 35 deg."),
    Param("reversed", "SERVO_REV", False, None, None, "-",
          "Positive rudder angle is the low-PWM side (ArduPilot SERVOn_REVERSED).", kind="bool"),
], doc="The rudder servo: which channel and how PWM maps to the rudder angle (shared by the service and "
       "the simulated vehicle).")

AUTOPILOT_PARAMS = ParamTable("autopilot", [
    Param("start_mode", "AP_MODE", "AUTO", None, None, "-",
          "Mode at start: " + "; ".join(f"{m.name} ({m.doc})" for m in MODES) + ".",
          kind="choice", choices=MODE_NAMES),
    Param("start_armed", "AP_ARMED", True, None, None, "-",
          "Armed at start (a disarmed autopilot sends no rudder command).", kind="bool"),
    deg("target_course_deg", "AP_TARGET", 10.0, -360.0, 360.0, "deg",
        "Target course in AUTO at start; setting it sets the target at once (MAV_CMD_CONDITION_YAW sets the "
        "target too, without changing this parameter)."),
], doc="Autopilot state at start; a ground station changes mode, arming and target at run time "
       "(docs/ground-station.md).")

SERVICE_TABLES = (LINK_PARAMS, ACTUATOR_PARAMS, SERVO_PARAMS, AUTOPILOT_PARAMS, FAILSAFE_PARAMS, GCS_PARAMS)
SERVICE_TABLES += (VETTING_PARAMS, CHATTER_PARAMS)  # the ATTITUDE vetting and the chatter report (issue 12)
SERVICE_TABLES += (MANOEUVRE_PARAMS,)
SERVICE_TABLES += (MISSION_PARAMS, GUIDANCE_PARAMS)  # missions and path following (issue 14)
SERVICE_TABLES += (TURN_PARAMS,)  # course changes on a turn the hull can make (issue 15)
SERVICE_TABLES += (DAMPER_PARAMS,)  # the yaw damper: the hull's damping as the presets' hull's (issue 15)


class ServoMap:
    """PWM [us] <-> rudder angle [rad] of one validated ``servo`` parameter set."""

    __slots__ = ("channel", "lo", "trim", "hi", "angle_max_rad", "sign")

    def __init__(self, ps: ParamSet, source: str = "servo") -> None:
        if ps.table is not SERVO_PARAMS:
            raise TypeError("ServoMap needs servo parameters")
        if not ps.pwm_min_us < ps.pwm_trim_us < ps.pwm_max_us:
            raise ConfigError(f"{source}: pwm_min_us = {ps.pwm_min_us}, pwm_trim_us = {ps.pwm_trim_us}, "
                              f"pwm_max_us = {ps.pwm_max_us}: expected pwm_min_us < pwm_trim_us < pwm_max_us")
        self.channel = ps.channel
        self.lo, self.trim, self.hi = float(ps.pwm_min_us), float(ps.pwm_trim_us), float(ps.pwm_max_us)
        self.angle_max_rad = ps.angle_max_rad
        self.sign = -1.0 if ps.reversed else 1.0

    def to_pwm(self, rudder_rad: float) -> float:
        """Rudder angle -> PWM (a float; clamped to the servo's range)."""
        a = self.sign * rudder_rad / self.angle_max_rad
        if a != a:
            a = 0.0
        a = max(-1.0, min(1.0, a))
        return self.trim + a * ((self.hi - self.trim) if a >= 0.0 else (self.trim - self.lo))

    def to_rudder(self, pwm_us: float) -> float:
        """PWM -> rudder angle [rad]; the caller checks ``in_range`` first."""
        d = pwm_us - self.trim
        a = d / (self.hi - self.trim) if d >= 0.0 else d / (self.trim - self.lo)
        return self.sign * a * self.angle_max_rad

    def in_range(self, pwm_us: float) -> bool:
        return math.isfinite(pwm_us) and self.lo <= pwm_us <= self.hi

    def allowed(self) -> str:
        return f"a PWM in [{self.lo:g}, {self.hi:g}] us"


def parse_set(items: list[str], tables: dict[str, ParamTable], what: str = "--set") -> dict[str, dict]:
    """``KEY=VALUE`` or ``TABLE.KEY=VALUE`` (YAML values) -> {table: {key: value}}; one line when bad."""
    out: dict[str, dict] = {name: {} for name in tables}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise UsageError(f"{what} {item!r}: expected KEY=VALUE")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        if "." in key:
            tname, _, k = key.partition(".")
            names = [tname] if tname in tables and k in tables[tname].by_key else []
            key = k
        else:
            names = [n for n, t in tables.items() if key in t.by_key]
        if not names:
            allowed = ", ".join(k for t in tables.values() for k in t.by_key)
            raise UsageError(f"{what} {item!r}: unknown key {key!r}; allowed: {allowed}")
        out[names[0]][key] = value
    return out
