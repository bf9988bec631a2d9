"""``usv-sitl``: run, compare and tune controllers on the simulated boat.

Every command works with no arguments on the bundled defaults, from any working directory. Bad arguments
and bad files end with one line ``usv-sitl: error: ...`` and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

from sim_vehicle.scenario import load_scenario

from ..autopilot.presets import load_preset
from ..common.cli import OneLineParser, StopRequest, integer, number, run_main
from ..common.configfiles import available, configs_dir
from ..common.errors import UsageError
from ..common.fileio import atomic_write_text, write_json
from ..autopilot.tables import SERVO_PARAMS, ServoMap, parse_set
from ..experiments import identify, identify_log, missions, report, sitl, tune
from ..experiments.campaign import runner as campaign_runner
from ..experiments.campaign import summary as campaign_summary
from ..experiments.campaign import tuning as campaign_tuning
from ..experiments.campaign.spec import load_campaign
from ..experiments.compare import compare_jobs, run_one
from ..experiments.sim import run_inprocess
from ..guidance import GUIDANCE
from ..mavlink.plan import load_plan_file

PAPER_PRESETS = ("vbac-paper", "vbac", "pid-paper", "pid-tuned")
PAPER_SCENARIOS = ("weak", "strong")


def _csv_list(text: str) -> list[str]:
    return [s.strip() for s in text.split(",") if s.strip()]


def build_parser() -> OneLineParser:
    p = OneLineParser(prog="usv-sitl", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", parser_class=OneLineParser)

    r = sub.add_parser("run", help="run one scenario with one controller")
    r.add_argument("--scenario", default=None,
                   help="bundled scenario name or YAML path (default: weak; with --mission, mission-calm)")
    r.add_argument("--controller", default="vbac", help="controller preset name or YAML path (default: vbac)")
    r.add_argument("--out", type=Path, default=None, help="output folder (default: ./usv-sitl-out/SCENARIO-CONTROLLER)")
    r.add_argument("--no-plots", action="store_true",
                   help="write summary.json, timeseries.csv and the tlogs but no PNG plots (scripted runs: at print "
                        "resolution the plots take about 8 s, most of a short run)")
    r.add_argument("--duration", type=number("--duration"), default=None,
                   help="override the scenario's duration [s]; 0 = until stopped (MAVLink SITL only)")
    r.add_argument("--rate", type=number("--rate", 1.0), default=None, help="override the control rate [Hz]")
    r.add_argument("--seed", type=integer("--seed"), default=None, help="override the scenario's seed")
    r.add_argument("--inprocess", action="store_true", help="fast path: controller and boat in one process")
    r.add_argument("--mission", default=None, metavar="FILE",
                   help="run this plan in AUTO: a .plan (QGroundControl), .waypoints (MAVProxy) or mission .json; "
                        "the boat starts at the plan's home; track and cross-track plots (docs/missions.md)")
    r.add_argument("--guidance", choices=tuple(GUIDANCE.names()), default=None,
                   help="path-following law for --mission (default: NAV_TYPE's, ilos)")
    _add_sitl_args(r)

    c = sub.add_parser("compare", help="run several controllers on several scenarios and print a table")
    c.add_argument("--scenarios", type=_csv_list, default=list(PAPER_SCENARIOS))
    c.add_argument("--controllers", type=_csv_list, default=list(PAPER_PRESETS),
                   help="comma-separated presets, or 'all' for every bundled preset")
    c.add_argument("--json", type=Path, default=None, help="write the runs as JSON here")
    c.add_argument("--markdown", type=Path, default=None, help="write the table as Markdown here")
    c.add_argument("--png", type=Path, default=None,
                   help="write a bar chart (ITAE, rudder travel) here, and beside it, per scenario, the figures "
                        "that compare the controllers as the paper's do (PNG-SCENARIO-course.png with a zoomed "
                        "inset, -rudder.png, -disturbance.png: the lumped disturbance under its estimate)")
    c.add_argument("--reference", default=None,
                   help="preset the ratios are relative to (default: the best peer of ours in each scenario)")
    c.add_argument("--inprocess", action="store_true", help="fast path: controller and boat in one process")
    c.add_argument("--jobs", type=integer("--jobs", 1), default=min(2, os.cpu_count() or 1))
    c.add_argument("--duration", type=number("--duration", 0.0, allow_equal=False), default=None,
                   help="override every scenario's duration [s]")
    c.add_argument("--no-cross", action="store_true",
                   help="no cross-generalisation rows (a tuned preset run with the gains it got on the partner "
                        "scenario: realistic <-> strong-realistic, weak <-> strong)")
    c.add_argument("--variant", default=None,
                   help="run tuned presets with their SCENARIO+VARIANT entries (e.g. duty500: tuned under a "
                        "servo-duty cap) where they have one")
    c.add_argument("--no-calm", action="store_true",
                   help="skip the calm-water limit-cycle check (one extra in-process run per row)")
    _add_sitl_args(c)

    m = sub.add_parser("missions", help="run a plan with several (guidance, controller) pairs in process and print "
                                        "the cross-track table (docs/missions.md)")
    m.add_argument("--mission", default="survey6.plan",
                   help="plan file, or a bundled one in configs/missions (default: survey6.plan)")
    m.add_argument("--scenarios", type=_csv_list, default=["mission-current"])
    m.add_argument("--controllers", type=_csv_list, default=["all"],
                   help="comma-separated presets (PRESET@SCENARIO for other gains), or 'all'")
    m.add_argument("--guidance", type=_csv_list, default=list(GUIDANCE.names()),
                   help=f"comma-separated laws (default: {','.join(GUIDANCE.names())})")
    m.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a guidance parameter for every run, e.g. --set lookahead_m=30 --set ilos_kappa=2")
    m.add_argument("--jobs", type=integer("--jobs", 1), default=min(2, os.cpu_count() or 1))
    m.add_argument("--json", type=Path, default=None, help="write the runs as JSON here")
    m.add_argument("--markdown", type=Path, default=None, help="write the table as Markdown here")

    t = sub.add_parser("tune", help="tune a controller's declared tunable parameters for minimum ITAE")
    t.add_argument("--controller", default="pid-paper", help="preset to start from (its kind is tuned)")
    t.add_argument("--scenario", default="weak")
    t.add_argument("--budget", type=integer("--budget", 1), default=120, help="ITAE evaluations in all")
    t.add_argument("--starts", type=integer("--starts", 1), default=None,
                   help="multi-start count: Nelder-Mead starts on a scenario (default 4); independent TPE studies "
                        "seeded --seed, --seed + 1, ... on a --campaign, the lowest J kept (default 1); --budget "
                        "is split evenly among them")
    t.add_argument("--refine", type=integer("--refine", 0), default=0,
                   help="--campaign only: evaluations taken out of --budget for a Nelder-Mead refinement from the "
                        "best start's point (default 0: none)")
    t.add_argument("--validate", type=integer("--validate", 0), default=0,
                   help="--campaign only: run the kept gains' calm twins in this many further train conditions "
                        "and keep the starts' best instead where the refined gains limit-cycle in more (default 0)")
    t.add_argument("--seed", type=integer("--seed"), default=0)
    t.add_argument("--out", type=Path, default=None, help="write the tuned preset YAML here")
    t.add_argument("--name", default=None, help="preset name written into the YAML")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.add_argument("--force", action="store_true",
                   help="write --out even when it is a bundled preset, or when its entry scores better than the "
                        "gains just found (said in a warning)")
    t.add_argument("--jobs", type=integer("--jobs", 1), default=min(2, os.cpu_count() or 1),
                   help="worker processes (the starts run in parallel; the result does not depend on it)")
    t.add_argument("--max-rudder-tv", type=number("--max-rudder-tv", 0.0, allow_equal=False),
                   default=None, help="servo-duty constraint: rudder total variation over the run [deg] "
                                      "(runs above it are penalised; the same cap for every controller)")
    t.add_argument("--no-limit-cycle", action="store_true",
                   help="constraint: penalise gains that limit-cycle in calm water (one more run per evaluation)")
    t.add_argument("--entry", default=None,
                   help="per_scenario entry to write (default: the scenario's name); run it as PRESET@ENTRY")
    t.add_argument("--campaign", default=None,
                   help="tune on a campaign spec (train, or a YAML path; never heldout): the mean over its "
                        "conditions of ITAE relative to the spec's reference, with the constraints per condition "
                        "(no calm-water limit cycle; --max-rudder-tv per 100 s, default 500); Optuna TPE")
    _add_backend_args(t, "with --campaign: ")
    k = sub.add_parser("campaign", help="run every controller of a campaign spec over its conditions (Parquet)")
    k.add_argument("spec", help="bundled campaign name (train, heldout) or YAML path")
    k.add_argument("--out", type=Path, required=True, help="output folder (re-run the same command to resume)")
    _add_backend_args(k, "")
    k.add_argument("--controllers", type=_csv_list, default=None,
                   help="run these controllers (NAME, NAME@ENTRY or PATH@ENTRY, comma-separated) instead of the spec's")
    k.add_argument("--service", action="append", default=[], metavar="TABLE.KEY=VALUE",
                   help="a service setting for every run, as the boat config's (turn.rate_share=0.5, damper.share=1); "
                        "the rows are another campaign's")
    k.add_argument("--quiet", action="store_true", help="no progress bar")
    i = sub.add_parser("identify", help="fit K, T, alpha, rudder offset and steering gear of eq. (1) to a .tlog")
    i.add_argument("log", type=Path, help="a .tlog of a manoeuvre (ours: sitl.tlog; any ArduPilot boat's)")
    i.add_argument("--out", type=Path, default=Path("vehicle.yaml"), help="vehicle file to write (default: "
                   "./vehicle.yaml); use it as vehicle_model or a scenario's vehicle")
    i.add_argument("--plot", type=Path, default=None, help="measured against simulated course and yaw rate "
                   "(default: the --out path with .png)")
    i.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="the rudder servo as in the autopilot's servo table: channel, pwm_min_us, pwm_trim_us, "
                        "pwm_max_us, angle_max_deg, reversed")
    i.add_argument("--start", type=number("--start"), default=None, help="fit from this vehicle time [s]")
    i.add_argument("--end", type=number("--end"), default=None, help="fit up to this vehicle time [s]")
    i.add_argument("--no-servo", action="store_true", help="do not fit the steering gear (lag, rate limit)")
    return p


def _add_backend_args(p: argparse.ArgumentParser, when: str) -> None:
    """Where a campaign's runs go (usv_mav.experiments.campaign.backends), for campaign and tune --campaign."""
    p.add_argument("--backend", choices=campaign_runner.BACKENDS, default="local",
                   help=f"{when}local: a process pool (default); ray: a Ray cluster (--address, or a local one)")
    p.add_argument("--workers", type=integer("--workers", 1), default=None,
                   help=f"{when}worker processes (local; default: one per CPU) or CPUs of a local Ray cluster")
    p.add_argument("--address", default=None, help=f"{when}Ray cluster address (e.g. ray://head:10001 or auto)")
    p.add_argument("--conditions", type=integer("--conditions", 1), default=None,
                   help=f"{when}only the first N conditions of the spec (the same first N as a full run)")


