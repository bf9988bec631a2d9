"""Run a campaign: every (condition, controller) pair, on a local process pool or a Ray cluster, into Parquet.

One pair is two in-process runs (usv_mav.experiments.sim.run_inprocess: compiled when numba is installed,
the same numbers either way): the condition itself, and its calm twin for the limit-cycle verdict
(usv_mav.experiments.compare.calm_scenario, metrics.is_limit_cycle). A row holds the pair's keys, every
parameter of the condition (edge units) and every metric. In a mission campaign a pair is one run of the
condition's plan in AUTO (usv_mav.experiments.missions.run_mission_inprocess, the plain loop) with the
entry's guidance law, and its metrics are the mission's (MISSION_METRIC_COLUMNS); ``lost`` (a limit cycle,
or the plan not completed) is what the summary counts as a loss.

Output folder:

    spec.json            the spec as parsed and its digest: a resumed run must be of the same spec
    parts/part-N.parquet rows as they finish, each file written atomically (temp file, fsync, rename)
    runs.parquet         all rows, sorted by (condition, controller order), written at the end

Resume: a re-run with the same ``--out`` reads the parts, computes only the missing pairs, and never writes a
pair twice (a pair is in the final file once even if a crash left it in two parts). Rows do not depend on the
backend, the number of workers or the order in which pairs finish: each is a deterministic function of
(spec, condition, controller), and runs.parquet is sorted.
"""

from __future__ import annotations

import io
import json
import math
import sys
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ...autopilot.presets import Preset
from ...common.errors import UsageError
from ...common.fileio import atomic_write_bytes, write_json
from .. import metrics
from ...mavlink.plan import load_plan_file
from ..compare import calm_scenario, load_spec
from ..missions import run_mission_inprocess
from ..sim import run_inprocess
from .backends import BACKENDS, Backend
from .spec import CampaignSpec, Condition, split_guidance

KEY_COLUMNS = ("condition", "condition_index", "controller", "controller_index", "kind", "tuned_on", "base")
METRIC_COLUMNS = (
    "itae_deg_s2", "max_abs_rudder_deg", "saturated_fraction", "saturated_fraction_after_20s", "steady_error_deg",
    "overshoot_deg", "rudder_tv_deg", "rudder_rate_rms_deg_s", "duration_s", "tail_error_p2p_deg",
    "tail_rudder_tv_deg", "tail_error_reversals", "tail_rudder_reversals", "tail_error_sustain",
    "tail_rudder_sustain", "rate_limited_fraction", "limit_cycle", "calm_itae_deg_s2", "calm_tail_error_p2p_deg",
    "calm_tail_rudder_tv_deg", "calm_tail_error_reversals", "calm_tail_rudder_reversals",
    "calm_tail_error_sustain", "calm_tail_rudder_sustain")
MISSION_METRIC_COLUMNS = (
    "completed", "time_to_complete_s", "waypoints_reached", "nav_items", "rms_xte_m", "max_xte_m",
    "first_leg_steady_xte_m", "max_tail_rudder_p2p_deg", "rudder_tv_deg", "duration_s", "limit_cycle")
FLUSH_ROWS = 16      # a part file at least every this many rows ...
FLUSH_S = 2.0        # ... or this many seconds


def condition_columns(spec: CampaignSpec, cond: Condition, scen) -> dict:
    """The drawn values (spec keys with '.' as '_') and the effective parameters of the condition."""
    out = {}
    for key, value in cond.values.items():
        out["vary_" + key.replace(".", "_")] = value
    sets = {"vehicle": scen.vehicle, "plant": scen.plant, "run": scen.run, "motion": scen.motion}
    for table, tab in spec.tables.items():
        for k in tab.by_key:
            out[f"{table}_{k}"] = sets[table].edge[k]
    for k, v in scen.disturbance_spec.items():
        out[f"disturbance_{k}"] = v
    return out


