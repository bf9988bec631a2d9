"""usv-sitl tune --campaign: one objective for every controller over a train campaign, seeded, the same
gains whatever the number of workers, the budget counted exactly; a heldout campaign is refused."""

from __future__ import annotations


import pytest
import yaml

from tests.helpers import printed_vbac
from tests.integration.test_campaign import small
from usv_mav.autopilot.presets import load_preset
from usv_mav.cli.sitl import main
from usv_mav.common.errors import UsageError
from usv_mav.experiments.campaign.spec import load_campaign
from usv_mav.experiments.campaign.tuning import tune_on_campaign
from usv_mav.experiments.compare import load_spec


def test_a_heldout_campaign_is_refused(tmp_path, capsys):
    with pytest.raises(UsageError, match="no tuning may read a heldout campaign"):
        tune_on_campaign(load_preset("pid-tuned"), load_campaign("heldout"), budget=1)
    spec = small(tmp_path, n=3, role="heldout", name="held")
    assert main(["tune", "--campaign", str(spec), "--controller", "pid-tuned", "--budget", "2", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "role heldout" in err and str(spec) in err


def test_same_seed_same_gains_whatever_the_workers_and_the_budget_is_exact(tmp_path):
    spec = load_campaign(small(tmp_path, n=3))
    preset = load_preset("pid-tuned")
    a = tune_on_campaign(preset, spec, budget=5, seed=1, workers=1, progress=False)
    b = tune_on_campaign(preset, spec, budget=5, seed=1, workers=2, progress=False)
    c = tune_on_campaign(preset, spec, budget=5, seed=2, workers=1, progress=False)
    assert a.best_params == b.best_params and a.best_value == b.best_value
    assert a.evaluations == 5 and c.best_params != a.best_params
    lo_hi = {t.key: (t.lo, t.hi) for t in preset.cls.TUNABLES}
    assert all(lo_hi[k][0] <= v <= lo_hi[k][1] for k, v in a.best_params.items())
    # trial 0 is the preset's own gains, so the result is never worse than them on this objective
    own = tune_on_campaign(preset, spec, budget=1, seed=1, workers=1, progress=False)
    assert own.best_params == pytest.approx({k: preset.params.edge[k] for k in lo_hi})
    assert a.best_value <= own.best_value and a.check["objective"] == pytest.approx(a.best_value, rel=1e-5)


def test_the_tuned_set_is_written_as_the_campaigns_entry_and_runs_as_preset_at_campaign(tmp_path, capsys):
    spec = small(tmp_path, n=2, name="camp")
    out = tmp_path / "pid-camp.yaml"
    assert main(["tune", "--campaign", str(spec), "--controller", "pid-tuned", "--budget", "3", "--quiet",
                 "--out", str(out), "--workers", "1"]) == 0
    assert "constraints" in capsys.readouterr().out
    doc = yaml.safe_load(out.read_text())
    rec = doc["tuning"]["camp"]
    assert rec["campaign"] == "camp" and rec["budget"] == rec["evaluations"] == 3 and rec["optimiser"] == "optuna TPE"
    assert (tmp_path / "pid-camp.yaml.optuna.log").stat().st_size > 0
    preset, tuned_on = load_spec(f"{out}@camp", "realistic")
    assert tuned_on == "camp" and preset.params.edge["kp"] == doc["per_scenario"]["camp"]["kp"]
    # a re-run resumes the journal: the budget is already spent, nothing more is evaluated
    assert main(["tune", "--campaign", str(spec), "--controller", "pid-tuned", "--budget", "3", "--quiet",
                 "--out", str(out), "--workers", "1"]) == 0
    assert yaml.safe_load(out.read_text())["per_scenario"]["camp"] == doc["per_scenario"]["camp"]


def test_starts_are_the_single_studies_of_consecutive_seeds_and_the_lowest_j_is_kept(tmp_path, capsys):
    """--starts K splits --budget over K studies seeded seed..seed+K-1: start k is, trial for trial, the single
    study of its seed with its share of the budget, and the lowest J of them is what is written."""
    spec = load_campaign(small(tmp_path, n=3))
    preset = load_preset("pid-tuned")
    singles = [tune_on_campaign(preset, spec, budget=3, seed=s, workers=1, progress=False) for s in (4, 5, 6)]
    multi = tune_on_campaign(preset, spec, budget=9, seed=4, workers=1, progress=False, starts=3)
    assert [p["seed"] for p in multi.per_start] == [4, 5, 6] and multi.evaluations == multi.budget == 9
    assert [p["objective"] for p in multi.per_start] == [float(f"{r.best_value:.6g}") for r in singles]
    best = min(singles, key=lambda r: r.best_value)
    assert multi.best_value == best.best_value == min(r.best_value for r in singles)
    assert multi.best_params == best.best_params and multi.seed == best.seed
    with pytest.raises(UsageError, match="--budget = 2 with --starts = 3"):
        tune_on_campaign(preset, spec, budget=2, seed=4, workers=1, progress=False, starts=3)
    out = tmp_path / "pid-multi.yaml"
    assert main(["tune", "--campaign", str(spec.source), "--controller", "pid-tuned", "--budget", "4", "--starts",
                 "2", "--seed", "4", "--quiet", "--out", str(out), "--workers", "1"]) == 0
    assert "starts: seed 4 J" in capsys.readouterr().out
    rec = next(iter(yaml.safe_load(out.read_text())["tuning"].values()))
    assert [p["seed"] for p in rec["starts"]] == [4, 5] and rec["evaluations"] == 4


def test_refine_walks_down_from_the_best_start_within_the_budget_and_a_resume_replays_it(tmp_path, capsys):
    """--refine R takes R evaluations out of --budget for Nelder-Mead from the best start's point: the starts
    are the studies of the budget left, the result is never worse than their best and better here (the
    simplex's first moves go downhill from a TPE point), the count stays exact, and a re-run replays the
    journal (no new evaluation) to the same gains."""
    from usv_mav.experiments.campaign import tuning

    spec = load_campaign(small(tmp_path, n=3))
    preset = load_preset("pid-tuned")
    # the default budget of 500 deg per 100 s: no point of this small search is within it, so the simplex
    # (which ranks by violation first) finds nothing feasible to accept and the start's best stands
    capped = dict(seed=4, workers=1, progress=False, starts=2)
    plain = tune_on_campaign(preset, spec, budget=6, **capped)
    assert not plain.check["constraints_met"]
    barred = tune_on_campaign(preset, spec, budget=16, refine=10, **capped)
    assert barred.refined["improved"] is False and barred.best_params == plain.best_params
    # no rudder budget: the simplex walks downhill
    free = dict(seed=4, workers=1, progress=False, starts=2, max_rudder_tv_deg=None)
    plain = tune_on_campaign(preset, spec, budget=6, **free)
    journal = tmp_path / "r.optuna.log"
    ref = tune_on_campaign(preset, spec, budget=16, refine=10, journal=journal, **free)
    assert ref.per_start == plain.per_start and ref.seed == plain.seed and ref.evaluations == 16
    assert ref.refined["from_seed"] == plain.seed and ref.refined["evaluations"] == 10
    assert ref.best_value < 0.99 * plain.best_value and ref.refined["objective"] == float(f"{ref.best_value:.6g}")
    assert ref.refined["improved"] and ref.check["constraints_met"]
    assert ref.check["objective"] == pytest.approx(ref.best_value, rel=1e-5)
    calls = []
    real = tuning._per_condition
    tuning._per_condition = lambda *a: calls.append(a[2]) or real(*a)
    try:
        again = tune_on_campaign(preset, spec, budget=16, refine=10, journal=journal, **free)
    finally:
        tuning._per_condition = real
    assert again.best_params == ref.best_params and again.best_value == ref.best_value
    assert len(calls) == 2  # the reference and the check: every trial came from the journal
    with pytest.raises(UsageError, match="--refine = 15 with --budget = 16 and --starts = 2"):
        tune_on_campaign(preset, spec, budget=16, seed=4, workers=1, progress=False, starts=2, refine=15)
    out = tmp_path / "pid-ref.yaml"
    assert main(["tune", "--campaign", str(spec.source), "--controller", "pid-tuned", "--budget", "6", "--refine",
                 "3", "--quiet", "--out", str(out), "--workers", "1"]) == 0
    assert "refine: Nelder-Mead from seed 0's best, 3 evaluations" in capsys.readouterr().out
    rec = next(iter(yaml.safe_load(out.read_text())["tuning"].values()))
    assert rec["optimiser"] == "optuna TPE + Nelder-Mead" and rec["refine"]["evaluations"] == 3
    assert rec["evaluations"] == 6
    assert main(["tune", "--scenario", "weak", "--refine", "3", "--budget", "2", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--refine = 3" in err


def test_the_last_pick_follows_debs_rules():
    """Feasible beats infeasible whatever the J; between two feasible points the lower J."""
    from usv_mav.experiments.campaign.tuning import refined_wins
    from usv_mav.experiments.tune import PENALTY

    assert refined_wins(1.233, 1.196, 0.047)              # the start is over the budget: the feasible one wins
    assert not refined_wins(1.233, 1.196, 0.0)            # both feasible: the lower J
    assert refined_wins(1.1, 1.196, 0.0)
    assert not refined_wins(PENALTY + 0.01, 1.196, 0.047)  # nothing feasible found: the start stands


def test_validate_counts_calm_cycles_in_the_next_train_conditions_and_keeps_the_starts_best_if_more_robust(
        tmp_path, monkeypatch, capsys):
    """--validate N runs the kept gains' calm twins in train conditions n .. n + N - 1 (after the n tuned on,
    past the spec's own count) and counts the limit cycles as metrics.is_limit_cycle does; where the
    refinement's point cycles in more of them than the starts' best, the starts' best is kept."""
    from usv_mav.experiments import metrics
    from usv_mav.experiments.campaign import tuning
    from usv_mav.experiments.campaign.backends import Backend
    from usv_mav.experiments.compare import calm_scenario
    from usv_mav.experiments.sim import run_inprocess

    spec = load_campaign(small(tmp_path, n=3))
    # the printed design without the servo repairs of vbac-paper: it limit-cycles in some calm twins
    paper = printed_vbac()
    direct = [metrics.is_limit_cycle(run_inprocess(calm_scenario(spec.scenario(spec.condition(i))), paper,
                                                   replay=False).summary) for i in range(3, 9)]
    with Backend("local", 2, None) as be:
        assert tuning._validation_cycles(be, spec, paper, 3, 6) == sum(direct) > 0
    preset = load_preset("pid-tuned")
    free = dict(seed=4, workers=1, progress=False, starts=2, max_rudder_tv_deg=None)
    plain = tune_on_campaign(preset, spec, budget=6, **free)
    ref = tune_on_campaign(preset, spec, budget=16, refine=10, **free)
    ok = tune_on_campaign(preset, spec, budget=16, refine=10, validate=4, **free)
    assert ok.validated["first_condition"] == 3 and ok.validated["conditions"] == 4
    # the refined point passes (pid-tuned settles in these calm twins): kept, checked first and alone
    assert ok.validated["limit_cycles"] == 0 and ok.validated["kept_rank"] == 0
    assert ok.best_params == ref.best_params and ok.validated["checked"] == 1
    # a refined point that cycles more than the starts' best gives way to it
    real = tuning._validation_cycles
    monkeypatch.setattr(tuning, "_validation_cycles",
                        lambda be, s, p, first, count: 0 if p.params.edge["kp"] == plain.best_params["kp"] else 2)
    back = tune_on_campaign(preset, spec, budget=16, refine=10, validate=4, **free)
    assert back.best_params == plain.best_params and back.best_value == plain.best_value
    assert back.validated == {"first_condition": 3, "conditions": 4, "checked": 2, "kept_rank": 1,
                              "limit_cycles": 0, "objective": float(f"{plain.best_value:.6g}")}
    assert back.refined["kept"] is False and back.check["objective"] == pytest.approx(plain.best_value, rel=1e-5)
    monkeypatch.setattr(tuning, "_validation_cycles", real)
    with pytest.raises(UsageError, match="--validate = -1"):
        tune_on_campaign(preset, spec, budget=6, validate=-1, **free)
    assert main(["tune", "--scenario", "weak", "--validate", "3", "--budget", "2", "--quiet"]) == 2
    assert "--validate = 3" in capsys.readouterr().err
