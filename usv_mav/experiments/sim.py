"""In-process closed loop: the autopilot core and the simulated boat in one process, no sockets (the fast path).

The boat is stepped one control period at a time with the rudder held, exactly as the MAVLink SITL does in
lockstep, so the in-process and over-UDP runs of a scenario agree. The rudder comes from the same
:class:`~usv_mav.autopilot.core.Autopilot` the daemon runs (modes, arming, input validation, stale-data
failsafe, controller fallback), fed with the boat's measurements instead of ATTITUDE messages: only the
transport is replaced. The vehicle's ``time_boot_ms`` is the simulated time, and so is the receiver's clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_vehicle.env import CourseEnv
from sim_vehicle.scenario import Scenario

from ..autopilot.core import Autopilot, build_store
from ..autopilot.presets import Preset
from ..autopilot.tables import SERVICE_TABLES
from ..common.errors import UsageError
from ..common.params import ParamSet
from ..common.units import RAD_TO_DEG, deg_to_rad, edge_name, rad_to_deg, to_edge, wrap_pi
from ..control import Controller
from . import fastsim, imo, metrics

# Compiled runs that handed over to the plain path because the autopilot took a decision other than passing
# the measurement to the controller (see usv_mav.experiments.fastsim), in this process.
FALLBACKS = {"runs": 0}


@dataclass
class RunResult:
    scenario: str
    controller: str
    trace: dict[str, np.ndarray]
    summary: dict

    def row(self) -> dict:
        return {"scenario": self.scenario, "controller": self.controller, **self.summary}


class TraceRecorder:
    """Collects one row per control step: truth from the plant, command and signals from the controller."""

    def __init__(self) -> None:
        self.rows: list[dict[str, float]] = []

    def add(self, row: dict[str, float]) -> None:
        self.rows.append(row)

    def arrays(self) -> dict[str, np.ndarray]:
        keys = list(self.rows[0]) if self.rows else []
        nan = float("nan")
        return {k: np.array([r.get(k, nan) for r in self.rows], dtype=float) for k in keys}


def trace_row(info: dict, target_rad: float, rudder_cmd_rad: float, signals: dict[str, float]) -> dict:
    """One row at the edge (degrees): the plant's truth, the command, the controller's signals."""
    row = {
        "t_s": info["t_s"],
        "course_deg": rad_to_deg(info["course_rad"]),
        "target_deg": rad_to_deg(target_rad),
        "error_deg": rad_to_deg(wrap_pi(info["course_rad"] - target_rad)),
        "yaw_rate_deg_s": rad_to_deg(info["yaw_rate_rad_s"]),
        "rudder_cmd_deg": rad_to_deg(rudder_cmd_rad),
        "rudder_deg": rad_to_deg(info["rudder_rad"]),
        "d_deg_s2": rad_to_deg(info["d_rad_s2"]),
        "lumped_d_deg_s2": rad_to_deg(info["lumped_d_rad_s2"]),
    }
    for name, value in signals.items():
        row["sig_" + edge_name(name)] = to_edge(name, value)
    return row


def finish(scenario: Scenario, controller_name: str, rec: TraceRecorder) -> RunResult:
    return _result(scenario, controller_name, rec.arrays())


def finish_arrays(scenario: Scenario, controller_name: str, rows: np.ndarray, signal_names, target_rad: float
                  ) -> RunResult:
    """``finish`` for a compiled run: rows of (t, x1, wrap(x1 - target), x2, rudder_cmd, rudder, d, lumped_d,
    signals...) in internal units, converted to the edge exactly as ``trace_row`` does, value by value."""
    r2d = RAD_TO_DEG
    n = rows.shape[0]
    tr = {"t_s": rows[:, 0].copy(), "course_deg": rows[:, 1] * r2d,
          "target_deg": np.full(n, rad_to_deg(target_rad)), "error_deg": rows[:, 2] * r2d,
          "yaw_rate_deg_s": rows[:, 3] * r2d, "rudder_cmd_deg": rows[:, 4] * r2d, "rudder_deg": rows[:, 5] * r2d,
          "d_deg_s2": rows[:, 6] * r2d, "lumped_d_deg_s2": rows[:, 7] * r2d}
    for j, name in enumerate(signal_names):
        col = rows[:, 8 + j]
        tr["sig_" + edge_name(name)] = col * r2d if to_edge(name, 1.0) != 1.0 else col.copy()
    return _result(scenario, controller_name, tr)


def _result(scenario: Scenario, controller_name: str, tr: dict[str, np.ndarray]) -> RunResult:
    """The summary of a run, scored against the target in effect at each sample (``target_deg`` of the trace:
    constant in a scenario run, changed by a ground station in the SITL); overshoot and steady error are the
    last step's."""
    run = scenario.run
    t, course = tr["t_s"], tr["course_deg"]
    steps = metrics.target_segments(t, tr["target_deg"])
    last = steps[-1]
    if len(steps) == 1:
        initial, target = rad_to_deg(run.initial_course_rad), last["target_deg"]
    else:  # the course when the target changed, and the target the boat turns to (the shortest way)
        initial = float(np.interp(last["t_s"], t, course))
        target = initial + rad_to_deg(wrap_pi(deg_to_rad(last["target_deg"] - initial)))
    summary = metrics.summarize(
        t, tr["error_deg"], course, tr["rudder_cmd_deg"], tr["rudder_deg"], target, initial,
        rad_to_deg(scenario.vehicle.rudder_max_rad), rad_to_deg(scenario.plant.rudder_rate_max_rad_s),
        settle_from_s=last["t_s"])
    if len(steps) > 1:
        ends = [s["t_s"] for s in steps[1:]] + [float(t[-1])]
        summary["target_changes"] = [{**s, "itae_deg_s2": metrics.step_itae_deg_s2(t, tr["error_deg"], s["t_s"], e)}
                                     for s, e in zip(steps, ends)]
    m = scenario.manoeuvre
    if m is not None:  # a commissioning manoeuvre: the IMO figures against MSC.137(76)
        hull = scenario.hull
        order_deg = rad_to_deg(min(m.rudder_rad, scenario.vehicle.rudder_max_rad))
        i0 = 0
        if m.small_rudder_rad > 0:  # the zig-zag starts after its small-amplitude steps
            big = np.flatnonzero(np.abs(tr["rudder_cmd_deg"]) >= order_deg - 1e-6)
            i0 = int(big[0]) if big.size else 0
        summary["imo"] = imo.summary(m.kind, tr["t_s"][i0:], tr["course_deg"][i0:], tr["rudder_cmd_deg"][i0:],
                                     order_deg, rad_to_deg(m.heading_rad), hull.length_m, hull.speed_m_s)
    return RunResult(scenario.name, controller_name, tr, summary)


