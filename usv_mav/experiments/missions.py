"""Missions on the simulated boat: in process (the autopilot core, its navigator and guidance, and the boat in
one process) or over MAVLink (the SITL's two processes); cross-track metrics from the boat's truth; the x-y
track plot against the planned path and the cross-track error over time.

The in-process loop feeds the core exactly what the daemon gets on the boat: the simulated boat's fix
(:func:`sim_vehicle.gps.fix_of`, MAVLink's integers) at ``motion.gps_rate_hz`` just before the ATTITUDE of
the same period, then the attitude; a speed the navigator asks for goes to the boat before it steps (as
DO_CHANGE_SPEED does over UDP). So the in-process and lockstep SITL runs of a plan agree.

The metrics are computed from the truth (the boat's North/East), against the legs the mission really
followed: they are rebuilt by replaying the plan with the waypoints the autopilot reported reached, in
order (:func:`followed_legs`), which gives the same legs whatever process ran the autopilot.
"""

from __future__ import annotations

import argparse
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim_vehicle.env import CourseEnv
from sim_vehicle.gps import fix_of
from sim_vehicle.scenario import Scenario, load_scenario

from ..autopilot.mission import MISSION_PARAMS, MissionRun, Plan
from ..autopilot.presets import Preset
from ..common.configfiles import configs_dir
from ..common.errors import ConfigError, UsageError
from ..common.fileio import atomic_write_bytes, write_json
from ..common.units import rad_to_deg, wrap_2pi, wrap_pi
from ..guidance import GUIDANCE_PARAMS
from ..guidance.geo import e7_to_rad, llh_to_flat_m
from ..guidance.switching import track_errors_m
from ..mavlink.plan import PlanFile, decode_plan, load_plan_file
from . import metrics, sitl
from .compare import load_spec
from .report import plot_run, write_csv
from .sim import RunResult, TraceRecorder, make_autopilot, trace_row

STOP_AFTER_S = 10.0        # an in-process run goes on this long after the plan is complete
STEADY_SHARE = 0.3         # the steady part of a leg: its last 30 % (at least STEADY_MIN_S) ...
STEADY_MIN_S = 30.0
LIMIT_CYCLE_MIN_LEG_S = 80.0  # ... and a leg this long gets the calm-water limit-cycle check on its last 40 s,
LIMIT_CYCLE_RUDDER_P2P_DEG = 1.0   # counted when the rudder swings at least this peak-to-peak ...
LIMIT_CYCLE_ERROR_P2P_DEG = 0.5    # ... or the course error to the reference this much


@dataclass
class LegSpan:
    """A leg the mission followed, North-East of home, and when: [t0, t1) (t1 = inf: not finished)."""

    seq: int
    n0_m: float
    e0_m: float
    n1_m: float
    e1_m: float
    t0_s: float
    t1_s: float
    radius_m: float = 0.0  # the end waypoint's acceptance radius (its own, or WP_RADIUS)

    @property
    def pi_p(self) -> float:
        return math.atan2(self.e1_m - self.e0_m, self.n1_m - self.n0_m)


@dataclass
class MissionResult(RunResult):
    legs: list[LegSpan] = field(default_factory=list)
    waypoints_ne: list[tuple[float, float, float]] = field(default_factory=list)  # (n, e, radius) per NAV item


def with_plan_home(scenario: Scenario, pf: PlanFile) -> Scenario:
    """The scenario with the boat starting at the plan's home (when the file names one)."""
    if pf.home_deg is None:
        return scenario
    return scenario.with_motion(pf.source, home_lat_deg=pf.home_deg[0], home_lon_deg=pf.home_deg[1])


def set_guidance(store, guidance: dict | None) -> None:
    """Guidance parameters (edge keys of the ``guidance`` table, e.g. ``{"kind": "los"}``) into the store."""
    for key, value in (guidance or {}).items():
        ps = store.paramset("guidance")
        if key not in ps.table.by_key:
            raise UsageError(f"guidance {key!r}: unknown; expected one of {', '.join(ps.table.by_key)}")
        p = ps.table.by_key[key]
        store.set_edge(p.mav, p.check(value, f"guidance.{key}"), persist=False)


