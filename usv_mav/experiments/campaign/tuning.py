"""Tuning on a campaign (``usv-sitl tune --campaign SPEC``): one robust objective, the same for every controller.

    J(gains) = mean over the campaign's conditions of  penalised ITAE(gains, condition) / ITAE(reference, condition)

The reference is the spec's ``reference`` preset (default ``cascade-defaults``, the bundled reference
configs/references/cascade-defaults.yaml: ArduPilot's steering cascade with its default gains, nobody's tuned
gains), run once per condition, so every condition weighs the same whatever its course change or sea. The
constraints are checked per condition with the single-scenario tuner's penalties
(usv_mav.experiments.tune.duty_penalised, cycle_penalised): the rudder-travel budget of a run (given per
100 s, scaled to the run's duration) and no limit cycle in the condition's calm twin. A run that blows up
counts as tune.PENALTY, and so does a run in which the autopilot core had to intervene (its controller's
state went non-finite or past its bounds, so it was reset; or a measurement was dropped): the compiled
loop stops there (usv_mav.experiments.sim.AutopilotIntervened) instead of replaying the run on the plain
path, which would cost 30x more for gains that are unacceptable anyway. The same rule for every kind.

The optimiser is Optuna's TPE sampler, seeded, over the controller's declared TUNABLES (their bounds, log
scale where declared), with the preset's own values as trial 0 and ``--budget`` trials (objective
evaluations: each one runs every condition, in parallel on the campaign backends). Why Optuna rather than
scipy.optimize or our Nelder-Mead: the objective is a noisy, non-smooth mean over limit-cycle penalties in
up to 9 dimensions, where a model-based global sampler uses a fixed budget better than a simplex that
stalls in the first basin it finds (``--refine`` then spends part of the budget on that simplex, started in
the basin TPE found: the two do different jobs); Optuna takes bounds and log scales as declared, is seeded, counts the
budget exactly, and keeps every trial in a journal file (``OUT.optuna.log``) that a re-run resumes.
Trials run one after another and the parallelism is over the conditions of a trial, so the sampler sees
the same history whatever the number of workers: the same seed, budget and spec give the same gains.
(A start resumed midway continues from the journal, but TPE's random state is not in it: it is not
bit-identical to an uninterrupted one. A start the journal holds complete is taken as it is.)

A ``heldout`` campaign is refused: nothing tuned may read it.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from ...autopilot.presets import Preset
from ...common.errors import UsageError
from ..compare import calm_scenario, load_spec
from ..metrics import is_limit_cycle
from ..sim import run_inprocess
from ..tune import PENALTY, TuneResult, _from_unit, _to_unit, cycle_penalised, duty_penalised, nelder_mead
from .backends import Backend
from .spec import CampaignSpec

CHUNK = 4  # conditions per task
REFINE_STEP = 0.1  # --refine's first simplex edge, in the unit cube of the tunables' bounds


def refuse_heldout(spec: CampaignSpec) -> None:
    if spec.role == "heldout":
        raise UsageError(f"--campaign = {spec.source!r}: role heldout: no tuning may read a heldout campaign "
                         f"(tune on a train campaign, report on the heldout one)")


def _evaluate(shared, conds: list[int]) -> list[dict]:
    """Per condition: ITAE, the penalised ITAE, rudder travel and the calm verdict of one candidate preset."""
    spec, preset, cap_per_100s, no_limit_cycle = shared
    out = []
    for ci in conds:
        scen = spec.scenario(spec.condition(ci))
        if preset is None:  # the reference, as the spec names it
            p, _ = load_spec(spec.reference, scen.name)
        else:
            p = preset
        rec = {"condition_index": ci, "itae_deg_s2": math.nan, "penalised": PENALTY, "rudder_tv_deg": math.nan,
               "over_budget": False, "limit_cycle": False, "tv_excess": 0.0}
        try:
            s = run_inprocess(scen, p, replay=False).summary
            cap = cap_per_100s * s["duration_s"] / 100.0 if cap_per_100s else None
            itae, over = duty_penalised(s, cap)
            rec.update(itae_deg_s2=s["itae_deg_s2"], rudder_tv_deg=s["rudder_tv_deg"], over_budget=over,
                       tv_excess=max(0.0, s["rudder_tv_deg"] / cap - 1.0) if over else 0.0)
            if no_limit_cycle and not over and math.isfinite(itae):
                calm = run_inprocess(calm_scenario(scen), p, replay=False).summary
                rec["limit_cycle"] = is_limit_cycle(calm)
                itae = cycle_penalised(itae, calm)
            rec["penalised"] = itae if math.isfinite(itae) else PENALTY
        except (ArithmeticError, ValueError):
            pass
        out.append(rec)
    return out


def _calm_cycles(shared, conds: list[int]) -> list[dict]:
    """Per condition: does the candidate limit-cycle in the condition's calm twin (metrics.is_limit_cycle)?
    A run that blows up counts as a cycle."""
    spec, preset = shared
    out = []
    for ci in conds:
        try:
            lc = is_limit_cycle(run_inprocess(calm_scenario(spec.scenario(spec.condition(ci))), preset,
                                              replay=False).summary)
        except (ArithmeticError, ValueError):
            lc = True
        out.append({"condition_index": ci, "limit_cycle": bool(lc)})
    return out


def _validation_cycles(be: Backend, spec, preset, first: int, count: int) -> int:
    """How many of the train stream's conditions first .. first + count - 1 ``preset`` limit-cycles in."""
    return sum(r["limit_cycle"] for item in be.imap(_calm_cycles, (spec, preset), _chunks(first, first + count))
               if item is not None for r in item[1])


