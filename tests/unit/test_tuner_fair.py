"""The one tuner: reproducible for a seed, the same procedure and budget for every controller, and a PID
at least as good as any hand-tuned one in the repository."""


import pytest
import yaml

from sim_vehicle.scenario import load_scenario
from tests.helpers import ROOT
from usv_mav.autopilot.presets import Preset, load_preset
from usv_mav.common.configfiles import available
from usv_mav.control import CONTROLLERS
from usv_mav.experiments.sim import run_inprocess
from usv_mav.experiments.tune import tune_preset, write_preset

TUNED = ("pid-tuned", "cascade-tuned", "adrc-tuned", "vbac-tuned")


def short(name="realistic", duration=8.0):
    return load_scenario(name).with_overrides(duration_s=duration)


def itae(scen, preset):
    return run_inprocess(scen, preset).summary["itae_deg_s2"]


def test_same_seed_same_gains_whatever_the_worker_count():
    scen = short()
    preset = load_preset("adrc")
    a = tune_preset(preset, scen, budget=14, starts=2, seed=3, progress=False, jobs=2)
    b = tune_preset(preset, scen, budget=14, starts=2, seed=3, progress=False, jobs=1)
    assert a.best_params == b.best_params and a.best_value == b.best_value
    assert a.evaluations == b.evaluations <= 14
    # the tuned gains reproduce the reported ITAE when run again
    again = itae(scen, Preset("x", "adrc", preset.cls, preset.params.replace("<t>", **a.best_params)))
    assert again == pytest.approx(a.best_value, rel=1e-12)
    # another seed draws other starts (start 0, the preset's own values, is common to all seeds)
    c = tune_preset(preset, scen, budget=14, starts=2, seed=4, progress=False, jobs=1)
    assert [s["wo_rad_s"] for s in c.per_start][1] != [s["wo_rad_s"] for s in a.per_start][1]


def test_tuner_improves_on_the_hand_tuned_pid_and_never_returns_worse():
    scen = short(duration=10.0)
    hand = load_preset("pid-paper")
    res = tune_preset(hand, scen, budget=20, starts=2, seed=0, progress=False, jobs=1)
    base = itae(scen, hand)
    assert res.best_value <= base  # start 0 is the hand-tuned gains: never worse ...
    assert res.best_value < 0.7 * base  # ... and a real improvement even with 20 evaluations


@pytest.mark.parametrize("scenario", ["realistic", "strong-realistic"])
def test_bundled_tuned_pid_beats_every_hand_tuned_pid_in_the_repository(scenario):
    scen = load_scenario(scenario)
    hand = [n for n in available("controllers")
            if load_preset(n).kind == "pid" and not n.endswith("-tuned")]
    assert "pid-paper" in hand
    tuned = itae(scen, load_preset("pid-tuned", scenario))
    for name in hand:
        assert tuned <= itae(scen, load_preset(name, scenario)), name


def test_every_tuned_preset_got_the_same_budget_starts_and_seed_per_scenario():
    records = {}
    for name in TUNED:
        path = ROOT / "configs" / "controllers" / f"{name}.yaml"
        doc = yaml.safe_load(path.read_text())
        assert doc["kind"] == name.removesuffix("-tuned")
        for scen, rec in (doc.get("tuning") or {}).items():
            records.setdefault(scen, {})[name] = (rec["budget"], rec["starts"], rec["seed"])
            assert rec["evaluations"] <= rec["budget"]
            assert scen in doc["per_scenario"]
    for scen in ("realistic", "strong-realistic"):
        assert set(records.get(scen, {})) == set(TUNED), scen  # every controller was tuned there ...
        assert len(set(records[scen].values())) == 1, records[scen]  # ... with one budget, starts, seed


def test_tuned_entries_only_move_declared_tunables():
    for name in TUNED:
        preset = load_preset(name)
        tunables = CONTROLLERS.get(preset.kind).tunables(preset.params)
        keys = {t.key for t in tunables}
        for scen, entry in preset.per_scenario.items():
            assert set(entry) <= keys, (name, scen)
            for t in tunables:
                if t.key in entry:
                    assert t.lo <= entry[t.key] <= t.hi, (name, scen, t.key)