def run_mission_inprocess(scenario: Scenario, preset: Preset, pf: PlanFile, guidance: dict | None = None,
                          mission: dict | None = None) -> MissionResult:
    """Run the plan in AUTO until it is complete (and STOP_AFTER_S more) or the scenario's duration ends."""
    scenario = with_plan_home(scenario, pf)
    run, motion = scenario.run, scenario.motion
    if run.duration_s <= 0:
        raise UsageError("--duration = 0: an in-process run needs a positive duration")
    step_s = 1.0 / run.control_rate_hz
    env = CourseEnv(scenario.vehicle, scenario.plant, scenario.make_disturbance(), step_s, motion)
    ap = make_autopilot(scenario, preset)
    set_guidance(ap.params, guidance)
    for key, value in (mission or {}).items():
        p = ap.params.paramset("mission").table.by_key[key]
        ap.params.set_edge(p.mav, value, persist=False)
    plan = decode_plan(pf.items)
    ap.nav.set_plan(plan)
    ap.controller.reset()
    obs, info = env.reset(seed=run.seed, course_rad=run.initial_course_rad)
    n_pos = max(1, int(round(run.control_rate_hz / motion.gps_rate_hz)))
    n = int(round(run.duration_s / step_s))
    rec = TraceRecorder()
    rudder = 0.0
    done_at = None
    speed_refused = 0
    for k in range(n):
        t_ms = int(round(obs.t_s * 1000.0))
        if k % n_pos == 0:
            f = fix_of(env, t_ms, obs.course_rad)
            ap.position(t_ms * 1e-3, e7_to_rad(f.lat_e7), e7_to_rad(f.lon_e7), f.vn_cm_s / 100.0, f.ve_cm_s / 100.0)
        reason, cmd = ap.attitude(obs.t_s, obs.t_s, wrap_pi(obs.course_rad), obs.yaw_rate_rad_s)
        while ap.nav.speed_requests:
            try:
                env.command_speed(ap.nav.speed_requests.popleft())
            except ConfigError:
                speed_refused += 1
        if reason is None:
            rudder = 0.0 if cmd is None else cmd
        if ap.check_stale(obs.t_s) or ap.attitude_stale:
            rudder = 0.0
        rec.add(mission_row(info, ap, rudder))
        if done_at is None and ap.nav.state == "complete":
            done_at = obs.t_s
        if done_at is not None and obs.t_s >= done_at + STOP_AFTER_S:
            break
        obs, info = env.step(rudder)
    else:
        rec.add(mission_row(info, ap, env.rudder_cmd_rad))
    home = ap.nav.home
    return finish_mission(scenario, preset.name, rec.arrays(), plan, home, ap.nav.reached_log,
                          ap.nav.state == "complete", {"speed_commands_refused": speed_refused,
                                                       "guidance": ap.params.paramset("guidance").kind})


def mission_row(info: dict, ap, rudder_rad: float) -> dict:
    target = ap.last_target_rad if ap.last_target_rad is not None else ap.target_course_rad
    row = trace_row(info, target, rudder_rad, ap.last_signals)
    row.update(course_deg=rad_to_deg(wrap_2pi(info["course_rad"])), target_deg=rad_to_deg(wrap_2pi(target)),
               north_m=info["north_m"], east_m=info["east_m"], speed_m_s=info["speed_m_s"])
    return row


# -- the legs followed, and the metrics ----------------------------------------------------------------------
def followed_legs(plan: Plan, home: tuple[float, float], start: tuple[float, float],
                  reached: list[tuple[int, float]], wp_radius_m: float | None = None) -> list[LegSpan]:
    """Replay the plan from ``start`` (lat, lon) with the reached waypoints, in order: the legs the mission
    followed (North-East of ``home``), each with the time it began and ended and its end's acceptance radius
    (the item's, or ``wp_radius_m``, default WP_RADIUS's default)."""
    if wp_radius_m is None:
        wp_radius_m = MISSION_PARAMS.by_key["wp_radius_m"].default
    run = MissionRun(plan)
    run.start(start)
    legs = []
    t0 = 0.0
    h = home

    def ne(p):
        return llh_to_flat_m(p[0], p[1], h[0], h[1])

    for seq, t in reached:
        target = run.target(home)
        if target is None or run.current != seq:
            raise ValueError(f"the reached waypoints do not replay: {seq} reached while {run.current} is current")
        (n0, e0), (n1, e1) = ne(run.origin), ne(target)
        legs.append(LegSpan(seq, n0, e0, n1, e1, t0, t, run.radius_m(wp_radius_m)))
        run.reached(home)
        t0 = t
    target = run.target(home)
    if target is not None:
        (n0, e0), (n1, e1) = ne(run.origin), ne(target)
        legs.append(LegSpan(run.current, n0, e0, n1, e1, t0, math.inf, run.radius_m(wp_radius_m)))
    return legs