def _add_sitl_args(p: argparse.ArgumentParser) -> None:
    """Options of the MAVLink SITL path (see usv_mav.experiments.sitl); harmless for --inprocess."""
    sitl.add_arguments(p)


def _resolve_controllers(names: list[str]) -> list[str]:
    if names == ["all"]:
        return available("controllers")
    return names


def cmd_run(args) -> int:
    if args.guidance and not args.mission:
        raise UsageError("--guidance: only with --mission (the guidance follows a plan)")
    scenario = load_scenario(args.scenario or ("mission-calm" if args.mission else "weak"))
    overrides = {}
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    if args.rate is not None:
        overrides["control_rate_hz"] = args.rate
    if args.seed is not None:
        overrides["seed"] = args.seed
    if overrides:
        scenario = scenario.with_overrides(**overrides)
    preset = load_preset(args.controller, scenario.gains_scenario)
    out = args.out or Path("usv-sitl-out") / f"{scenario.name}-{preset.name}"
    if args.inprocess and scenario.run.duration_s <= 0:
        raise UsageError("--duration = 0: an in-process run needs a positive duration")
    report.prepare_run_dir(out)  # each run starts clean: two runs' files never mix
    if args.inprocess:
        return _run(args, scenario, preset, out)
    args.stop_request = StopRequest().install()  # SIGINT, SIGTERM: the run stops, what ran is written
    try:
        return _run(args, scenario, preset, out)
    finally:  # a caller's (a test's) own Ctrl-C works again after the run
        args.stop_request.restore()


