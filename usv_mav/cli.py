"""``usv-sitl``: run, compare and tune controllers on the simulated boat.

Every command works with no arguments on the bundled defaults, from any working directory. Bad arguments
and bad files end with one line ``usv-sitl: error: ...`` and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from . import config, report
from .errors import UsageError, UsvError

PAPER_PRESETS = ("vbac-paper", "vbac", "pid-paper", "pid-tuned")
PAPER_SCENARIOS = ("weak", "strong")


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the field, the value, what is allowed)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        raise UsageError(message)


def _positive_float(name: str, lo: float = 0.0, allow_equal: bool = True):
    def conv(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a number") from None
        if value != value or value in (float("inf"), float("-inf")) or value < lo or (not allow_equal and value == lo):
            op = ">=" if allow_equal else ">"
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a finite number {op} {lo:g}")
        return value

    return conv


def _int(name: str, lo: int = 0):
    def conv(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected an integer") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected an integer >= {lo}")
        return value

    return conv


def _csv_list(text: str) -> list[str]:
    return [s.strip() for s in text.split(",") if s.strip()]


def build_parser() -> OneLineParser:
    p = OneLineParser(prog="usv-sitl", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", parser_class=OneLineParser)

    r = sub.add_parser("run", help="run one scenario with one controller")
    r.add_argument("--scenario", default="weak", help="bundled scenario name or YAML path (default: weak)")
    r.add_argument("--controller", default="vbac", help="controller preset name or YAML path (default: vbac)")
    r.add_argument("--out", type=Path, default=None, help="output folder (default: ./usv-sitl-out/SCENARIO-CONTROLLER)")
    r.add_argument("--duration", type=_positive_float("--duration"), default=None,
                   help="override the scenario's duration [s]; 0 = until stopped (MAVLink SITL only)")
    r.add_argument("--rate", type=_positive_float("--rate", 1.0), default=None, help="override the control rate [Hz]")
    r.add_argument("--seed", type=_int("--seed"), default=None, help="override the scenario's seed")
    r.add_argument("--inprocess", action="store_true", help="fast path: controller and boat in one process")
    _add_sitl_args(r)

    c = sub.add_parser("compare", help="run several controllers on several scenarios and print a table")
    c.add_argument("--scenarios", type=_csv_list, default=list(PAPER_SCENARIOS))
    c.add_argument("--controllers", type=_csv_list, default=list(PAPER_PRESETS),
                   help="comma-separated presets, or 'all' for every bundled preset")
    c.add_argument("--json", type=Path, default=None, help="write the runs as JSON here")
    c.add_argument("--markdown", type=Path, default=None, help="write the table as Markdown here")
    c.add_argument("--png", type=Path, default=None, help="write a bar chart (ITAE, rudder travel) here")
    c.add_argument("--reference", default=None,
                   help="preset the ratios are relative to (default: the best peer of ours in each scenario)")
    c.add_argument("--inprocess", action="store_true", help="fast path: controller and boat in one process")
    c.add_argument("--jobs", type=_int("--jobs", 1), default=min(2, os.cpu_count() or 1))
    c.add_argument("--duration", type=_positive_float("--duration", 0.0, allow_equal=False), default=None,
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

    t = sub.add_parser("tune", help="tune a controller's declared tunable parameters for minimum ITAE")
    t.add_argument("--controller", default="pid-paper", help="preset to start from (its kind is tuned)")
    t.add_argument("--scenario", default="weak")
    t.add_argument("--budget", type=_int("--budget", 1), default=120, help="ITAE evaluations in all")
    t.add_argument("--starts", type=_int("--starts", 1), default=4, help="multi-start count")
    t.add_argument("--seed", type=_int("--seed"), default=0)
    t.add_argument("--out", type=Path, default=None, help="write the tuned preset YAML here")
    t.add_argument("--name", default=None, help="preset name written into the YAML")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.add_argument("--jobs", type=_int("--jobs", 1), default=min(2, os.cpu_count() or 1),
                   help="worker processes (the starts run in parallel; the result does not depend on it)")
    t.add_argument("--max-rudder-tv", type=_positive_float("--max-rudder-tv", 0.0, allow_equal=False),
                   default=None, help="servo-duty constraint: rudder total variation over the run [deg] "
                                      "(runs above it are penalised; the same cap for every controller)")
    t.add_argument("--no-limit-cycle", action="store_true",
                   help="constraint: penalise gains that limit-cycle in calm water (one more run per evaluation)")
    t.add_argument("--entry", default=None,
                   help="per_scenario entry to write (default: the scenario's name); run it as PRESET@ENTRY")
    return p


def _add_sitl_args(p: argparse.ArgumentParser) -> None:
    """Options of the MAVLink SITL path (see usv_mav.sitl); harmless for --inprocess."""
    try:
        from . import sitl
    except ImportError:
        return
    sitl.add_arguments(p)


def _resolve_controllers(names: list[str]) -> list[str]:
    if names == ["all"]:
        return config.available("controllers")
    return names


def cmd_run(args) -> int:
    scenario = config.load_scenario(args.scenario)
    overrides = {}
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    if args.rate is not None:
        overrides["control_rate_hz"] = args.rate
    if args.seed is not None:
        overrides["seed"] = args.seed
    if overrides:
        scenario = scenario.with_overrides(**overrides)
    preset = config.load_preset(args.controller, scenario.name)
    out = args.out or Path("usv-sitl-out") / f"{scenario.name}-{preset.name}"
    if args.inprocess or not _sitl_available():
        from .sim import run_inprocess

        if scenario.run.duration_s <= 0:
            raise UsageError("--duration = 0: an in-process run needs a positive duration")
        result = run_inprocess(scenario, preset)
        report.write_run(result, out, {"mode": "inprocess"})
    else:
        from . import sitl

        result = sitl.run_sitl(scenario, preset, out, args)
    s = result.summary
    print(f"{result.scenario} / {result.controller}: ITAE {s['itae_deg_s2']:.1f} deg*s^2, steady error "
          f"{s['steady_error_deg']:.3f} deg, overshoot {s['overshoot_deg']:.2f} deg, max |rudder| "
          f"{s['max_abs_rudder_deg']:.1f} deg -> {out}")
    return 0


def _sitl_available() -> bool:
    try:
        from . import sitl  # noqa: F401
    except ImportError:
        return False
    return True


# Cross-generalisation: a preset tuned on one scenario of a pair is also run, with those gains, on the other.
CROSS_PARTNER = {"realistic": "strong-realistic", "strong-realistic": "realistic", "weak": "strong",
                 "strong": "weak"}


def _split_spec(spec: str) -> tuple[str, str | None]:
    """``cascade-tuned@realistic`` -> (``cascade-tuned``, ``realistic``): run with realistic's gains."""
    if "@" in spec:
        name, tuned_on = spec.rsplit("@", 1)
        return name, tuned_on
    return spec, None