def cross_track(trace: dict, legs: list[LegSpan]) -> np.ndarray:
    """The true cross-track error [m] of every sample against the leg followed then (NaN after the plan)."""
    t, n, e = trace["t_s"], trace["north_m"], trace["east_m"]
    out = np.full(t.shape, np.nan)
    for leg in legs:
        sel = (t >= leg.t0_s) & (t < leg.t1_s)
        for i in np.nonzero(sel)[0]:
            out[i] = track_errors_m(n[i], e[i], leg.n0_m, leg.e0_m, leg.pi_p)[1]
    return out


def leg_figures(t: np.ndarray, xte: np.ndarray, err_deg: np.ndarray, rudder_deg: np.ndarray, leg: LegSpan,
                t_end: float, north_m: np.ndarray | None = None, east_m: np.ndarray | None = None) -> dict:
    """A leg's cross-track figures: for a leg whose end was reached (and the track given), the boat's closest
    approach to that waypoint from the leg's start on (``closest_m``; the acceptance circle switches to the next
    leg on its edge, and the boat may come closer after) and whether it stayed outside the circle while the leg
    was followed (``missed``: reached by passing the perpendicular, not by the circle); RMS, max, the steady error (max abs over its last STEADY_SHARE, at least
    STEADY_MIN_S), and on a leg of LIMIT_CYCLE_MIN_LEG_S or more the limit-cycle check of
    metrics.is_limit_cycle (a sustained oscillation of the rudder or of the course error to the reference) on
    its last 40 s; it is the calm-water criterion, so it means what it says in a scenario with no yaw
    disturbance and no sensor noise (the mission scenarios but mission-realistic). On a mission one noise is
    left: the course reference moves by up to 0.03 deg at each position fix (MAVLink's 1e-7 deg and 1 cm/s),
    and a high-gain controller follows it with a rudder wiggle of a tenth of a degree, which the criterion's
    1 deg of travel in 40 s counts. So a leg limit-cycles when the criterion holds and the swing is one that
    matters: the rudder at least 1 deg peak-to-peak, or the course error 0.5 deg (both reported)."""
    t1 = min(leg.t1_s, t_end)
    sel = (t >= leg.t0_s) & (t < t1) & np.isfinite(xte)
    dur = t1 - leg.t0_s
    out = {"seq": leg.seq, "duration_s": dur, "length_m": math.hypot(leg.n1_m - leg.n0_m, leg.e1_m - leg.e0_m)}
    if north_m is not None and math.isfinite(leg.t1_s):
        after = t >= leg.t0_s
        span = after & (t <= leg.t1_s)  # the sample the waypoint was reached at, too
        if np.any(span):
            d = np.hypot(north_m[after] - leg.n1_m, east_m[after] - leg.e1_m)
            d_leg = float(np.min(d[:int(np.count_nonzero(span))]))
            out.update(closest_m=float(np.min(d)), missed=bool(d_leg > leg.radius_m))
    if not np.any(sel):
        return out
    x = xte[sel]
    steady = sel & (t >= t1 - max(STEADY_SHARE * dur, min(STEADY_MIN_S, dur)))
    out.update(rms_xte_m=float(np.sqrt(np.mean(x ** 2))), max_xte_m=float(np.max(np.abs(x))),
               steady_xte_m=float(np.max(np.abs(xte[steady]))), steady_mean_xte_m=float(np.mean(xte[steady])))
    if dur >= LIMIT_CYCLE_MIN_LEG_S:
        tail = metrics.tail_oscillation(t[sel], err_deg[sel], rudder_deg[sel])
        last = sel & (t >= t[sel][-1] - metrics.TAIL_WINDOW_S)
        rudder_p2p, err_p2p = float(np.ptp(rudder_deg[last])), tail["tail_error_p2p_deg"]
        out["criterion"] = metrics.is_limit_cycle(tail)
        out["limit_cycle"] = out["criterion"] and (rudder_p2p >= LIMIT_CYCLE_RUDDER_P2P_DEG
                                                   or err_p2p >= LIMIT_CYCLE_ERROR_P2P_DEG)
        out.update(tail_rudder_tv_deg=tail["tail_rudder_tv_deg"], tail_rudder_p2p_deg=rudder_p2p,
                   tail_error_p2p_deg=err_p2p)
    return out


