#!/usr/bin/env python3
"""Tune controllers with the project's one tuner: a thin wrapper of ``usv-sitl tune``.

    .venv/bin/python tools/tune.py --controller cascade --scenario realistic --out configs/controllers/cascade-tuned.yaml
        (any ``usv-sitl tune`` arguments: passed through unchanged)

    .venv/bin/python tools/tune.py --all [--only realistic,strong-realistic] [--controllers cascade,adrc] [--dry-run]
        re-make every bundled tuned preset exactly as it was made: the same procedure (seeded multi-start
        Nelder-Mead on ITAE over each controller's declared TUNABLES), the same budget, starts, seed and
        constraints for every controller on a scenario, one tuning after the other (each uses --jobs workers).

    .venv/bin/python tools/tune.py --all --variant itae
        the realistic scenarios once more without the constraints below (ITAE alone), written as entries
        SCENARIO+itae and run with ``usv-sitl compare --variant itae``.

Constraints on the realistic boat (where the servo is real), the same for every controller:
  * no limit cycle: the gains must settle in calm water (usv_mav.experiments.metrics.is_limit_cycle);
  * servo duty: rudder travel (total variation) at most 500 deg per 100 s run, a mean rudder speed of
    5 deg/s = 25 % of the 20 deg/s servo (ArduPilot's advice for its steering slew limit ATC_STR_RAT_SMAX:
    no more than 25 % of the actuator's slew rate). ITAE alone drives every controller to a rudder that
    sits on its rate limit most of the time (see docs/comparison.md).
On the ideal plant (weak, strong: no servo) ITAE alone, as pid-tuned's entries there were made.

Budgets: 400 ITAE evaluations (4 starts of 100, seed 0) on `realistic` and `strong-realistic`; 120 (4 starts
of 30, seed 0) on the ideal-plant `weak` and `strong`, the budget `pid-tuned` got there.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from usv_mav.cli.sitl import main as usv_sitl  # noqa: E402

# (preset tuned, the preset it starts from). Start 0 of every search is the start preset's own values.
# cascade-tuned was searched from ArduPilot's defaults (the `cascade` preset until it was commissioned from the
# model, now the bundled reference cascade-defaults): its start stays there, so a re-run reproduces the file.
TUNED = (("pid-tuned", "pid-paper"), ("cascade-tuned", "cascade-defaults"), ("adrc-tuned", "adrc"),
         ("vbac-tuned", "vbac"))
BUDGETS = {"realistic": (400, 4), "strong-realistic": (400, 4), "weak": (120, 4), "strong": (120, 4)}
SEED = 0
# pid-tuned's weak/strong entries are the lead's (made with the same tuner and budget); not re-made here.
SKIP = {("pid-tuned", "weak"), ("pid-tuned", "strong")}
CONSTRAINTS = {"realistic": ["--max-rudder-tv", "500", "--no-limit-cycle"],
               "strong-realistic": ["--max-rudder-tv", "500", "--no-limit-cycle"]}
# Variants: name -> (extra arguments, scenarios it applies to); written as entries SCENARIO+NAME.
VARIANTS = {"itae": ([], ("realistic", "strong-realistic"))}


def plan(only: list[str] | None, controllers: list[str] | None, variant: str | None = None) -> list[list[str]]:
    cmds = []
    for scenario, (budget, starts) in BUDGETS.items():
        if only and scenario not in only:
            continue
        extra = list(CONSTRAINTS.get(scenario, []))
        if variant:
            extra, scenarios = VARIANTS[variant]
            if scenario not in scenarios:
                continue
            extra = [*extra, "--entry", f"{scenario}+{variant}"]
        for name, start in TUNED:
            if (name, scenario) in SKIP or (controllers and name.removesuffix("-tuned") not in controllers
                                            and name not in controllers):
                continue
            # Every search starts from the untuned preset (whose values are the tuned file's base params),
            # never from an earlier tuning, so a re-run reproduces the file.
            cmds.append(["tune", "--controller", start, "--scenario", scenario, "--budget", str(budget),
                         "--starts", str(starts), "--seed", str(SEED), "--out",
                         str(ROOT / "configs" / "controllers" / f"{name}.yaml"), "--name", name, "--force", *extra])
    return cmds


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--all" not in argv:
        return usv_sitl(["tune", *argv])
    ap = argparse.ArgumentParser(description="re-make the bundled tuned presets")
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--only", default="", help="comma-separated scenarios (default: all four)")
    ap.add_argument("--controllers", default="", help="comma-separated: pid, cascade, adrc, vbac (default: all)")
    ap.add_argument("--variant", choices=sorted(VARIANTS), default=None, help="a constrained variant")
    ap.add_argument("--dry-run", action="store_true", help="print the commands only")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    only = [s for s in args.only.split(",") if s] or None
    ctrls = [s for s in args.controllers.split(",") if s] or None
    for cmd in plan(only, ctrls, args.variant):
        cmd = cmd + (["--quiet"] if args.quiet else [])
        print("usv-sitl " + " ".join(cmd), flush=True)
        if not args.dry_run:
            rc = usv_sitl(cmd)
            if rc:
                return rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
