"""A campaign's summary per controller (JSON, Markdown) and its two figures (PNG).

Per condition, a controller's *ITAE ratio* is its ITAE over the best peer's: the lowest ITAE among the
other controllers of the campaign that do not limit-cycle in that condition (among all of them when every
peer limit-cycles). Below 1 it beat every peer there. Per controller: mean, median, p90 and worst of that
ratio, the share of conditions where it limit-cycles (in calm water, metrics.is_limit_cycle), its rudder
travel (total variation per run), and its wins: conditions where it has the lowest ITAE of all controllers
that do not limit-cycle (a limit cycle is a loss, never a win).

A mission campaign's rows (they have ``rms_xte_m``) are scored the same way by their RMS cross-track error
instead of ITAE, and a loss is ``lost``: a limit cycle, or the plan not completed.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from ...common.fileio import atomic_write_bytes, atomic_write_text, write_json


def _score(rows: list[dict]) -> tuple[str, str]:
    """(the metric a row is scored by, the key that says it lost): ITAE and limit_cycle for a course campaign,
    the RMS cross-track error and ``lost`` (limit cycle or plan not completed) for a mission campaign."""
    return ("rms_xte_m", "lost") if rows and "rms_xte_m" in rows[0] else ("itae_deg_s2", "limit_cycle")


def _value(row: dict, metric: str) -> float:
    v = row.get(metric)
    return math.nan if v is None else float(v)


def ratios(rows: list[dict]) -> dict[int, float]:
    """(row position -> ITAE (mission: RMS cross-track) ratio to the best peer of its condition)."""
    metric, lost = _score(rows)
    by_cond: dict[int, list[int]] = {}
    for i, r in enumerate(rows):
        by_cond.setdefault(r["condition_index"], []).append(i)
    out = {}
    for idx in by_cond.values():
        for i in idx:
            peers = [j for j in idx if j != i]
            ok = [j for j in peers if not rows[j][lost]] or peers
            best = min((_value(rows[j], metric) for j in ok), default=math.nan)
            out[i] = _value(rows[i], metric) / best if best and math.isfinite(best) else math.nan
    return out


def summarize(rows: list[dict], controllers: list[str]) -> dict:
    metric, lost = _score(rows)
    pre = "xte" if metric == "rms_xte_m" else "itae"
    r = ratios(rows)
    by_cond: dict[int, list[int]] = {}
    for i, row in enumerate(rows):
        by_cond.setdefault(row["condition_index"], []).append(i)
    wins = {c: 0 for c in controllers}
    for idx in by_cond.values():
        ok = [i for i in idx if not rows[i][lost] and math.isfinite(_value(rows[i], metric))]
        if ok:
            wins[rows[min(ok, key=lambda i: _value(rows[i], metric))]["controller"]] += 1
    out = {}
    for c in controllers:
        mine = [i for i, row in enumerate(rows) if row["controller"] == c]
        if not mine:
            continue
        x = np.array([r[i] for i in mine], dtype=float)
        tv = np.array([rows[i]["rudder_tv_deg"] for i in mine], dtype=float)
        score = np.array([_value(rows[i], metric) for i in mine], dtype=float)
        fin = x[np.isfinite(x)]  # no peer (a campaign of one controller): no ratio, nan, and no numpy warning
        out[c] = {
            "conditions": len(mine),
            **({f"{pre}_ratio_mean": float(np.mean(fin)), f"{pre}_ratio_median": float(np.median(fin)),
                f"{pre}_ratio_p90": float(np.percentile(fin, 90)), f"{pre}_ratio_worst": float(np.max(fin))}
               if fin.size else {f"{pre}_ratio_{k}": math.nan for k in ("mean", "median", "p90", "worst")}),
            "limit_cycle_share": float(np.mean([bool(rows[i]["limit_cycle"]) for i in mine])),
            "wins_share": wins[c] / len(by_cond),
            **({"itae_median_deg_s2": float(np.median(score))} if pre == "itae" else
               {"rms_xte_median_m": float(np.nanmedian(score)),
                "not_completed_share": float(np.mean([not rows[i]["completed"] for i in mine]))}),
            "rudder_tv_mean_deg": float(np.mean(tv)), "rudder_tv_median_deg": float(np.median(tv)),
            "rudder_tv_p90_deg": float(np.percentile(tv, 90)),
        }
    return out


def markdown(summary: dict, title: str) -> str:
    mission = any("rms_xte_median_m" in s for s in summary.values())
    if mission:
        head = ("| controller | conditions | RMS cross-track / best peer: mean | median | p90 | worst | limit cycle | "
                "not completed | wins | median RMS cross-track [m] | rudder TV mean [deg] | median | p90 |")
    else:
        head = ("| controller | conditions | ITAE / best peer: mean | median | p90 | worst | limit cycle | wins | "
                "median ITAE [deg*s^2] | rudder TV mean [deg] | median | p90 |")
    pre = "xte" if mission else "itae"
    lines = [f"### {title}", "", head, "|" + "---|" * (13 if mission else 12)]
    for c, s in summary.items():
        mid = (f"{100 * s['not_completed_share']:.1f} % | {100 * s['wins_share']:.1f} % | "
               f"{s['rms_xte_median_m']:.2f} |" if mission else
               f"{100 * s['wins_share']:.1f} % | {s['itae_median_deg_s2']:.0f} |")
        lines.append(f"| {c} | {s['conditions']} | {s[pre + '_ratio_mean']:.3f} | {s[pre + '_ratio_median']:.3f} | "
                     f"{s[pre + '_ratio_p90']:.3f} | {s[pre + '_ratio_worst']:.2f} | "
                     f"{100 * s['limit_cycle_share']:.1f} % | {mid} {s['rudder_tv_mean_deg']:.0f} | "
                     f"{s['rudder_tv_median_deg']:.0f} | {s['rudder_tv_p90_deg']:.0f} |")
    return "\n".join(lines) + "\n"


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def plots(rows: list[dict], controllers: list[str], out: Path, title: str) -> list[Path]:
    """ratio_cdf.png (the CDF of the ITAE ratio per controller) and itae_vs_travel.png (one point per run)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = ratios(rows)
    metric, lost = _score(rows)
    what, unit = ("RMS cross-track", "m") if metric == "rms_xte_m" else ("ITAE", "deg*s^2")
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    for c in controllers:
        x = np.sort([r[i] for i, row in enumerate(rows) if row["controller"] == c and math.isfinite(r[i])])
        if x.size:
            ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=c)
    ax.axvline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlabel(f"{what} / best peer of the condition (log)")
    ax.set_ylabel("share of conditions")
    ax.set_title(f"CDF of the {what} ratio: {title}")
    ax.grid(True, alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:  # a campaign of one controller has no ratio to plot
        ax.legend(fontsize=8)
    fig.tight_layout()
    paths = [out / "ratio_cdf.png"]
    atomic_write_bytes(paths[0], _png(fig))

    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    for c in controllers:
        mine = [row for row in rows if row["controller"] == c]
        ok = [row for row in mine if not row[lost]]
        lc = [row for row in mine if row[lost]]
        line = ax.scatter([row["rudder_tv_deg"] for row in ok], [_value(row, metric) for row in ok], s=8,
                          alpha=0.6, label=c)
        if lc:
            ax.scatter([row["rudder_tv_deg"] for row in lc], [_value(row, metric) for row in lc], s=14, marker="x",
                       color=line.get_facecolor()[0], alpha=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("rudder travel per run [deg] (log)")
    ax.set_ylabel(f"{what} [{unit}] (log)")
    ax.set_title(f"{what} against rudder travel, per condition (x: {lost.replace('_', ' ')}): {title}", fontsize=9)
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / "itae_vs_travel.png")
    atomic_write_bytes(paths[1], _png(fig))
    return paths


def write_summary(rows: list[dict], controllers: list[str], out: Path, title: str, extra: dict | None = None
                  ) -> dict:
    """summary.json, summary.md and the two PNGs in ``out``; returns the summary."""
    s = summarize(rows, controllers)
    write_json(out / "summary.json", {"campaign": title, **(extra or {}), "controllers": s})
    atomic_write_text(out / "summary.md", markdown(s, title))
    plots(rows, controllers, out, title)
    return s