def _load_spec(spec: str, scenario_name: str | None):
    name, tuned_on = _split_spec(spec)
    preset = config.load_preset(name, tuned_on or scenario_name)
    if tuned_on is not None and tuned_on not in preset.per_scenario:
        raise UsageError(f"controller = {spec!r}: {name} has no per_scenario entry {tuned_on!r}; it has "
                         f"{', '.join(preset.per_scenario) or '(none)'}")
    return preset, tuned_on


def calm_scenario(scenario):
    """The same boat, servo, delay, step and seed, with no disturbance and no sensor noise (the limit-cycle
    criterion's run: see usv_mav.metrics.is_limit_cycle)."""
    plant = scenario.plant.replace("<calm>", heading_noise_deg=0.0, yaw_rate_noise_deg_s=0.0)
    from .metrics import CALM_MIN_DURATION_S

    run = scenario.run.replace("<calm>", duration_s=max(scenario.run.duration_s, CALM_MIN_DURATION_S))
    return config.Scenario(scenario.name, scenario.description, scenario.vehicle, run, plant,
                           {"kind": "none"}, scenario.source)


def _run_one(job):
    scenario_name, spec, inprocess, sitl_args, duration, calm = job
    from . import metrics
    from .sim import run_inprocess

    scenario = config.load_scenario(scenario_name)
    if duration is not None:
        scenario = scenario.with_overrides(duration_s=duration)
    preset, tuned_on = _load_spec(spec, scenario.name)
    if inprocess or not _sitl_available():
        row = run_inprocess(scenario, preset).row()
    else:
        from . import sitl

        row = sitl.run_sitl(scenario, preset, None, sitl_args).row()
    row["controller"] = spec
    row["kind"] = preset.kind
    row["tuned_on"] = tuned_on or (scenario.name if scenario.name in preset.per_scenario else None)
    check = _tuning_record(preset, row["tuned_on"]).get("check")
    if check:  # a constrained tuning: did its best point meet the constraints?
        row["constraints_met"] = bool(check["constraints_met"])
    if calm:
        calm_run = run_inprocess(calm_scenario(scenario), preset)
        tail = {k: v for k, v in calm_run.summary.items() if k.startswith("tail_")}
        row.update({"calm_" + k: v for k, v in tail.items()})
        row["limit_cycle"] = metrics.is_limit_cycle(tail)
    return row