def _chunks(first: int, stop: int) -> list[list[int]]:
    """Condition indices first .. stop - 1 in tasks of CHUNK."""
    return [list(range(i, min(stop, i + CHUNK))) for i in range(first, stop, CHUNK)]


def _per_condition(be: Backend, spec, preset, cap, no_lc, n: int) -> list[dict]:
    chunks = _chunks(0, n)
    got: list = [None] * len(chunks)
    for item in be.imap(_evaluate, (spec, preset, cap, no_lc), chunks):
        if item is not None:
            got[item[0]] = item[1]
    return [r for chunk in got for r in chunk]


def refined_wins(refined: float, start_j: float, start_violation: float) -> bool:
    """Deb's feasibility rules for the last pick: the refinement's best (``refined``, PENALTY + violation
    where it is infeasible) replaces the start's best (J ``start_j``, ``start_violation``) where it is
    feasible and the start is not, or both are and it is lower."""
    return refined < PENALTY and (start_violation > 0.0 or refined < start_j)


def _split(budget: int, starts: int) -> list[int]:
    """``budget`` evaluations in all over ``starts`` independent studies, as evenly as they go."""
    if starts < 1 or budget < starts:
        raise UsageError(f"--budget = {budget} with --starts = {starts}: each start needs at least one "
                         f"evaluation (--budget >= --starts >= 1)")
    return [budget // starts + (1 if k < budget % starts else 0) for k in range(starts)]


def tune_on_campaign(preset: Preset, spec: CampaignSpec, budget: int = 100, seed: int = 0,
                     max_rudder_tv_deg: float | None = 500.0, no_limit_cycle: bool = True, backend: str = "local",
                     workers: int | None = None, address: str | None = None, n_conditions: int | None = None,
                     journal: Path | None = None, progress: bool = True, starts: int = 1,
                     refine: int = 0, validate: int = 0) -> TuneResult:
    """Minimise J over ``preset``'s TUNABLES with ``budget`` evaluations; returns the best gains and a check.

    ``max_rudder_tv_deg`` is per 100 s of run (None: no budget). ``starts`` > 1 splits the budget over that
    many independent TPE studies seeded ``seed``, ``seed + 1``, ... (each one begins at the preset's own
    values) and keeps the one with the lowest J: one study's best depends on its seed's luck (docs/comparison.md,
    "the tuner's luck"), and restarts are the plain remedy for a stochastic search. Start k with its share of
    the budget is the single study of seed ``seed + k``, trial for trial.

    ``refine`` > 0 takes that many evaluations out of the budget for a local search after the starts: Nelder-
    Mead (usv_mav.experiments.tune.nelder_mead, the scenario tuner's) in the unit cube from the best start's
    point, simplex edge REFINE_STEP. TPE places its last trials where its density model says, which with
    80 trials in 9 dimensions is still far from the basin's floor (docs/comparison.md, "the tuner's luck"):
    the global search picks the basin, the simplex walks down it. The simplex ranks points by Deb's feasibility rules
    (its first point, the start's best, is evaluated again for that verdict), so what it returns meets the
    constraints wherever it found a point that does; by the same rules it replaces the start's best with
    its own where that is feasible and the start's is not, or both are and its J is lower. Nelder-Mead is
    deterministic, so the refinement is too; its trials are journaled as the study ``...-refine`` (with
    their verdict) and replayed on a resume.

    ``validate`` > 0 checks the kept point in the calm twins of the train stream's next ``validate``
    conditions (indices n .. n + validate - 1, after the n tuned on; the stream goes on past the spec's own
    count, still disjoint from heldout by construction). The calm-water rule inside the objective sees only
    n conditions, and a local search walks to the edge of what those allow: where the refinement's point
    limit-cycles in more of them than the starts' best, the starts' best is kept (the refinement is accepted
    only if it is no less robust; its neighbours are no remedy, they share its edge). A start that broke a
    constraint on the tuned conditions adds that violation to its cycles (Deb's rules). Only the calm runs,
    so a candidate costs a fraction of the tuning."""
    import optuna

    refuse_heldout(spec)
    tunables = preset.cls.tunables(preset.params)
    if not tunables:
        raise UsageError(f"controller kind {preset.kind!r} declares no tunable parameters")
    if validate < 0:
        raise UsageError(f"--validate = {validate}: a number of further train conditions, 0 (none) or more")
    if refine < 0 or (refine > 0 and refine > budget - starts):
        raise UsageError(f"--refine = {refine} with --budget = {budget} and --starts = {starts}: the refinement "
                         f"takes its evaluations out of the budget (0 <= --refine <= --budget - --starts)")
    shares = _split(budget - refine, starts)
    n = spec.n_conditions if n_conditions is None else min(n_conditions, spec.n_conditions)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    dists = {t.key: optuna.distributions.FloatDistribution(t.lo, t.hi, log=t.log) for t in tunables}
    storage = None
    if journal is not None:
        from optuna.storages.journal import JournalFileBackend

        storage = optuna.storages.JournalStorage(JournalFileBackend(str(journal)))
    t0 = time.monotonic()
    studies = []
    ran = 0  # evaluations run by this call (a resumed journal's are not), for the time left
    with Backend(backend, workers, address) as be:
        ref = _per_condition(be, spec, None, None, False, n)
        ref_itae = [r["itae_deg_s2"] for r in ref]
        if not all(math.isfinite(x) and x > 0 for x in ref_itae):
            raise UsageError(f"reference {spec.reference!r} gives no finite ITAE on some condition; choose another")

        def evaluate(params: dict) -> tuple[float, float]:
            """(J, violation): the violation sums, over the conditions, the relative excess over the rudder
            budget, 1 per calm-water limit cycle and 1 per blow-up; 0 where every constraint holds."""
            cand = dataclasses.replace(preset, params=preset.params.replace("<tuner>", **params))
            per = _per_condition(be, spec, cand, max_rudder_tv_deg, no_limit_cycle, n)
            viol = sum(r["tv_excess"] + r["limit_cycle"] + (r["penalised"] >= PENALTY) for r in per)
            return sum(r["penalised"] / x for r, x in zip(per, ref_itae)) / n, float(viol)

        def objective(params: dict) -> float:
            return evaluate(params)[0]

        for k, share in enumerate(shares):
            s = seed + k
            study = optuna.create_study(study_name=f"{preset.kind}-on-{spec.name}-seed{s}", storage=storage,
                                        sampler=optuna.samplers.TPESampler(seed=s), direction="minimize",
                                        load_if_exists=True)
            if not study.trials:
                edge = preset.params.edge
                study.enqueue_trial({t.key: _from_unit(t, _to_unit(t, float(edge[t.key]))) for t in tunables})
            done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
            for j in range(len(done), share):
                trial = study.ask(dists)
                study.tell(trial, objective(trial.params))
                ran += 1
                if progress:
                    el = time.monotonic() - t0
                    left = el / ran * (share - j - 1 + sum(shares[k + 1:]))  # as if later starts resume nothing
                    tag = f"start {k + 1}/{starts}: " if starts > 1 else ""
                    sys.stderr.write(f"\r{tag}{j + 1}/{share} evaluations x {n} conditions, best J "
                                     f"{study.best_value:.4g}, {el:.0f} s elapsed, ~{left:.0f} s left ")
                    sys.stderr.flush()
            studies.append((s, study))
        if progress:
            print(file=sys.stderr)
        best_seed, study = min(studies, key=lambda x: (x[1].best_value, x[0]))
        best = {t.key: float(study.best_params[t.key]) for t in tunables}
        best_value = float(study.best_value)
        start_pick = (best_value, dict(best))
        refined = None
        if refine:
            rstudy = optuna.create_study(study_name=f"{preset.kind}-on-{spec.name}-seed{best_seed}-refine",
                                         storage=storage, direction="minimize", load_if_exists=True)
            logged = [t for t in rstudy.trials if t.state == optuna.trial.TrialState.COMPLETE]
            used = 0
            start_violation = 0.0  # the start's best, as the simplex's first point finds it

            def f(x) -> float:
                """J where every constraint holds, else PENALTY + the violation: Deb's feasibility rules (Deb
                2000, "An efficient constraint handling method for genetic algorithms", Comput. Methods Appl.
                Mech. Engrg. 186) as one number: a feasible point beats an infeasible one, of two infeasible
                points the smaller violation wins. The penalties that guide TPE are soft (0.1 % over the rudder
                budget costs 10 %) and a simplex would settle just across that edge; from a start that is a
                little over, the simplex first walks back inside."""
                nonlocal used, ran, start_violation
                params = {t.key: _from_unit(t, float(u)) for t, u in zip(tunables, x)}
                used += 1
                if used <= len(logged):  # a resume: Nelder-Mead asks again what it asked before
                    t = logged[used - 1]
                    v, viol = float(t.value), float(t.user_attrs["violation"])
                else:
                    v, viol = evaluate(params)
                    rstudy.add_trial(optuna.trial.create_trial(params=params, distributions=dists, value=v,
                                                               user_attrs={"violation": viol}))
                    ran += 1
                    if progress:
                        el = time.monotonic() - t0
                        sys.stderr.write(f"\rrefine: {used}/{refine} evaluations x {n} conditions, J {v:.4g}, "
                                         f"{el:.0f} s elapsed, ~{el / ran * (refine - used):.0f} s left ")
                        sys.stderr.flush()
                if used == 1:
                    start_violation = viol
                return v if viol == 0.0 else PENALTY + viol

            x0 = np.array([_to_unit(t, best[t.key]) for t in tunables])
            x, v, _ = nelder_mead(f, x0, refine, REFINE_STEP)
            improved = refined_wins(v, best_value, start_violation)
            refined = {"from_seed": best_seed, "evaluations": used, "step": REFINE_STEP,
                       "objective": float(f"{v if improved else best_value:.6g}"), "improved": bool(improved)}
            if improved:
                best = {t.key: _from_unit(t, float(u)) for t, u in zip(tunables, x)}
                best_value = v
            if progress:
                print(file=sys.stderr)
        validated = None
        if validate:
            # The kept point, then (where the refinement replaced it) the starts' best.
            # Deb's rules once more: the violation is the tuned conditions' (0 for a refined point) plus the
            # cycles in the further ones; the smaller wins, a tie goes to the kept point.
            cands = [(best_value, best, 0.0)]
            if refined and refined["improved"]:
                cands.append((*start_pick, start_violation))
            tried = []
            for rank, (j, params, viol) in enumerate(cands):
                cyc = _validation_cycles(be, spec, dataclasses.replace(
                    preset, params=preset.params.replace("<validate>", **params)), n, validate)
                tried.append((cyc + viol, rank, cyc, j, params))
                if progress:
                    sys.stderr.write(f"validate: candidate {rank + 1} (J {j:.4g}) limit-cycles in {cyc} of "
                                     f"{validate} further train conditions\n")
                if cyc == 0:
                    break
            _, rank, cyc, best_value, best = min(tried, key=lambda x: (x[0], x[1]))
            if rank:
                refined["kept"] = False
            validated = {"first_condition": n, "conditions": validate, "checked": len(tried), "kept_rank": rank,
                         "limit_cycles": cyc, "objective": float(f"{best_value:.6g}")}
        cand = dataclasses.replace(preset, params=preset.params.replace("<check>", **best))
        per = _per_condition(be, spec, cand, max_rudder_tv_deg, True, n)
    check = {
        "objective": float(f"{sum(r['penalised'] / x for r, x in zip(per, ref_itae)) / n:.6g}"),
        "itae_ratio_to_reference_mean": float(f"{sum(r['itae_deg_s2'] / x for r, x in zip(per, ref_itae)) / n:.6g}"),
        "limit_cycle_share": sum(r["limit_cycle"] for r in per) / n,
        "over_budget_share": sum(r["over_budget"] for r in per) / n,
    }
    check["constraints_met"] = check["limit_cycle_share"] == 0 and check["over_budget_share"] == 0
    per_start = [{"seed": s, "evaluations": len([t for t in st.trials if t.state == optuna.trial.TrialState.COMPLETE]),
                  "objective": float(f"{st.best_value:.6g}")} for s, st in studies]
    evaluations = sum(p["evaluations"] for p in per_start) + (refined["evaluations"] if refined else 0)
    return TuneResult(best, best_value, evaluations, per_start, budget, starts, best_seed, max_rudder_tv_deg,
                      no_limit_cycle, check, refined, validated)
