"""Writing run results: summary.json, a CSV time series, PNG plots in the style of the paper's Figures 4-9,
and the comparison table (Tables 1-2). Files are written atomically (temp file, fsync, rename)."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Iterable

from .sim import RunResult


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a reader sees either the old file or the whole new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=str(path.parent))
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:  # make the rename itself durable
        dfd = os.open(str(path.parent), os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: Path, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def write_csv(path: Path, trace: dict) -> None:
    keys = list(trace)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    n = len(trace[keys[0]]) if keys else 0
    cols = [trace[k] for k in keys]
    for i in range(n):
        w.writerow([f"{c[i]:.9g}" for c in cols])
    atomic_write_text(path, buf.getvalue())


def plot_run(result: RunResult, out_dir: Path, others: Iterable[RunResult] = ()) -> list[Path]:
    """Course vs target (Fig. 4/7), rudder (Fig. 5/8), disturbance vs its estimate (Fig. 6/9)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [result, *others]
    paths = []
    tr = result.trace
    figs = [
        ("course.png", "Course angle", "course [deg]", [(r.controller, r.trace["course_deg"]) for r in runs]
         + [("target", tr["target_deg"])]),
        ("rudder.png", "Rudder angle", "rudder [deg]", [(r.controller, r.trace["rudder_cmd_deg"]) for r in runs]),
    ]
    dist = [("d (true)", tr["d_deg_s2"]), ("d + Delta f2 (lumped)", tr["lumped_d_deg_s2"])]
    if "sig_d_hat_deg_s2" in tr:
        dist.append((f"d_hat ({result.controller})", tr["sig_d_hat_deg_s2"]))
    figs.append(("disturbance.png", "Disturbance and its estimate", "d [deg/s^2]", dist))
    for fname, title, ylabel, series in figs:
        fig, ax = plt.subplots(figsize=(8, 3.6), dpi=100)
        for label, y in series:
            ax.plot(tr["t_s"][: len(y)], y, label=label, lw=1.2, ls="--" if label == "target" else "-")
        ax.set_title(f"{title}: {result.scenario}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        plt.close(fig)
        p = Path(out_dir) / fname
        atomic_write_bytes(p, buf.getvalue())
        paths.append(p)
    return paths


def write_run(result: RunResult, out_dir: Path, extra: dict | None = None) -> None:
    out_dir = Path(out_dir)
    summary = {"scenario": result.scenario, "controller": result.controller, **result.summary, **(extra or {})}
    write_json(out_dir / "summary.json", summary)
    write_csv(out_dir / "timeseries.csv", result.trace)
    plot_run(result, out_dir)


COLUMNS = (("itae_deg_s2", "ITAE [deg*s^2]", "{:.1f}"), ("steady_error_deg", "steady err [deg]", "{:.3f}"),
           ("overshoot_deg", "overshoot [deg]", "{:.2f}"), ("max_abs_rudder_deg", "max abs rudder [deg]", "{:.1f}"),
           ("saturated_fraction", "saturated", "{:.3f}"), ("rudder_tv_deg", "rudder TV [deg]", "{:.0f}"))


def comparison_table(rows: list[dict], reference: str | None = None) -> str:
    """A Markdown table like the paper's Tables 1-2, each ITAE as a ratio to ``reference``'s in its scenario
    (default: to the best ITAE of the scenario)."""
    head = ["scenario", "controller"] + [c[1] for c in COLUMNS] + [f"ITAE / {reference or 'best'}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    if reference:
        ref = {r["scenario"]: r["itae_deg_s2"] for r in rows if r["controller"] == reference}
    else:
        ref = {}
        for r in rows:
            ref[r["scenario"]] = min(ref.get(r["scenario"], float("inf")), r["itae_deg_s2"])
    for r in rows:
        cells = [r["scenario"], r["controller"]] + [fmt.format(r[key]) for key, _, fmt in COLUMNS]
        base = ref.get(r["scenario"])
        cells.append(f"{r['itae_deg_s2'] / base:.3f}" if base else "-")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