def entry_scenario(entry: str | None) -> str | None:
    """The scenario a per_scenario entry was tuned on: ``realistic+duty500`` -> ``realistic``."""
    return entry.split("+", 1)[0] if entry else None


def _tuning_record(preset, entry: str | None) -> dict:
    """The ``tuning`` record the tuner wrote for a per_scenario entry ({} if none)."""
    if not entry or not preset.source:
        return {}
    try:
        doc = config.load_yaml(Path(preset.source)) or {}
    except UsvError:
        return {}
    rec = (doc.get("tuning") or {}).get(entry)
    return rec if isinstance(rec, dict) else {}


def compare_jobs(scenarios: list[str], controllers: list[str], cross: bool, variant: str | None = None
                 ) -> list[tuple[str, str]]:
    """(scenario, preset spec) pairs, in table order; validates every name before any run starts.

    With ``variant``, a preset that has an entry ``SCENARIO+VARIANT`` is run with it (and, as its cross row,
    with ``PARTNER+VARIANT``) instead of its plain ``SCENARIO`` entry."""
    pairs = []
    for s in scenarios:
        scen = config.load_scenario(s)
        partner = CROSS_PARTNER.get(scen.name)
        own, crossed = [], []
        for c in controllers:
            _load_spec(c, scen.name)
            if "@" in c:
                own.append(c)
                continue
            p = config.load_preset(c)
            suffix = f"+{variant}" if variant else ""
            if variant and f"{scen.name}{suffix}" in p.per_scenario:
                own.append(f"{c}@{scen.name}{suffix}")
            else:
                own.append(c)
            if cross and partner and f"{partner}{suffix}" in p.per_scenario:
                crossed.append(f"{c}@{partner}{suffix}")
        pairs += [(s, c) for c in own + [x for x in crossed if x not in own]]
    return pairs


def cmd_compare(args) -> int:
    controllers = _resolve_controllers(args.controllers)
    pairs = compare_jobs(args.scenarios, controllers, not args.no_cross, args.variant)
    jobs = [(s, c, args.inprocess, None if args.inprocess else args, args.duration, not args.no_calm)
            for s, c in pairs]
    if args.jobs > 1 and args.inprocess and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            rows = list(ex.map(_run_one, jobs))
    else:
        rows = [_run_one(j) for j in jobs]
    table = report.comparison_table(rows, args.reference)
    verdict = report.verdict(rows)
    print(table)
    if verdict:
        print()
        print(verdict)
    if args.json:
        report.write_json(args.json, report.comparison_json(rows, args.reference))
    if args.markdown:
        report.atomic_write_text(args.markdown, table + "\n" + (f"\n{verdict}\n" if verdict else ""))
    if args.png:
        report.comparison_chart(rows, args.png)
    return 0


def cmd_tune(args) -> int:
    from . import tune

    scenario = config.load_scenario(args.scenario)
    # Start from the preset's base values, never from an earlier tuning's per_scenario entry, so the same
    # seed and budget always find the same gains whatever the file held before.
    preset = config.load_preset(args.controller)
    result = tune.tune_preset(preset, scenario, budget=args.budget, starts=args.starts, seed=args.seed,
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
        tune.write_preset(args.out, preset, result, scenario.name, args.name, entry=args.entry)
        print(f"wrote {args.out}")
    return 0


COMMANDS = {"run": cmd_run, "compare": cmd_compare, "tune": cmd_tune}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            args = parser.parse_args(["run", *(argv or [])])
        return COMMANDS[args.command](args)
    except UsvError as exc:
        print(f"usv-sitl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("usv-sitl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