def run_pair(spec: CampaignSpec, cond: Condition, ctrl_index: int, preset: Preset | None = None) -> dict:
    """One row: the condition run with the controller, its calm twin, the condition's parameters and metrics.

    ``preset`` overrides the spec's controller (the tuner passes candidate gains this way)."""
    scen = spec.scenario(cond)
    name = spec.controllers[ctrl_index] if ctrl_index >= 0 else spec.reference
    if spec.missions:
        return _mission_pair(spec, cond, scen, name, ctrl_index, preset)
    if preset is None:
        preset, tuned_on = load_spec(name, scen.name)
    else:
        tuned_on = None
    s = run_inprocess(scen, preset, service=spec.service).summary
    calm_scen = calm_scenario(scen)
    calm_run = run_inprocess(calm_scen, preset, service=spec.service)
    calm = calm_run.summary
    # The limit-cycle window is the last 40 % of the calm run (40 s of 100 s): a run made longer for a slow
    # hull (a campaign drawing run.duration_s with the hull's T) is judged over a window as much longer.
    window_s = metrics.TAIL_WINDOW_S * calm_scen.run.duration_s / metrics.CALM_MIN_DURATION_S
    if window_s > metrics.TAIL_WINDOW_S:
        tr = calm_run.trace
        calm = {**calm, **metrics.tail_oscillation(tr["t_s"], tr["error_deg"], tr["rudder_deg"], window_s)}
    row = {"condition": cond.id, "condition_index": cond.index, "controller": name, "controller_index": ctrl_index,
           "kind": preset.kind, "tuned_on": tuned_on or (scen.name if scen.name in preset.per_scenario else ""),
           "base": cond.base}
    row.update(condition_columns(spec, cond, scen))
    for k in METRIC_COLUMNS:
        if k in s:
            row[k] = s[k]
    row.setdefault("rate_limited_fraction", math.nan)
    row["limit_cycle"] = metrics.is_limit_cycle(calm)
    row["calm_itae_deg_s2"] = calm["itae_deg_s2"]
    for k, v in calm.items():
        if k.startswith("tail_"):
            row["calm_" + k] = v
    return row


def _mission_pair(spec: CampaignSpec, cond: Condition, scen, name: str, ctrl_index: int,
                  preset: Preset | None) -> dict:
    ctrl, law = split_guidance(name)
    if preset is None:
        preset, tuned_on = load_spec(ctrl, scen.gains_scenario)
    else:
        tuned_on = None
    s = run_mission_inprocess(scen, preset, load_plan_file(cond.plan), {"kind": law} if law else None).summary
    row = {"condition": cond.id, "condition_index": cond.index, "controller": name, "controller_index": ctrl_index,
           "kind": preset.kind, "tuned_on": tuned_on or (scen.gains_scenario if scen.gains_scenario in
                                                         preset.per_scenario else ""),
           "base": cond.base, "plan": Path(cond.plan).name, "guidance": s["guidance"]}
    row.update(condition_columns(spec, cond, scen))
    for k in MISSION_METRIC_COLUMNS:
        row[k] = s.get(k)
    row["lost"] = bool(s["limit_cycle"]) or not s["completed"]
    return row


def run_chunk(spec: CampaignSpec, pairs: list[tuple[int, int]]) -> list[dict]:
    """Rows of (condition index, controller index) pairs, in order (what a worker process or Ray task runs)."""
    conds: dict[int, Condition] = {}
    out = []
    for ci, k in pairs:
        cond = conds.get(ci) or conds.setdefault(ci, spec.condition(ci))
        out.append(run_pair(spec, cond, k))
    return out


# -- the output folder ---------------------------------------------------------------------------------------
def _parts(out: Path) -> list[Path]:
    d = out / "parts"
    return sorted(d.glob("part-*.parquet")) if d.is_dir() else []


def read_rows(out: Path) -> list[dict]:
    """Every row in the parts, first copy of each pair kept."""
    seen, rows = set(), []
    for p in _parts(out):
        for r in pq.read_table(p).to_pylist():
            key = (r["condition_index"], r["controller_index"])
            if key not in seen:
                seen.add(key)
                rows.append(r)
    return rows


