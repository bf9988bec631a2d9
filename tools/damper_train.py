#!/usr/bin/env python3
"""The yaw damper weighed on the train side (docs/hulls.md): the first N conditions of a hulls campaign
(hulls-train by default; a heldout spec is refused), each preset with and without the boat config's yaw
damper (configs/autopilot-boat.yaml ``damper``; no turn reference in either, as the campaigns), with the
campaign runner's metrics: ITAE in the condition's sea, overshoot, rudder travel, and the limit cycle of the
calm twin over the last 40 % of its run. The damper runs take the plain Python loop (the compiled loop has
no kernel for it), so this is slow for vbac on the slowest hulls: a few minutes for 30 conditions.

    python tools/damper_train.py [--campaign hulls-train] [--conditions 30] [--presets ...] [--jobs 2]
"""

import argparse
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from usv_mav.experiments import hulls, metrics  # noqa: E402
from usv_mav.experiments.campaign.spec import load_campaign  # noqa: E402
from usv_mav.experiments.campaign.tuning import refuse_heldout  # noqa: E402
from usv_mav.experiments.compare import calm_scenario, load_spec  # noqa: E402
from usv_mav.experiments.sim import run_inprocess  # noqa: E402

PRESETS = "vbac,vbac-tuned,pid-tuned,cascade-tuned,adrc,adrc-tuned"


def one(job):
    spec_name, index, name, damped = job
    spec = load_campaign(spec_name)
    cond = spec.conditions(index + 1)[index]
    scen = spec.scenario(cond)
    preset, _ = load_spec(name, scen.name)
    service = {"damper": hulls.boat_service()["damper"]} if damped else {}
    s = run_inprocess(scen, preset, service=service).summary
    calm_scen = calm_scenario(scen)
    calm_run = run_inprocess(calm_scen, preset, service=service)
    window_s = metrics.TAIL_WINDOW_S * calm_scen.run.duration_s / metrics.CALM_MIN_DURATION_S
    tr = calm_run.trace
    calm = {**calm_run.summary, **metrics.tail_oscillation(tr["t_s"], tr["error_deg"], tr["rudder_deg"], window_s)}
    change = abs(scen.run.edge["target_course_deg"] - scen.run.edge["initial_course_deg"])
    return {"index": index, "controller": name, "damped": damped, "T_s": scen.vehicle.T_s,
            "itae": s["itae_deg_s2"], "over": calm_run.summary["overshoot_deg"] / change,
            "tv": s["rudder_tv_deg"], "lc": metrics.is_limit_cycle(calm)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--campaign", default="hulls-train")
    ap.add_argument("--conditions", type=int, default=30)
    ap.add_argument("--presets", default=PRESETS)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    spec = load_campaign(a.campaign)
    refuse_heldout(spec)
    names = a.presets.split(",")
    jobs = [(a.campaign, i, n, d) for i in range(a.conditions) for n in names for d in (False, True)]
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(one, jobs))
    by = {(r["index"], r["controller"], r["damped"]): r for r in rows}
    print(f"{a.campaign}, first {a.conditions} conditions (T {min(r['T_s'] for r in rows):.3g}-"
          f"{max(r['T_s'] for r in rows):.3g} s), each preset without / with the yaw damper")
    print("| preset | limit cycle | calm overshoot > 10 % of the change | ITAE with / without: median | "
          "rudder travel with / without: median | the same, T > 30 s: ITAE, travel |")
    print("|---|---|---|---|---|---|")
    for n in names:
        off = [by[(i, n, False)] for i in range(a.conditions)]
        on = [by[(i, n, True)] for i in range(a.conditions)]
        pct = lambda xs, f: 100.0 * sum(f(x) for x in xs) / len(xs)  # noqa: E731
        ratio = statistics.median(b["itae"] / x["itae"] for x, b in zip(off, on))
        tv = statistics.median(b["tv"] / x["tv"] for x, b in zip(off, on) if x["tv"] > 0)
        slow = [(x, b) for x, b in zip(off, on) if x["T_s"] > 30.0 and x["tv"] > 0]
        slow_txt = (f"{statistics.median(b['itae'] / x['itae'] for x, b in slow):.2f}, "
                    f"{statistics.median(b['tv'] / x['tv'] for x, b in slow):.2f} ({len(slow)})" if slow else "-")
        print(f"| {n} | {pct(off, lambda r: r['lc']):.0f} % -> {pct(on, lambda r: r['lc']):.0f} % | "
              f"{pct(off, lambda r: r['over'] > 0.1):.0f} % -> {pct(on, lambda r: r['over'] > 0.1):.0f} % | "
              f"{ratio:.2f} | {tv:.2f} | {slow_txt} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
