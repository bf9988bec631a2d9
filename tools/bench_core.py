"""Benchmarks of the pure core: controller update cost and in-process simulation speed.

Used by tools/bench.py (``--section core``). Each controller preset runs the `weak` scenario closed loop at
50 Hz; every ``update`` call (internal steps included) is timed with ``time.perf_counter_ns``. The mission
figure runs the survey6 plan in `mission-current` in process (navigator, guidance and the moving boat) and
sets it against a course run of the same boat and duration: the ratio is what a mission costs on top.
``vbac`` (its default: the Kalman filter of usv_mav.control.estimator, its noises matched, the duty governor) is
also timed without the filter and with the filter for the gains only (VARIANTS).

    .venv/bin/python tools/bench_core.py                       # everything
    .venv/bin/python tools/bench_core.py --controllers vbac    # the update cost of these presets (and variants)
    .venv/bin/python tools/bench_core.py --controllers vbac --rounds 7   # the median of 7 runs' medians
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from sim_vehicle.env import CourseEnv  # noqa: E402
from sim_vehicle.scenario import load_scenario  # noqa: E402
from usv_mav.autopilot.presets import load_preset  # noqa: E402
from usv_mav.common.configfiles import available  # noqa: E402
from usv_mav.autopilot import jit  # noqa: E402
from usv_mav.control.vbac import NOISE_AWARE_OFF  # noqa: E402


# Parameter variants of a preset timed beside it: (label, preset, overrides).
# The default vbac runs the Kalman filter (kalman_d, noises matched) and the duty governor; timed beside it
# without them, as it was before (docs/paper-fidelity.md sections 13-14).
VARIANTS = [("vbac-no-filter", "vbac", NOISE_AWARE_OFF),
            ("vbac+kalman", "vbac", {**NOISE_AWARE_OFF, "estimator": "kalman"})]


def controller_cost(preset_name: str, scenario_name: str = "weak", duration_s: float = 40.0,
                    compiled: bool = False, overrides: dict | None = None, label: str | None = None) -> dict:
    """Every 50 Hz ``update`` timed; ``compiled``: on the kind's compiled kernel (usv_mav.autopilot.jit, as the
    daemon runs it with compiled_kernels on), compiled or loaded before the first call; ``overrides``: parameter
    values (edge units) over the preset's."""
    scen = load_scenario(scenario_name).with_overrides(duration_s=duration_s, control_rate_hz=50.0)
    preset = load_preset(preset_name, scen.name)
    if overrides:
        ctrl = preset.cls(preset.params.replace("<bench>", **overrides), scen.vehicle)
    else:
        ctrl = preset.build(scen.vehicle)
    if compiled:
        jit.warm_up(ctrl)
        jit.bind(ctrl)
    env = CourseEnv(scen.vehicle, scen.plant, scen.make_disturbance(), 1.0 / 50.0)
    obs, _ = env.reset(seed=0, course_rad=scen.run.initial_course_rad)
    target = scen.run.target_course_rad
    n = int(duration_s * 50)
    cost_ns = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        cmd = ctrl.update(obs.t_s, obs.course_rad, obs.yaw_rate_rad_s, target)
        cost_ns[k] = clock() - t0
        obs, _ = env.step(cmd.rudder_rad)
    us = cost_ns[1:] / 1000.0
    return {"preset": label or preset_name, "compiled": compiled, "median_us": float(np.median(us)),
            "p99_us": float(np.percentile(us, 99)), "calls": int(us.size)}


def sim_speed(preset_name: str = "vbac", scenario_name: str = "weak") -> dict:
    from usv_mav.experiments.sim import run_inprocess

    scen = load_scenario(scenario_name)
    preset = load_preset(preset_name, scen.name)
    t0 = time.perf_counter()
    run_inprocess(scen, preset, compiled=False)  # the plain loop; tools/bench_campaign.py times the compiled one
    wall = time.perf_counter() - t0
    return {"preset": preset_name, "scenario": scenario_name, "sim_s": scen.run.duration_s, "wall_s": wall,
            "realtime_factor": scen.run.duration_s / wall}