def make_autopilot(scenario: Scenario, preset: Preset, controller: Controller | None = None,
                   nominal: ParamSet | None = None, service: dict[str, dict] | None = None) -> Autopilot:
    """The autopilot core as the daemon builds it (bundled defaults for every service table, with ``service``'s
    values, {table name: {key: edge value}}, on top), armed in AUTO on the scenario's target course (or in
    MANOEUVRE for a scenario with a manoeuvre), told ``nominal`` as its vehicle model (default: the boat the
    scenario says it believes in, ``Scenario.controller_vehicle``)."""
    service = service or {}
    unknown = set(service) - {t.name for t in SERVICE_TABLES}
    if unknown:
        raise UsageError(f"service tables {sorted(unknown)}: expected some of {[t.name for t in SERVICE_TABLES]}")
    sets = [t.parse(service.get(t.name), f"<{t.name}>") for t in SERVICE_TABLES]
    ap = Autopilot(build_store(preset, scenario.controller_vehicle() if nominal is None else nominal,
                               service_sets=sets), preset)
    if controller is not None:
        ap.controller = controller
    ap.set_mode("AUTO")
    ap.set_armed(True)
    ap.set_target_course(scenario.run.target_course_rad, report=False)
    if scenario.manoeuvre is not None:
        ap.start_manoeuvre(**scenario.manoeuvre.edge)
    return ap


