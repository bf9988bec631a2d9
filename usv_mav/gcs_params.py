"""Parameters of the ground-station interface and the controller choice, each declared once.

``GCS_PARAMS`` sets how the service talks to ground stations (parameter-list pacing, telemetry rates, how
long a silent ground station keeps getting telemetry). ``CONTROL_PARAMS`` holds ``CTRL_TYPE``, the controller
kind that runs: setting it over MAVLink switches the controller at once (the new one starts from the next
ATTITUDE, with the gains of its own table, which the store always holds for every kind).

The GCS link itself (its URL, the signing key file and the signing-state file) is configuration, not a
parameter: see ``gcs_url``, ``gcs_key_file`` and ``gcs_sign_state_file`` in the service config and
docs/ground-station.md.
"""

from __future__ import annotations

from .control import CONTROLLERS
from .params import Param, ParamSet, ParamTable

GCS_PARAMS = ParamTable("gcs", [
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

GCS_TABLES = (GCS_PARAMS, CONTROL_PARAMS)

# The preset whose values fill a controller kind's table when the configured preset is of another kind.
DEFAULT_PRESET_OF_KIND = {"vbac": "vbac", "pid": "pid-tuned", "adrc": "adrc", "cascade": "cascade"}


def controller_paramsets(preset, gains_scenario: str | None, fallback=None) -> list[ParamSet]:
    """One parameter set per controller kind, in kind order: the configured preset's for its kind, the
    fallback preset's for its kind, the bundled default preset's (or the declared defaults) for the others."""
    from . import config as cfgmod
    from .errors import ConfigError

    out = []
    for kind in CONTROLLERS.names():
        cls = CONTROLLERS.get(kind)
        if kind == preset.kind:
            out.append(preset.params)
        elif fallback is not None and kind == fallback.kind:
            out.append(fallback.params)
        else:
            name = DEFAULT_PRESET_OF_KIND.get(kind)
            ps = None
            if name is not None:
                try:
                    p = cfgmod.load_preset(name, gains_scenario)
                    ps = p.params if p.kind == kind else None
                except ConfigError:
                    ps = None
            out.append(ps if ps is not None else cls.TABLE.parse({}, f"<{kind} defaults>"))
    return out