def read_final(out: Path) -> list[dict]:
    """The rows of runs.parquet (written by run_campaign), in order."""
    return pq.read_table(Path(out) / "runs.parquet").to_pylist()


def _table(rows: list[dict]) -> pa.Table:
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return pa.Table.from_pylist([{k: r.get(k) for k in cols} for r in rows])


def _write_parquet(path: Path, rows: list[dict]) -> None:
    buf = io.BytesIO()
    pq.write_table(_table(rows), buf, compression="zstd")
    atomic_write_bytes(path, buf.getvalue())


def _prepare(spec: CampaignSpec, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    meta = out / "spec.json"
    digest = spec.digest()
    if meta.is_file():
        try:
            old = json.loads(meta.read_text()).get("digest")
        except ValueError:
            old = None
        if old != digest:
            raise UsageError(f"--out = {str(out)!r}: holds rows of another spec (digest {old}, this spec {digest}); "
                             f"use a new folder or delete it")
    else:
        write_json(meta, {"name": spec.name, "source": spec.source, "role": spec.role, "digest": digest,
                          "spec": spec.raw})


class _Writer:
    """Buffers finished rows and writes them as numbered part files."""

    def __init__(self, out: Path) -> None:
        self.dir = out / "parts"
        self.dir.mkdir(parents=True, exist_ok=True)
        for stale in self.dir.glob(".part-*"):  # the temp file of a write that a crash cut off
            stale.unlink(missing_ok=True)
        existing = _parts(out)
        self.next = 1 + max((int(p.stem.split("-")[1]) for p in existing), default=0)
        self.buf: list[dict] = []
        self.last = time.monotonic()

    def add(self, rows: list[dict]) -> None:
        self.buf.extend(rows)
        if len(self.buf) >= FLUSH_ROWS or time.monotonic() - self.last >= FLUSH_S:
            self.flush()

    def flush(self) -> None:
        if self.buf:
            _write_parquet(self.dir / f"part-{self.next:06d}.parquet", self.buf)
            self.next += 1
            self.buf = []
        self.last = time.monotonic()


def _chunks(pairs: list[tuple[int, int]], size: int) -> list[list[tuple[int, int]]]:
    return [pairs[i:i + size] for i in range(0, len(pairs), size)]


def _progress(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", disable=not enabled, file=sys.stderr, smoothing=0.1,
                dynamic_ncols=True)


def run_campaign(spec: CampaignSpec, out: Path, backend: str = "local", workers: int | None = None,
                 address: str | None = None, progress: bool = True, n_conditions: int | None = None,
                 chunk: int = 8) -> dict:
    """Run what is missing of the campaign into ``out`` and write runs.parquet; returns counts and timings."""
    if backend not in BACKENDS:
        raise UsageError(f"--backend = {backend!r}: expected one of {', '.join(BACKENDS)}")
    out = Path(out)
    _prepare(spec, out)
    n = spec.n_conditions if n_conditions is None else n_conditions
    done = {(r["condition_index"], r["controller_index"]) for r in read_rows(out)}
    todo = [(ci, k) for ci in range(n) for k in range(len(spec.controllers)) if (ci, k) not in done]
    total = n * len(spec.controllers)
    writer = _Writer(out)
    t0 = time.monotonic()
    bar = _progress(total, total - len(todo), progress)
    try:
        if todo:
            with Backend(backend, workers, address) as be:
                for got in be.imap(run_chunk, spec, _chunks(todo, chunk)):
                    rows = got[1] if got else []
                    writer.add(rows)
                    bar.update(len(rows))
    finally:
        writer.flush()
        bar.close()
    wall = time.monotonic() - t0
    rows = [r for r in read_rows(out) if r["condition_index"] < n]
    rows.sort(key=lambda r: (r["condition_index"], r["controller_index"]))
    _write_parquet(out / "runs.parquet", rows)
    return {"rows": len(rows), "computed": len(todo), "wall_s": wall,
            "runs_per_s": len(todo) / wall if wall > 0 and todo else math.nan}