def _run(args, scenario, preset, out: Path) -> int:
    if args.mission:
        pf = load_plan_file(missions.bundled_plan(args.mission))
        result = missions.run_mission(scenario, preset, pf, out, args,
                                      {"kind": args.guidance} if args.guidance else None)
        s = result.summary
        done = (f"complete in {s['time_to_complete_s']:.1f} s" if s["completed"] else
                f"NOT complete: {s['waypoints_reached']} of {s['nav_items']} waypoints reached")
        print(f"{result.scenario} / {result.controller} / {s['guidance']}: plan {done}; cross-track RMS "
              f"{s['rms_xte_m']:.2f} m, max {s['max_xte_m']:.2f} m, steady on the first leg "
              f"{s['first_leg_steady_xte_m']:.2f} m; rudder travel {s['rudder_tv_deg']:.0f} deg; limit cycle "
              f"{missions.limit_cycle_text(s)} -> {out}")
        return 0
    if args.inprocess:
        result = run_inprocess(scenario, preset)
        report.write_run(result, out, {"mode": "inprocess"}, plots=not args.no_plots)
    else:
        result = sitl.run_sitl(scenario, preset, out, args)
    s = result.summary
    interrupted = bool(getattr(result, "sitl", {}).get("interrupted"))
    cut = (f" (interrupted at t = {s['duration_s']:.1f} s" + (f" of {scenario.run.duration_s:g} s)"
                                                              if scenario.run.duration_s > 0 else ")")) if interrupted else ""
    changes = s.get("target_changes")
    against = (" against the target as it changed (" + " -> ".join(f"{c['target_deg']:.1f}" for c in changes)
               + " deg)") if changes else ""
    print(f"{result.scenario} / {result.controller}: ITAE {s['itae_deg_s2']:.1f} deg*s^2{against}, steady error "
          f"{s['steady_error_deg']:.3f} deg, overshoot {s['overshoot_deg']:.2f} deg, max |rudder| "
          f"{s['max_abs_rudder_deg']:.1f} deg{cut} -> {out}")
    if interrupted and scenario.run.duration_s > 0:
        signals = args.stop_request.signals
        return 128 + (signals[0] if signals else signal.SIGINT)  # what ran is written, but not all of it
    return 0