def mission_speed(preset_name: str = "pid-tuned", plan: str = "survey6.plan") -> dict:
    from usv_mav.experiments.missions import bundled_plan, run_mission_inprocess
    from usv_mav.experiments.sim import run_inprocess
    from usv_mav.mavlink.plan import load_plan_file

    scen = load_scenario("mission-current")
    preset = load_preset(preset_name, scen.gains_scenario)
    t0 = time.perf_counter()
    r = run_mission_inprocess(scen, preset, load_plan_file(bundled_plan(plan)))
    wall = time.perf_counter() - t0
    sim_s = float(r.trace["t_s"][-1])
    t0 = time.perf_counter()
    run_inprocess(scen.with_overrides(duration_s=sim_s), preset)
    course_wall = time.perf_counter() - t0
    return {"preset": preset_name, "plan": plan, "sim_s": sim_s, "wall_s": wall, "realtime_factor": sim_s / wall,
            "course_run_wall_s": course_wall, "mission_over_course": wall / course_wall}


def run(presets: list[str] | None = None, rounds: int = 1) -> dict:
    """Everything; with ``presets``, the update cost of these presets (and their VARIANTS) only. ``rounds`` > 1:
    each cost measured that many times, interleaved, and the median of the medians (and of the p99s) reported
    (a machine shared with other work varies by 2x from run to run)."""
    only = presets is not None
    presets = presets or available("controllers")
    kernels = (False, True) if jit.available() else (False,)
    jobs = [(p, c, None, None) for p in presets for c in kernels]
    jobs += [(p, c, over, lab) for lab, p, over in VARIANTS if p in presets for c in kernels]
    runs = [[controller_cost(p, compiled=c, overrides=over, label=lab) for p, c, over, lab in jobs]
            for _ in range(max(1, rounds))]
    cost = []
    for i in range(len(jobs)):
        rs = [r[i] for r in runs]
        cost.append({**rs[0], "median_us": float(np.median([r["median_us"] for r in rs])),
                     "p99_us": float(np.median([r["p99_us"] for r in rs])), "rounds": len(rs),
                     "median_us_range": [min(r["median_us"] for r in rs), max(r["median_us"] for r in rs)]})
    if only:
        return {"controller_cost": cost, "inprocess_speed": [], "mission_speed": []}
    return {"controller_cost": cost,
            "inprocess_speed": [sim_speed("vbac"), sim_speed("pid-paper")],
            "mission_speed": [mission_speed("pid-tuned"), mission_speed("vbac")]}


def format_table(res: dict) -> str:
    lines = ["controller update cost (50 Hz calls, internal steps included)",
             f"  {'preset':<22}{'kernel':>10}{'median us':>12}{'p99 us':>12}"]
    for r in res["controller_cost"]:
        lines.append(f"  {r['preset']:<22}{'compiled' if r['compiled'] else 'plain':>10}{r['median_us']:>12.1f}"
                     f"{r['p99_us']:>12.1f}")
    lines.append("in-process simulation speed")
    for r in res["inprocess_speed"]:
        lines.append(f"  {r['preset']:<22}{r['realtime_factor']:>10.1f} x real time "
                     f"({r['sim_s']:.0f} s simulated in {r['wall_s']:.2f} s)")
    lines.append("in-process mission (survey6, mission-current) against a course run as long")
    for r in res.get("mission_speed", []):
        lines.append(f"  {r['preset']:<22}{r['realtime_factor']:>10.1f} x real time ({r['sim_s']:.0f} s in "
                     f"{r['wall_s']:.2f} s); {r['mission_over_course']:.2f} x the course run's wall time")
    return "\n".join(lines)


if __name__ == "__main__":
    import argparse
    import json

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default=None, metavar="P1,P2",
                    help="only the update cost of these presets (and their variants)")
    ap.add_argument("--rounds", type=int, default=1, help="measure each update cost this many times (median)")
    args = ap.parse_args()
    res = run(args.controllers.split(",") if args.controllers else None, args.rounds)
    print(format_table(res))
    print(json.dumps(res, indent=1))
