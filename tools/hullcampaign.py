#!/usr/bin/env python3
"""The hulls campaign's figures per controller, overall and by the hull's time constant T (docs/hulls.md).

    usv-sitl campaign hulls-heldout --out DIR --conditions 200 --workers 2
    python tools/hullcampaign.py DIR [--bands 0.3,3,30,100]

Per controller: limit-cycle share (calm twin, metrics.is_limit_cycle, window = last 40 % of the run), overshoot
as a share of the course change (median, p90, share of conditions over 10 %), ITAE ratio to the best peer of
each condition (usv_mav.experiments.campaign.summary.ratios: median, p90) and wins; then limit-cycle share and
median ITAE ratio per band of T; then the limit-cycle share per band of the steering gear's lag over the hull's
time scale tau (usv_mav.autopilot.scaling.hull_scales of the true hull), the number the tuned presets' cycles
follow (docs/hulls.md).
"""

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from usv_mav.autopilot.scaling import hull_scales  # noqa: E402
from usv_mav.autopilot.vehicle_model import VEHICLE_PARAMS  # noqa: E402
from usv_mav.experiments.campaign.runner import read_final  # noqa: E402
from usv_mav.experiments.campaign.summary import ratios, summarize  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("--bands", default="0.3,3,30,100", help="edges of the T bands [s]")
    ap.add_argument("--lag-bands", default="0,0.12,0.24,0.34,2", help="edges of the bands of lag / tau")
    a = ap.parse_args()
    rows = read_final(a.out)
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    ratio = ratios(rows)
    summ = summarize(rows, ctrls)
    edges = [float(x) for x in a.bands.split(",")]
    over = {i: r["overshoot_deg"] / abs(r["vary_course_change_deg"]) for i, r in enumerate(rows)}
    n_cond = len({r["condition_index"] for r in rows})
    ts = sorted({(r["condition_index"], r["vehicle_T_s"]) for r in rows})
    print(f"{n_cond} conditions, T from {min(t for _, t in ts):.3g} s to {max(t for _, t in ts):.3g} s; per band: "
          + ", ".join(f"{lo:g}-{hi:g} s: {sum(lo <= t < hi for _, t in ts)}" for lo, hi in zip(edges, edges[1:])))
    print()
    band_heads = [f"{lo:g}-{hi:g} s" for lo, hi in zip(edges, edges[1:])]
    print("| controller | limit cycle | overshoot / change: median | p90 | > 10 % | ITAE / best peer: median | p90 "
          "| wins | " + " | ".join(f"limit cycle, ratio median: T {b}" for b in band_heads) + " |")
    print("|" + "---|" * (8 + len(band_heads)))
    for c in ctrls:
        mine = [i for i, r in enumerate(rows) if r["controller"] == c]
        o = np.array([over[i] for i in mine])
        x = np.array([ratio[i] for i in mine])
        cells = []
        for lo, hi in zip(edges, edges[1:]):
            b = [i for i in mine if lo <= rows[i]["vehicle_T_s"] < hi]
            lc = np.mean([rows[i]["limit_cycle"] for i in b]) if b else float("nan")
            cells.append(f"{100 * lc:.0f} %, {np.nanmedian([ratio[i] for i in b]):.2f}" if b else "-")
        s = summ[c]
        print(f"| {c} | {100 * s['limit_cycle_share']:.1f} % | {100 * np.median(o):.1f} % | "
              f"{100 * np.percentile(o, 90):.1f} % | {100 * np.mean(o > 0.10):.0f} % | {np.nanmedian(x):.2f} | "
              f"{np.nanpercentile(x, 90):.2f} | {100 * s['wins_share']:.1f} % | " + " | ".join(cells) + " |")
    lag_table(rows, ctrls, [float(x) for x in a.lag_bands.split(",")])
    return 0


def lag_table(rows, ctrls, edges) -> None:
    """Limit-cycle share per band of the plant's steering-gear lag / tau (conditions per band in the head)."""
    taus = {}
    for r in rows:
        if r["condition_index"] not in taus:
            v = VEHICLE_PARAMS.parse({"K_per_s": r["vehicle_K_per_s"], "T_s": r["vehicle_T_s"],
                                      "alpha_s2_rad2": r["vehicle_alpha_s2_rad2"],
                                      "rudder_max_deg": r["vehicle_rudder_max_deg"]}, "<campaign hull>")
            taus[r["condition_index"]] = r["plant_rudder_lag_s"] / hull_scales(v)[0]
    bands = list(zip(edges, edges[1:]))
    n = [sum(lo <= x < hi for x in taus.values()) for lo, hi in bands]
    print()
    print("| controller | " + " | ".join(f"limit cycle: lag / tau {lo:g}-{hi:g} ({k})" for (lo, hi), k in zip(bands, n))
          + " |")
    print("|" + "---|" * (1 + len(bands)))
    for c in ctrls:
        cells = []
        for lo, hi in bands:
            b = [r["limit_cycle"] for r in rows if r["controller"] == c and lo <= taus[r["condition_index"]] < hi]
            cells.append(f"{100 * np.mean(b):.0f} %" if b else "-")
        print(f"| {c} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    raise SystemExit(main())