def cmd_compare(args) -> int:
    controllers = _resolve_controllers(args.controllers)
    pairs = compare_jobs(args.scenarios, controllers, not args.no_cross, args.variant)
    jobs = [(s, c, args.inprocess, None if args.inprocess else args, args.duration, not args.no_calm,
             args.png is not None) for s, c in pairs]
    if args.jobs > 1 and args.inprocess and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            rows = list(ex.map(run_one, jobs))
    else:
        rows = [run_one(j) for j in jobs]
    traces = [(r["scenario"], r["controller"], r.get("kind"), r.pop("_trace", None)) for r in rows]
    table = report.comparison_table(rows, args.reference)
    verdict = report.verdict(rows)
    print(table)
    if verdict:
        print()
        print(verdict)
    if args.json:
        write_json(args.json, report.comparison_json(rows, args.reference))
    if args.markdown:
        atomic_write_text(args.markdown, table + "\n" + (f"\n{verdict}\n" if verdict else ""))
    if args.png:
        report.comparison_chart(rows, args.png)
        for path in report.comparison_figures(traces, args.png):
            print(f"wrote {path}")
    return 0


def cmd_tune(args) -> int:
    if args.campaign:
        return _tune_campaign(args)
    if args.validate:
        raise UsageError(f"--validate = {args.validate}: the validation follows a --campaign tuning (add "
                         f"--campaign)")
    if args.refine:
        raise UsageError(f"--refine = {args.refine}: the refinement follows a --campaign tuning's TPE starts; a "
                         f"--scenario tuning is Nelder-Mead already (drop --refine or add --campaign)")
    scenario = load_scenario(args.scenario)
    # Start from the preset's base values, never from an earlier tuning's per_scenario entry, so the same
    # seed and budget always find the same gains whatever the file held before.
    preset = load_preset(args.controller)
    bundled = args.out is not None and _is_bundled(args.out)
    if bundled and not args.force:  # said before the search, not after minutes of it
        raise UsageError(f"--out = {str(args.out)!r}: is a bundled preset, which a tuning does not overwrite "
                         f"without --force; write to another file (e.g. --out my-{Path(args.out).name}) and "
                         f"compare, or pass --force")
    result = tune.tune_preset(preset, scenario, budget=args.budget, starts=args.starts or 4, seed=args.seed,
                              progress=not args.quiet, jobs=args.jobs, max_rudder_tv_deg=args.max_rudder_tv,
                              no_limit_cycle=args.no_limit_cycle)
    gains = ", ".join(f"{k} = {v:.6g}" for k, v in result.best_params.items())
    constraints = ", ".join(c for c in (f"rudder TV <= {args.max_rudder_tv:g} deg" if args.max_rudder_tv else "",
                                         "no limit cycle" if args.no_limit_cycle else "") if c)
    print(f"tuned {preset.kind} on {scenario.name}: ITAE {result.best_value:.2f} deg*s^2 after "
          f"{result.evaluations} evaluations (seed {args.seed}"
          + (f"; constraints: {constraints}, penalised ITAE if violated" if constraints else "") + f"): {gains}")
    if result.check:
        c = result.check
        print(f"check (re-run, unpenalised): ITAE {c['itae_deg_s2']:.2f} deg*s^2, rudder TV {c['rudder_tv_deg']:.0f} "
              f"deg, limit cycle {'yes' if c['limit_cycle'] else 'no'}: constraints "
              f"{'met' if c['constraints_met'] else 'NOT MET (no feasible point found within the budget)'}")
    if args.out:
        before = tune.entry_value(args.out, preset, scenario, args.entry, args.max_rudder_tv, args.no_limit_cycle)
        key = args.entry or scenario.name
        if before is not None and result.best_value > before:
            what = (f"its {key} entry scores {before:.2f} deg*s^2 (ITAE, with the same constraints, re-run now), "
                    f"better than the {result.best_value:.2f} just found")
            if not args.force:
                raise UsageError(f"--out = {str(args.out)!r}: not written: {what}; a larger --budget may find "
                                 f"better gains, or pass --force to write these")
            print(f"usv-sitl: warning: writing WORSE gains over {args.out} (--force): {what}", file=sys.stderr)
        tune.write_preset(args.out, preset, result, scenario.name, args.name, entry=args.entry,
                          scaling=tune.tuned_scaling(scenario))
        print(f"wrote {args.out}" + (f" (its {key} entry scored {before:.2f} deg*s^2)" if before is not None else ""))
    return 0