def test_writing_a_preset_merges_scenarios_and_records_the_search(tmp_path):
    scen = short(duration=4.0)
    preset = load_preset("cascade")
    out = tmp_path / "c.yaml"
    r1 = tune_preset(preset, scen, budget=8, starts=1, seed=0, progress=False, jobs=1)
    write_preset(out, preset, r1, "realistic", "c")
    r2 = tune_preset(preset, short("strong-realistic", 4.0), budget=8, starts=1, seed=0, progress=False, jobs=1)
    write_preset(out, preset, r2, "strong-realistic", "c")
    doc = yaml.safe_load(out.read_text())
    assert set(doc["per_scenario"]) == {"realistic", "strong-realistic"}
    assert doc["tuning"]["realistic"]["evaluations"] == r1.evaluations
    loaded = load_preset(str(out), "strong-realistic")
    for k, v in r2.best_params.items():
        assert loaded.params.edge[k] == pytest.approx(v, rel=1e-5)


def test_vbac_tunes_what_reaches_its_rudder_and_as_many_as_before_plus_the_governor():
    cls = CONTROLLERS.get("vbac")
    paper = load_preset("vbac-paper").params
    keys = [t.key for t in cls.tunables(paper)]
    assert "k1" in keys and "k2" in keys and "kf_d_walk_deg_s2" not in keys
    boat = load_preset("vbac").params  # the filter's disturbance in the law, the duty governor on
    boat_keys = [t.key for t in cls.tunables(boat)]
    assert "k1" not in boat_keys and "kf_d_walk_deg_s2" in boat_keys and "kf_rate_walk_deg_s" in boat_keys
    assert boat_keys[-1] == "duty_target_deg_s" and len(boat_keys) == len(keys) + 1
    # the default's own values lie inside the bounds, so the tuner's trial 0 is the preset itself
    for t in cls.tunables(boat):
        assert t.lo <= boat.edge[t.key] <= t.hi, t.key


def test_the_bundled_campaign_sets_were_tuned_by_one_procedure_for_every_kind():
    """docs/campaign-tuned: at each rudder budget, the four kinds share the campaign, the conditions, the
    reference, the evaluation budget, the starts and their seeds, the refinement and the validation; every
    kept set met the constraints on its conditions unless it is the validation's fallback (a start a little
    over the budget that cycles less than the refined point); the record's evaluations add up."""
    folder = ROOT / "docs" / "campaign-tuned"
    for budget in (250, 500, 1000):
        recs = {}
        for kind in ("pid", "cascade", "adrc", "vbac"):
            doc = yaml.safe_load((folder / f"{kind}-tv{budget}.yaml").read_text())
            assert doc["kind"] == kind
            rec = doc["tuning"]["train"]
            assert rec["max_rudder_tv_deg_per_100s"] == budget and rec["no_limit_cycle"] is True
            assert rec["check"]["constraints_met"] or rec["validate"]["kept_rank"] == 1, (kind, budget)
            spent = sum(s["evaluations"] for s in rec["starts"]) + rec.get("refine", {}).get("evaluations", 0)
            assert spent == rec["evaluations"] <= rec["budget"]
            base = load_preset("vbac" if kind == "vbac" else f"{kind}-tuned")  # the preset each kind starts from
            assert set(doc["per_scenario"]["train"]) == {t.key for t in base.cls.tunables(base.params)}
            recs[kind] = rec
        shared = {k: {r[k] if k != "starts" else tuple(s["seed"] for s in r[k]) for r in recs.values()}
                  for k in ("campaign", "conditions", "reference", "budget", "starts", "optimiser")}
        assert all(len(v) == 1 for v in shared.values()), (budget, shared)
        assert len({(r["refine"]["evaluations"], r["refine"]["step"]) for r in recs.values()}) == 1
        assert len({(r["validate"]["first_condition"], r["validate"]["conditions"]) for r in recs.values()}) == 1