def is_calm(scenario: Scenario) -> bool:
    """No yaw disturbance and no sensor noise: where the calm-water limit-cycle criterion means what it says."""
    p = scenario.plant
    return (scenario.disturbance_spec or {}).get("kind", "none") == "none" and p.heading_noise_rad == 0 \
        and p.yaw_rate_noise_rad_s == 0


def mission_summary(trace: dict, legs: list[LegSpan], reached: list, completed: bool, n_nav: int,
                    calm: bool = True) -> dict:
    t = trace["t_s"]
    xte = trace["xte_m"]
    t_done = reached[-1][1] if completed and reached else None
    t_end = t_done if t_done is not None else float(t[-1])
    during = (t <= t_end) & np.isfinite(xte)
    rud = trace["rudder_deg"]
    upto = t <= t_end
    per_leg = [leg_figures(t, xte, trace["error_deg"], rud, leg, t_end, trace.get("north_m"), trace.get("east_m"))
               for leg in legs]
    lc = [f["seq"] for f in per_leg if f.get("limit_cycle")]
    if not calm:  # noise and waves keep the rudder busy: the calm criterion does not apply (run the calm twin)
        for f in per_leg:
            if "limit_cycle" in f:
                f["limit_cycle"] = None
    return {"completed": completed, "time_to_complete_s": t_done, "waypoints_reached": len(reached),
            "nav_items": n_nav, "rms_xte_m": float(np.sqrt(np.mean(xte[during] ** 2))) if np.any(during) else None,
            "max_xte_m": float(np.max(np.abs(xte[during]))) if np.any(during) else None,
            "first_leg_steady_xte_m": next((f.get("steady_xte_m") for f in per_leg if f["duration_s"] > 0), None),
            "max_tail_rudder_p2p_deg": max((f["tail_rudder_p2p_deg"] for f in per_leg if "tail_rudder_p2p_deg" in f),
                                           default=None),
            "rudder_tv_deg": float(np.sum(np.abs(np.diff(rud[upto])))),
            "waypoints_missed": sum(1 for f in per_leg if f.get("missed")),
            "max_closest_m": max((f["closest_m"] for f in per_leg if "closest_m" in f), default=None),
            "limit_cycle": bool(lc) if calm else None, "limit_cycle_legs": lc if calm else [], "legs": per_leg,
            "duration_s": float(t[-1] - t[0]),
            "reached": [[int(s), float(x)] for s, x in reached]}


def finish_mission(scenario: Scenario, controller: str, trace: dict, plan: Plan, home, reached: list,
                   completed: bool, extra: dict | None = None) -> MissionResult:
    if home is None:
        raise UsageError("the run had no position fix: no home, nothing to measure")
    m = scenario.motion
    start = (m.home_lat_rad, m.home_lon_rad)  # the boat starts at home, where AUTO begins the plan
    legs = followed_legs(plan, home, start, reached)
    trace = dict(trace)
    trace["xte_m"] = cross_track(trace, legs)
    summary = mission_summary(trace, legs, reached, completed, plan.nav_count, is_calm(scenario))
    summary.update(extra or {})
    wps = []
    for s in plan.steps:
        if s.nav and hasattr(s, "lat_rad"):
            n, e = llh_to_flat_m(s.lat_rad, s.lon_rad, home[0], home[1])
            wps.append((n, e, s.radius_m))
    res = MissionResult(scenario.name, controller, trace, summary, legs=legs, waypoints_ne=wps)
    return res