def cmd_missions(args) -> int:
    plan = missions.bundled_plan(args.mission)
    controllers = _resolve_controllers(args.controllers)
    over = missions.guidance_overrides(args.set)
    for g in args.guidance:
        if g not in GUIDANCE.names():
            raise UsageError(f"--guidance {g!r}: expected one of {', '.join(GUIDANCE.names())}")
    jobs = [(s, str(plan), c, {**over, "kind": g}) for s in args.scenarios for g in args.guidance for c in controllers]
    if args.jobs > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            rows = list(ex.map(missions.mission_job, jobs))
    else:
        rows = [missions.mission_job(j) for j in jobs]
    table = missions.mission_table(rows)
    print(table)
    if args.json:
        write_json(args.json, {"plan": str(plan), "runs": rows})
    if args.markdown:
        atomic_write_text(args.markdown, table + "\n")
    return 0


def _service_sets(items: list[str]) -> dict:
    """``--service TABLE.KEY=VALUE`` items as {table: {key: value}} (checked by the spec's parameter tables)."""
    out: dict = {}
    for item in items:
        key, eq, val = item.partition("=")
        table, dot, name = key.partition(".")
        if not (eq and dot and table and name and val):
            raise UsageError(f"--service {item!r}: expected TABLE.KEY=VALUE, e.g. damper.share=1")
        out.setdefault(table, {})[name] = yaml.safe_load(val)
    return out


def cmd_campaign(args) -> int:
    spec = load_campaign(args.spec, args.controllers, _service_sets(args.service))
    if args.address and args.backend != "ray":
        raise UsageError("--address: only with --backend ray")
    stats = campaign_runner.run_campaign(spec, args.out, args.backend, args.workers, args.address,
                                         progress=not args.quiet, n_conditions=args.conditions)
    rows = campaign_runner.read_final(args.out)
    summary = campaign_summary.write_summary(rows, spec.controllers, args.out, f"{spec.name} ({spec.role})",
                                             {"rows": stats["rows"]})
    print(campaign_summary.markdown(summary, f"{spec.name} ({spec.role}): {stats['rows']} runs"))
    print(f"{stats['computed']} runs computed in {stats['wall_s']:.1f} s ({stats['runs_per_s']:.1f} runs/s); "
          f"{stats['rows']} rows in {args.out / 'runs.parquet'}")
    return 0


