"""One tuner for every controller: seeded multi-start Nelder-Mead minimising ITAE.

The search runs over a controller's declared ``TUNABLES`` (key and bounds, log-scaled where declared),
mapped to the unit cube; every controller gets the same procedure, budget (number of ITAE evaluations) and
constraints (the same rudder limit, scenario and plant). Start 0 is the preset's own values; the other starts
are drawn uniformly in the cube from ``numpy.random.default_rng(seed)``, so the same seed finds the same gains.
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from sim_vehicle.scenario import Scenario

from ..autopilot.presets import Preset
from ..common.errors import UsageError
from ..common.fileio import atomic_write_text
from .compare import calm_scenario
from .metrics import LIMIT_CYCLE_ERROR_P2P_DEG, LIMIT_CYCLE_RUDDER_TV_DEG, is_limit_cycle
from .sim import run_inprocess

PENALTY = 1e12  # ITAE given to a run that blew up or produced non-finite numbers


@dataclass
class TuneResult:
    best_params: dict
    best_value: float
    evaluations: int
    per_start: list = field(default_factory=list)
    budget: int = 0
    starts: int = 0
    seed: int = 0
    max_rudder_tv_deg: float | None = None
    no_limit_cycle: bool = False
    check: dict = field(default_factory=dict)  # constrained searches: the best point re-run, unpenalised
    refined: dict | None = None  # campaign tuning with --refine: the local search's record
    validated: dict | None = None  # campaign tuning with --validate: the further conditions' verdict


def _to_unit(tun, value: float) -> float:
    if tun.log:
        return (math.log(max(value, tun.lo)) - math.log(tun.lo)) / (math.log(tun.hi) - math.log(tun.lo))
    return (value - tun.lo) / (tun.hi - tun.lo)


def _from_unit(tun, u: float) -> float:
    u = min(1.0, max(0.0, u))
    if tun.log:  # clamped: exp(log) can round a hair past a bound
        return min(tun.hi, max(tun.lo, math.exp(math.log(tun.lo) + u * (math.log(tun.hi) - math.log(tun.lo)))))
    return tun.lo + u * (tun.hi - tun.lo)


def nelder_mead(f, x0: np.ndarray, budget: int, step: float = 0.15) -> tuple[np.ndarray, float, int]:
    """Minimise f over the unit cube (points clipped) with at most ``budget`` evaluations."""
    d = len(x0)
    evals = 0
    cache: dict[tuple, float] = {}

    def F(x):
        nonlocal evals
        x = np.clip(x, 0.0, 1.0)
        key = tuple(np.round(x, 12))
        if key in cache:
            return cache[key], x
        if evals >= budget:
            return math.inf, x
        evals += 1
        v = f(x)
        cache[key] = v
        return v, x

    simplex = [np.clip(x0, 0, 1)]
    for i in range(d):
        p = simplex[0].copy()
        p[i] = p[i] + step if p[i] + step <= 1.0 else p[i] - step
        simplex.append(p)
    vals = []
    for i, p in enumerate(simplex):
        v, simplex[i] = F(p)
        vals.append(v)
    while evals < budget:
        order = np.argsort(vals)
        simplex = [simplex[i] for i in order]
        vals = [vals[i] for i in order]
        centroid = np.mean(simplex[:-1], axis=0)
        worst = simplex[-1]
        fr, xr = F(centroid + (centroid - worst))
        if fr < vals[0]:
            fe, xe = F(centroid + 2.0 * (centroid - worst))
            simplex[-1], vals[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < vals[-2]:
            simplex[-1], vals[-1] = xr, fr
        else:
            fc, xc = F(centroid + 0.5 * (worst - centroid)) if fr >= vals[-1] else F(centroid + 0.5 * (xr - centroid))
            if fc < min(fr, vals[-1]):
                simplex[-1], vals[-1] = xc, fc
            else:  # shrink toward the best
                for i in range(1, len(simplex)):
                    v, simplex[i] = F(simplex[0] + 0.5 * (simplex[i] - simplex[0]))
                    vals[i] = v
        if max(np.max(np.abs(s - simplex[0])) for s in simplex[1:]) < 1e-4:
            break
    i = int(np.argmin(vals))
    return simplex[i], float(vals[i]), evals


def duty_penalised(summary: dict, cap_deg: float | None) -> tuple[float, bool]:
    """(ITAE, over the cap): ITAE times 1 + 100 (TV / cap - 1) when the rudder travelled more than ``cap_deg``."""
    itae = summary["itae_deg_s2"]
    over = bool(cap_deg) and summary["rudder_tv_deg"] > cap_deg
    if over:
        itae *= 1.0 + 100.0 * (summary["rudder_tv_deg"] / cap_deg - 1.0)
    return itae, over


def cycle_penalised(itae: float, calm: dict) -> float:
    """ITAE times 10 (1 + tail rudder travel / 1 deg + tail course swing / 0.05 deg) when the calm twin
    limit-cycles (metrics.is_limit_cycle), else unchanged."""
    if is_limit_cycle(calm):
        itae *= 10.0 * (1.0 + calm["tail_rudder_tv_deg"] / LIMIT_CYCLE_RUDDER_TV_DEG
                        + calm["tail_error_p2p_deg"] / LIMIT_CYCLE_ERROR_P2P_DEG)
    return itae


class ItaeObjective:
    """ITAE of an in-process run of ``scenario`` with ``preset`` moved to the given unit-cube point.

    Constraints, the same for every controller (penalties, so Nelder-Mead is pulled back inside):

    * ``max_rudder_tv_deg`` (servo duty): a run whose rudder travels more than that over the run (total
      variation, deg) has its ITAE multiplied by 1 + 100 (TV / cap - 1): 1 % over the cap doubles it.
    * ``no_limit_cycle``: the controller is also run in calm water (usv_mav.experiments.compare.calm_scenario: same boat,
      servo and delay, no disturbance, no noise); if it limit-cycles there (usv_mav.experiments.metrics.is_limit_cycle)
      the ITAE is multiplied by 10 (1 + tail rudder travel / 1 deg + tail course swing / 0.05 deg), which
      still says which of two limit-cycling points is nearer to settling. The calm run is skipped when the
      duty penalty already applies.
    """

    def __init__(self, preset: Preset, scenario: Scenario, max_rudder_tv_deg: float | None = None,
                 no_limit_cycle: bool = False) -> None:
        self.preset, self.scenario = preset, scenario
        self.max_rudder_tv_deg = max_rudder_tv_deg
        self.no_limit_cycle = no_limit_cycle
        self._calm = None
        if no_limit_cycle:
            self._calm = calm_scenario(scenario)
        self.tunables = preset.cls.tunables(preset.params)
        if not self.tunables:
            raise UsageError(f"controller kind {preset.kind!r} declares no tunable parameters")

    def params_at(self, x: np.ndarray) -> dict:
        return {t.key: _from_unit(t, float(u)) for t, u in zip(self.tunables, x)}

    def __call__(self, x: np.ndarray) -> float:
        return self.value_of(self.params_at(x))

    def value_of(self, values: dict) -> float:
        """The objective at these tunable values (edge units), penalties included."""
        try:
            ctrl = self.preset.cls(self.preset.params.replace("<tuner>", **values), self.scenario.controller_vehicle())
            summary = run_inprocess(self.scenario, self.preset, ctrl).summary
            cap = self.max_rudder_tv_deg
            itae, over = duty_penalised(summary, cap)
            if self._calm is not None and not over and math.isfinite(itae):
                itae = cycle_penalised(itae, run_inprocess(self._calm, self.preset, ctrl).summary)
        except (ArithmeticError, ValueError):
            itae = PENALTY
        if not math.isfinite(itae):
            itae = PENALTY
        _count(itae)
        return itae


# Progress shared by the worker processes: evaluations done and best ITAE so far (shared memory, so the
# bar moves with every evaluation, not only when a start finishes). None when not tuning.
_DONE = None
_BEST = None


def _init_progress(done, best) -> None:
    global _DONE, _BEST
    _DONE, _BEST = done, best


def _count(itae: float) -> None:
    if _DONE is None:
        return
    with _DONE.get_lock():
        _DONE.value += 1
    with _BEST.get_lock():
        if itae < _BEST.value:
            _BEST.value = itae


def _start_points(objective: ItaeObjective, starts: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    edge = objective.preset.params.edge
    first = np.array([_to_unit(t, float(edge[t.key])) for t in objective.tunables])
    pts = [np.clip(first, 0, 1)]
    for _ in range(starts - 1):
        pts.append(rng.uniform(0.0, 1.0, size=len(objective.tunables)))
    return pts


def _run_start(job):
    objective, x0, budget = job
    return nelder_mead(objective, x0, budget)


def tune_preset(preset: Preset, scenario: Scenario, budget: int = 120, starts: int = 4, seed: int = 0,
                progress: bool = True, jobs: int = 2, max_rudder_tv_deg: float | None = None,
                no_limit_cycle: bool = False) -> TuneResult:
    """Seeded multi-start search; the budget is split evenly over the starts.

    The result depends only on (preset, scenario, budget, starts, seed): each start is an independent,
    deterministic Nelder-Mead run, so ``jobs`` (worker processes) changes the wall time, never the gains.
    """
    import multiprocessing as mp
    import time

    objective = ItaeObjective(preset, scenario, max_rudder_tv_deg, no_limit_cycle)
    starts = max(1, min(starts, budget))
    per = [budget // starts + (1 if i < budget % starts else 0) for i in range(starts)]
    points = _start_points(objective, starts, seed)
    jobs_list = [(objective, x0, b) for x0, b in zip(points, per)]
    done, best = mp.Value("l", 0), mp.Value("d", math.inf)
    t0 = time.monotonic()
    results: list = [None] * len(jobs_list)
    if jobs > 1 and starts > 1:
        from concurrent.futures import FIRST_COMPLETED, wait

        with ProcessPoolExecutor(max_workers=min(jobs, starts), initializer=_init_progress,
                                 initargs=(done, best)) as ex:
            futures = {ex.submit(_run_start, job): i for i, job in enumerate(jobs_list)}
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                for f in finished:
                    results[futures[f]] = f.result()
                _progress(progress, done.value, budget, best.value, time.monotonic() - t0)
    else:
        _init_progress(done, best)
        try:
            for i, job in enumerate(jobs_list):
                objective_, x0, b = job
                last = [time.monotonic()]

                def f(x, _o=objective_):
                    v = _o(x)
                    now = time.monotonic()
                    if now - last[0] > 0.5:
                        last[0] = now
                        _progress(progress, done.value, budget, best.value, now - t0)
                    return v

                results[i] = nelder_mead(f, x0, b)
        finally:
            _init_progress(None, None)
    _progress(progress, done.value, budget, best.value, time.monotonic() - t0)
    if progress:
        print(file=sys.stderr)
    i_best = min(range(len(results)), key=lambda i: results[i][1])
    x, v, _ = results[i_best]
    check = (constraint_check(preset, scenario, objective.params_at(x), max_rudder_tv_deg, no_limit_cycle)
             if (max_rudder_tv_deg or no_limit_cycle) else {})
    return TuneResult(objective.params_at(x), v, sum(r[2] for r in results),
                      [{"start": i, "itae_deg_s2": r[1], "evaluations": r[2], **objective.params_at(r[0])}
                       for i, r in enumerate(results)], budget, starts, seed, max_rudder_tv_deg, no_limit_cycle,
                      check)


def constraint_check(preset: Preset, scenario: Scenario, values: dict, max_rudder_tv_deg: float | None,
                     no_limit_cycle: bool) -> dict:
    """Re-run the given gains (not counted in the budget) and say whether they meet the constraints: the
    unpenalised ITAE, the rudder travel, the calm-water limit-cycle verdict, and constraints_met."""
    ctrl = preset.cls(preset.params.replace("<check>", **values), scenario.controller_vehicle())
    s = run_inprocess(scenario, preset, ctrl).summary
    lc = is_limit_cycle(run_inprocess(calm_scenario(scenario), preset, ctrl).summary)
    met = (not max_rudder_tv_deg or s["rudder_tv_deg"] <= max_rudder_tv_deg) and not (no_limit_cycle and lc)
    return {"itae_deg_s2": float(f"{s['itae_deg_s2']:.6g}"), "rudder_tv_deg": float(f"{s['rudder_tv_deg']:.6g}"),
            "limit_cycle": bool(lc), "constraints_met": bool(met)}


def _progress(enabled: bool, done: int, total: int, best: float, elapsed_s: float = 0.0) -> None:
    if not enabled:
        return
    width = 30
    filled = int(width * min(done, total) / max(total, 1))
    eta = elapsed_s / done * (total - done) if done else math.nan
    best_txt = f"{best:.2f}" if math.isfinite(best) else "-"
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} evaluations, best ITAE "
                     f"{best_txt}, {elapsed_s:.0f} s elapsed, ~{eta:.0f} s left ")
    sys.stderr.flush()


def entry_value(path: Path, preset: Preset, scenario: Scenario, entry: str | None = None,
                max_rudder_tv_deg: float | None = None, no_limit_cycle: bool = False) -> float | None:
    """The objective (the tuner's: ITAE with the same constraint penalties) of the gains the preset file at
    ``path`` holds for this scenario's entry, re-run now; None when the file has no such entry. So a new
    tuning can be compared with what it would replace, whatever budget found the old one."""
    path = Path(path)
    if not path.is_file():
        return None
    doc = yaml.safe_load(path.read_text()) or {}
    old = ((doc.get("per_scenario") or {}).get(entry or scenario.name)) if isinstance(doc, dict) else None
    if not isinstance(old, dict) or doc.get("kind") != preset.kind:
        return None
    objective = ItaeObjective(preset, scenario, max_rudder_tv_deg, no_limit_cycle)
    known = {t.key for t in objective.tunables}
    return objective.value_of({k: v for k, v in old.items() if k in known})


def tuned_scaling(scenario) -> dict | None:
    """Where gains tuned in ``scenario`` are right (usv_mav.autopilot.scaling.TunedOn): told its vehicle file, on
    its hull with the plant's Delta folded in; None when the plant is the model (Delta 0) or the hull has no
    vehicle file."""
    delta = float(scenario.plant.delta)
    if delta == 0.0 or not scenario.vehicle_name or scenario.nominal_vehicle is not None:
        return None
    return {"hull": scenario.vehicle_name, "plant_delta": delta}


def write_preset(path: Path, preset: Preset, result: TuneResult, scenario_name: str, name: str | None = None,
                 merge: bool = True, entry: str | None = None, record: dict | None = None,
                 scaling: dict | None = None) -> None:
    """Write (or update the per_scenario entry of) a tuned preset YAML, atomically.

    The entry is named after the scenario (so runs of that scenario use it) unless ``entry`` names it
    otherwise (e.g. a constrained variant, run as ``PRESET@ENTRY`` by ``usv-sitl compare``). ``scaling``
    (:func:`tuned_scaling`) is written where the file states none yet."""
    key = entry or scenario_name
    path = Path(path)
    doc = {}
    if merge and path.is_file():
        doc = yaml.safe_load(path.read_text()) or {}
    how = (f"on campaign {record['campaign']} ({record.get('optimiser', 'optuna TPE')} on the mean ITAE relative "
           f"to {record['reference']})"
           if record is not None and "campaign" in record else "(seeded multi-start Nelder-Mead on ITAE)")
    doc.setdefault("description", f"{name or path.stem}: {preset.kind} tuned by usv-sitl tune {how}.")
    doc["kind"] = preset.kind
    if scaling is not None:
        doc.setdefault("scaling", dict(scaling))
    doc.setdefault("params", {k: v for k, v in preset.params.edge.items()})
    per = doc.setdefault("per_scenario", {}) or {}
    # Full precision: on a sensitive closed loop (vbac on the realistic boat) rounding the gains to 6 digits
    # moves ITAE by several per cent, and the file must reproduce what the tuner found.
    per[key] = {k: float(v) for k, v in result.best_params.items()}
    doc["per_scenario"] = per
    tuning = doc.setdefault("tuning", {}) or {}
    if record is not None:  # a campaign tuning's own record
        rec = dict(record)
    else:
        rec = {"budget": result.budget, "evaluations": result.evaluations, "starts": result.starts,
               "seed": result.seed, "itae_deg_s2": float(f"{result.best_value:.6g}")}
        if key != scenario_name:
            rec["scenario"] = scenario_name
        if result.max_rudder_tv_deg:
            rec["max_rudder_tv_deg"] = float(result.max_rudder_tv_deg)
        if result.no_limit_cycle:
            rec["no_limit_cycle"] = True
        if result.check:
            rec["check"] = dict(result.check)
    tuning[key] = rec
    doc["tuning"] = tuning
    header = "# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.\n"
    atomic_write_text(path, header + yaml.safe_dump(doc, sort_keys=False))