# -- output ------------------------------------------------------------------------------------------------
def plot_mission(result: MissionResult, out_dir: Path, wp_radius_m: float) -> list[Path]:
    """track.png (East-North, metres from home: the boat's track over the planned legs, waypoints with their
    acceptance circles) and xte.png (cross-track error over time, waypoints reached marked)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr, s = result.trace, result.summary
    paths = []
    fig, ax = plt.subplots(figsize=(7, 7), dpi=100)
    for i, leg in enumerate(result.legs):
        ax.plot([leg.e0_m, leg.e1_m], [leg.n0_m, leg.n1_m], "k--", lw=1, label="planned legs" if i == 0 else None)
    for n, e, r in result.waypoints_ne:
        ax.add_patch(plt.Circle((e, n), r if r > 0 else wp_radius_m, fill=False, color="0.5", lw=0.8))
    ax.plot(tr["east_m"], tr["north_m"], lw=1.2, label=f"track ({result.controller}, {s.get('guidance', '')})")
    ax.plot([0.0], [0.0], "k^", label="home")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_title(f"{result.scenario}: RMS cross-track {s['rms_xte_m']:.2f} m, max {s['max_xte_m']:.2f} m"
                 if s.get("rms_xte_m") is not None else result.scenario)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    paths.append(_save(fig, plt, Path(out_dir) / "track.png"))
    fig, ax = plt.subplots(figsize=(8, 3.6), dpi=100)
    ax.plot(tr["t_s"], tr["xte_m"], lw=1.0)
    for seq, t in s.get("reached", []):
        ax.axvline(t, color="0.6", lw=0.6, ls=":")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("cross-track error [m]")
    ax.set_title("Cross-track error (dotted: waypoint reached)")
    ax.grid(True, alpha=0.3)
    paths.append(_save(fig, plt, Path(out_dir) / "xte.png"))
    return paths


def _save(fig, plt, path: Path) -> Path:
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def write_mission(result: MissionResult, out_dir: Path, wp_radius_m: float, extra: dict | None = None,
                  plots: bool = True) -> None:
    """summary.json (mission metrics), timeseries.csv and (``plots``) the course / rudder and track plots."""
    out_dir = Path(out_dir)
    write_json(out_dir / "summary.json", {"scenario": result.scenario, "controller": result.controller,
                                          **result.summary, **(extra or {})})
    write_csv(out_dir / "timeseries.csv", result.trace)
    if plots:
        plot_run(result, out_dir)
        plot_mission(result, out_dir, wp_radius_m)



# -- usv-sitl run --mission --------------------------------------------------------------------------------
def mission_result_from_sitl(scenario: Scenario, controller: str, result: RunResult, plan: Plan, base: Path
                             ) -> MissionResult:
    """The mission figures of a SITL run: the boat's truth from sim-vehicle's trace, the waypoints reached
    and home from usv-autopilot's stats, the course reference from its signals."""
    d = Path(base) / "sitl"
    vt = np.genfromtxt(d / "vehicle-trace.csv", delimiter=",", names=True)
    stats = json.loads((d / "autopilot-stats.json").read_text())
    ms = stats.get("mission") or {}
    trace = dict(result.trace)
    trace["north_m"], trace["east_m"], trace["speed_m_s"] = vt["north_m"], vt["east_m"], vt["speed_m_s"]
    trace["course_deg"] = np.degrees(np.mod(vt["course_rad"], 2 * math.pi))
    if "sig_course_ref_deg" in trace:
        ref = trace["sig_course_ref_deg"]
        trace["target_deg"] = ref
        trace["error_deg"] = (trace["course_deg"] - ref + 180.0) % 360.0 - 180.0
    home = tuple(math.radians(v) for v in ms["home_deg"]) if ms.get("home_deg") else None
    reached = [(int(s), float(t)) for s, t in ms.get("reached", [])]
    return finish_mission(scenario, controller, trace, plan, home, reached, ms.get("state") == "complete",
                          {"mode": result.sitl.get("mode"), "guidance": None})


def run_mission(scenario: Scenario, preset: Preset, pf: PlanFile, out: Path, args=None,
                guidance: dict | None = None) -> MissionResult:
    """``usv-sitl run --mission FILE``: in process (``args.inprocess``) or over MAVLink (the SITL), the report
    (summary.json, timeseries.csv, course, rudder, track and cross-track plots) into ``out``."""
    scenario = with_plan_home(scenario, pf)
    if getattr(args, "inprocess", False):
        result = run_mission_inprocess(scenario, preset, pf, guidance)
        extra = {"mode": "inprocess", "plan": pf.source}
    else:
        from_file = Path(pf.source).resolve()
        sets = [x for k, v in (guidance or {}).items() for x in ("--set", f"guidance.{k}={v}")]
        # the SITL's own report is rewritten by write_mission below: its plots would be drawn twice
        inner = argparse.Namespace(**{**vars(args or argparse.Namespace()), "no_plots": True})
        res = sitl.run_sitl(scenario, preset, out, inner, ("--mission", str(from_file), *sets))
        result = mission_result_from_sitl(scenario, preset.name, res, decode_plan(pf.items), out)
        result.summary["guidance"] = (guidance or {}).get("kind") or GUIDANCE_PARAMS.by_key["kind"].default
        extra = {**{k: v for k, v in res.sitl.items() if k not in ("vehicle", "autopilot")}, "plan": pf.source}
    write_mission(result, out, MISSION_PARAMS.by_key["wp_radius_m"].default, extra,
                  plots=not getattr(args, "no_plots", False))
    return result