class AutopilotIntervened(ValueError):
    """A compiled run reached a decision of the autopilot core other than "pass the measurement on" (a
    dropped measurement, a controller fault with its reset) and the caller asked not to replay it."""


def run_inprocess(scenario: Scenario, preset: Preset, controller: Controller | None = None,
                  compiled: bool | None = None, nominal: ParamSet | None = None,
                  replay: bool = True, service: dict[str, dict] | None = None) -> RunResult:
    """Run ``scenario`` with ``preset`` (or an already built ``controller``) for the scenario's duration (a
    manoeuvre scenario: until the manoeuvre ends), the controller told ``nominal`` (see ``make_autopilot``).

    ``compiled``: None (default) runs the loop through usv_mav.experiments.fastsim when numba is installed
    and the controller and disturbance kinds have kernels (the same kernels and decisions, the same numbers);
    False forces the plain Python loop (the daemon's code path); True requires the compiled one (an error
    when numba is missing or a kind has no kernels). A compiled run that reaches a decision of the autopilot
    other than "pass the measurement to the controller" is re-run here on the plain path (``replay``), or
    raises :class:`AutopilotIntervened` (``replay=False``: the tuner counts such a run as a blow-up); every
    manoeuvre scenario runs on the plain path (the manoeuvre is a mode of the autopilot core); the
    course-change reference (``service`` TRN_RATE > 0) and the yaw damper are compiled.
    """
    run = scenario.run
    if run.duration_s <= 0:
        raise ValueError("an in-process run needs a positive duration_s")
    step_s = 1.0 / run.control_rate_hz
    n = int(round(run.duration_s / step_s))
    if compiled is not False and scenario.manoeuvre is None:
        env, ap, obs, info = _setup(scenario, preset, controller, step_s, nominal, service)
        ok = fastsim.available() and fastsim.supports(ap.controller, env.disturbance)
        if compiled and not ok:
            raise UsageError("compiled in-process run: numba is not installed (pip install 'usv-autopilot[fast]') "
                             f"or {ap.ctrl_kind}/{type(env.disturbance).__name__} has no kernels")
        if ok:
            done = fastsim.run(env, obs, ap, n)
            if done is not None:
                rows, names = done
                return finish_arrays(scenario, preset.name, rows, names, ap.target_course_rad)
            if not replay:
                raise AutopilotIntervened("the autopilot intervened (dropped measurement or controller fault)")
            FALLBACKS["runs"] += 1
    env, ap, obs, info = _setup(scenario, preset, controller, step_s, nominal, service)
    rec = TraceRecorder()
    rudder = 0.0
    for _ in range(n):
        reason, cmd = ap.attitude(obs.t_s, obs.t_s, wrap_pi(obs.course_rad), obs.yaw_rate_rad_s)
        if reason is None:  # a rejected measurement leaves the servo where it was, as on the boat
            rudder = 0.0 if cmd is None else cmd  # released (MANUAL, disarmed): neutral
        if ap.check_stale(obs.t_s) or ap.attitude_stale:
            rudder = 0.0
        rec.add(trace_row(info, ap.target_course_rad, rudder, ap.last_signals))
        if ap.manoeuvre is not None and ap.manoeuvre.done:
            break  # a manoeuvre scenario ends with its manoeuvre
        obs, info = env.step(rudder)
    rec.add(trace_row(info, ap.target_course_rad, env.rudder_cmd_rad, ap.last_signals))
    return finish(scenario, preset.name, rec)


def _setup(scenario: Scenario, preset: Preset, controller: Controller | None, step_s: float,
           nominal: ParamSet | None = None, service: dict[str, dict] | None = None):
    """A fresh boat and autopilot core for one run: (env, autopilot, first observation, first info)."""
    run = scenario.run
    env = CourseEnv(scenario.vehicle, scenario.plant, scenario.make_disturbance(), step_s)
    ap = make_autopilot(scenario, preset, controller, nominal, service)
    ap.controller.reset()
    obs, info = env.reset(seed=run.seed, course_rad=run.initial_course_rad)
    return env, ap, obs, info