def _tune_campaign(args) -> int:
    spec = load_campaign(args.campaign)
    campaign_tuning.refuse_heldout(spec)
    if spec.missions:
        raise UsageError(f"--campaign {args.campaign}: a mission campaign (missions: ...) scores cross-track "
                         f"errors; tune --campaign tunes on ITAE and takes a course campaign")
    preset = load_preset(args.controller)
    cap = 500.0 if args.max_rudder_tv is None else args.max_rudder_tv
    journal = Path(f"{args.out}.optuna.log") if args.out else None
    starts = args.starts or 1
    result = campaign_tuning.tune_on_campaign(preset, spec, args.budget, args.seed, cap, True, args.backend,
                                              args.workers, args.address, args.conditions, journal, not args.quiet,
                                              starts, args.refine, args.validate)
    c = result.check
    gains = ", ".join(f"{k} = {v:.6g}" for k, v in result.best_params.items())
    print(f"tuned {preset.kind} on campaign {spec.name} ({args.conditions or spec.n_conditions} conditions, "
          f"reference {spec.reference}): J {result.best_value:.4g} after {result.evaluations} evaluations "
          f"(seed {result.seed}; rudder TV <= {cap:g} deg per 100 s, no limit cycle): {gains}")
    if starts > 1:
        print("starts: " + ", ".join(f"seed {p['seed']} J {p['objective']:.4g}" for p in result.per_start)
              + f": seed {result.seed} kept")
    if result.refined:
        r = result.refined
        print(f"refine: Nelder-Mead from seed {r['from_seed']}'s best, {r['evaluations']} evaluations: "
              f"J {r['objective']:.6g}" + ("" if r["improved"] else " (no feasible point lower: the start's kept)")
              + (" (not kept: see the validation)" if r.get("kept") is False else ""))
    if result.validated:
        v = result.validated
        print(f"validate: kept candidate {v['kept_rank'] + 1} of {v['checked']} checked (J {v['objective']:.6g}), "
              f"{v['limit_cycles']} limit cycles in train conditions {v['first_condition']}-"
              f"{v['first_condition'] + v['conditions'] - 1}")
    print(f"check: mean ITAE / reference {c['itae_ratio_to_reference_mean']:.4g}, limit cycle in "
          f"{100 * c['limit_cycle_share']:.1f} % of conditions, over the rudder budget in "
          f"{100 * c['over_budget_share']:.1f} %: constraints {'met' if c['constraints_met'] else 'NOT MET'}")
    if args.out:
        entry = args.entry or spec.name
        record = {"campaign": spec.name, "conditions": args.conditions or spec.n_conditions,
                  "reference": spec.reference, "budget": result.budget, "evaluations": result.evaluations,
                  "seed": result.seed, "optimiser": "optuna TPE" + (" + Nelder-Mead" if result.refined else ""),
                  "objective": float(f"{result.best_value:.6g}"),
                  "max_rudder_tv_deg_per_100s": cap, "no_limit_cycle": True, "check": c}
        if starts > 1:  # a single study's record stays as it was
            record["starts"] = result.per_start
        if result.refined:
            record["refine"] = result.refined
        if result.validated:
            record["validate"] = result.validated
        tune.write_preset(args.out, preset, result, spec.name, args.name, entry=entry, record=record)
        print(f"wrote {args.out} (entry {entry}: run it as {args.out}@{entry})")
    return 0


def cmd_identify(args) -> int:
    servo = SERVO_PARAMS.parse(parse_set(args.set, {"servo": SERVO_PARAMS}, "--set")["servo"], "--set")
    ServoMap(servo, "--set")
    rec = identify_log.read_tlog(args.log, servo, args.start, args.end)
    fit = identify.fit(rec, fit_servo=not args.no_servo)
    identify_log.write_vehicle(args.out, fit)
    png = args.plot or args.out.with_suffix(".png")
    identify_log.plot_fit(fit, png)
    print(f"{args.log}: {identify_log.summary_line(fit)} -> {args.out}, {png}")
    return 0


def _is_bundled(path: Path) -> bool:
    """Whether ``path`` is one of the presets shipped in the package's configs folder."""
    try:
        return Path(path).resolve().is_relative_to(configs_dir().resolve())
    except OSError:
        return False


COMMANDS = {"run": cmd_run, "compare": cmd_compare, "tune": cmd_tune, "campaign": cmd_campaign,
            "identify": cmd_identify, "missions": cmd_missions}


def main(argv: list[str] | None = None) -> int:
    return run_main("usv-sitl", lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["run", *(argv or [])])
    return COMMANDS[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