# -- comparisons: (guidance, controller) on a plan -----------------------------------------------------------
TABLE_COLUMNS = (("completed", "plan completed", "{}"), ("time_to_complete_s", "time [s]", "{:.1f}"),
                 ("rms_xte_m", "RMS cross-track [m]", "{:.2f}"), ("max_xte_m", "max cross-track [m]", "{:.2f}"),
                 ("first_leg_steady_xte_m", "steady cross-track, first leg [m]", "{:.2f}"),
                 ("rudder_tv_deg", "rudder travel [deg]", "{:.0f}"),
                 ("max_tail_rudder_p2p_deg", "rudder swing, leg ends [deg]", "{:.2f}"),
                 ("waypoints_missed", "waypoints missed", "{}"),
                 ("max_closest_m", "worst closest approach [m]", "{:.2f}"),
                 ("limit_cycle", "limit cycle", "{}"))


def mission_job(job) -> dict:
    """One (scenario, plan, controller spec, guidance dict) run in process: the summary row (for a pool)."""
    scenario_name, plan_path, spec, guidance = job
    from_file = load_plan_file(plan_path)
    scen = load_scenario(scenario_name)
    preset, tuned_on = load_spec(spec, scen.gains_scenario)
    r = run_mission_inprocess(scen, preset, from_file, guidance)
    row = {"scenario": scen.name, "plan": Path(plan_path).name, "controller": spec, "gains": tuned_on or
           (scen.gains_scenario if scen.gains_scenario in preset.per_scenario else None), **r.summary}
    row["guidance_params"] = dict(guidance or {})
    return row


def mission_table(rows: list[dict]) -> str:
    """Markdown: one row per (scenario, guidance, controller) with the mission figures."""
    head = ["scenario", "guidance", "controller"] + [h for _, h, _ in TABLE_COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["scenario"], str(r.get("guidance")), r["controller"]]
        for key, _, fmt in TABLE_COLUMNS:
            v = r.get(key)
            if key == "limit_cycle":
                cells.append("- (not calm)" if v is None else
                             ("yes (legs " + ", ".join(map(str, r["limit_cycle_legs"])) + ")") if v else "no")
            elif v is None:
                cells.append("-")
            elif isinstance(v, bool):
                cells.append("yes" if v else "NO")
            else:
                cells.append(fmt.format(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def bundled_plan(name_or_path) -> Path:
    """A plan file path, or the name of one bundled in configs/missions (with or without its suffix)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    d = configs_dir() / "missions"
    for cand in (d / str(name_or_path), *(d / f"{name_or_path}{s}" for s in (".plan", ".waypoints"))):
        if cand.is_file():
            return cand
    names = sorted(x.name for x in d.glob("*")) if d.is_dir() else []
    raise UsageError(f"mission = {str(name_or_path)!r}: no such file or bundled plan; expected a path or one of "
                     f"{', '.join(names) or '(none)'}")


def guidance_overrides(items: list[str]) -> dict:
    """``KEY=VALUE`` items of the guidance table (--set), checked."""
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        p = GUIDANCE_PARAMS.by_key.get(key)
        if not sep or p is None:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE with KEY one of {', '.join(GUIDANCE_PARAMS.by_key)}")
        try:
            value = float(text) if p.kind in ("float", "int") else text
        except ValueError:
            raise UsageError(f"--set {item!r}: expected {p.allowed()}") from None
        out[key] = p.check(value, "--set")
    return out


def limit_cycle_text(summary: dict) -> str:
    if summary.get("limit_cycle") is None:
        return "not checked (noise or waves: run the calm twin)"
    return ("on legs " + ", ".join(map(str, summary["limit_cycle_legs"]))) if summary["limit_cycle"] else "none"
