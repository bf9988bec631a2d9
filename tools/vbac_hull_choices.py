#!/usr/bin/env python3
"""Two choices of vbac for other hulls, and their evidence (never a heldout set):

* ``--section linearize`` (docs/paper-fidelity.md section 10): where K(t) of eq. (18) is linearized, vbac with
  ``linearize_about`` measured against nominal (x2d, eq. 5) and auto (the preset's), on the calm course
  changes of tools/hulls.py (told the identified model of docs/hulls.json) and the bundled scenarios; then
  measured against nominal on the campaign ``train`` and measured against auto on ``hulls-train``;
* ``--section layer-rate`` (section 11): the robust term's boundary layer counting the servo's rate limit
  (``rb_layer_rate``, at ``rb_layer_ratio`` 0.3 and 0.1) against the preset, on the Mariner's course changes
  and on ``train`` and ``hulls-train``.

* ``--section servo`` (section 12): the two ``train`` conditions where the preset limit-cycles, told the
  campaign's base servo (as the campaign tells it) and the condition's true one; then the servo model's rate
  as a share of the told one (``servo_rate_share`` 1, 0.7, 0.5) on ``train``.

    .venv/bin/python tools/vbac_hull_choices.py [--section linearize|layer-rate|servo] [--conditions 200]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sim_vehicle.scenario import load_scenario  # noqa: E402
from usv_mav.autopilot.presets import load_preset  # noqa: E402
from usv_mav.autopilot.scaling import hull_scales  # noqa: E402
from usv_mav.autopilot.vehicle_model import VEHICLE_PARAMS  # noqa: E402
from usv_mav.experiments import hulls, metrics  # noqa: E402
from usv_mav.experiments.campaign.spec import load_campaign  # noqa: E402
from usv_mav.experiments.compare import calm_scenario  # noqa: E402
from usv_mav.experiments.sim import run_inprocess  # noqa: E402

MODES = ("measured", "nominal", "auto")
LC_TRAIN_CONDITIONS = (61, 143)  # where the vbac preset limit-cycles on the first 200 of train


def preset(**params):
    p = load_preset("vbac")
    p.params = p.params.replace("tools/vbac_hull_choices.py", **params)
    return p


def hull_rows(variants: dict, hull_names) -> None:
    """One markdown row per (hull, step), one cell per variant (name -> parameter overrides)."""
    nominal = {h["hull"]: h["nominal"] for h in json.loads((ROOT / "docs" / "hulls.json").read_text())}
    print("| run | " + " | ".join(variants) + " |")
    print("|---" * (len(variants) + 1) + "|")
    for hull in hull_names:
        zz = load_scenario(f"ident-{hull}")
        veh = VEHICLE_PARAMS.parse(nominal[hull], "<identified>")
        tail_s = hulls.TAIL_S * hull_scales(zz.vehicle)[0] / hulls.REF_TAU_S
        for step in hulls.STEPS_DEG:
            cells = []
            for over in variants.values():
                j = hulls.judge(run_inprocess(hulls.course_change(hull, step, veh, zz), preset(**over), nominal=veh),
                                step, tail_s)
                cells.append(f"{j['itae_deg_s2']:.1f}, {'LIMIT CYCLE' if j['limit_cycle'] else 'no cycle'}, "
                             f"overshoot {100 * j['overshoot_share']:.0f} %, {'passes' if j['passed'] else 'fails'}")
            print(f"| {hull} {step:g} deg | " + " | ".join(cells) + " |", flush=True)


def campaigns(variants: dict, runs: list, conditions: int) -> None:
    """``runs``: (campaign, [variant names]); each variant a preset file of vbac.yaml with its overrides."""
    with tempfile.TemporaryDirectory() as d:
        paths = {}
        for name, over in variants.items():
            data = yaml.safe_load((ROOT / "configs" / "controllers" / "vbac.yaml").read_text())
            data["params"].update(over)
            data.pop("per_scenario", None)
            path = Path(d) / f"vbac-{name}.yaml"
            path.write_text(yaml.safe_dump(data, sort_keys=False))
            paths[name] = str(path)
        for spec, names in runs:
            subprocess.run([sys.executable, "-m", "usv_mav.cli.sitl", "campaign", spec, "--out",
                            str(Path(d) / spec), "--workers", "1", "--quiet", "--conditions", str(conditions),
                            "--controllers", ",".join(paths[n] for n in names)], check=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--section", choices=("linearize", "layer-rate", "servo"), default="linearize")
    ap.add_argument("--conditions", type=int, default=200, help="first N conditions of each campaign")
    args = ap.parse_args()
    if args.section == "linearize":
        variants = {m: {"linearize_about": m} for m in MODES}
        hull_rows(variants, ("otter", "lanxin", "mariner"))
        for name in ("weak", "strong", "realistic", "strong-realistic"):
            cells = [f"{run_inprocess(load_scenario(name), preset(**o)).summary['itae_deg_s2']:.1f}"
                     for o in variants.values()]
            print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
        campaigns(variants, [("train", ["measured", "nominal"]), ("hulls-train", ["measured", "auto"])],
                  args.conditions)
    elif args.section == "servo":
        spec = load_campaign("train")
        print("| train condition | told | ITAE | rudder travel [deg] | calm limit cycle |\n|---|---|---|---|---|")
        for i in LC_TRAIN_CONDITIONS:
            scen = spec.scenario(spec.condition(i))
            told = scen.controller_vehicle()
            true = told.replace("<true servo>", rudder_rate_max_deg_s=scen.plant.edge["rudder_rate_max_deg_s"],
                                rudder_lag_s=scen.plant.rudder_lag_s)
            for label, veh in (("base servo 20 deg/s", told),
                               (f"true servo {scen.plant.edge['rudder_rate_max_deg_s']:.1f} deg/s", true)):
                sc = dataclasses.replace(scen, nominal_vehicle=veh)
                s = run_inprocess(sc, preset()).summary
                c = run_inprocess(calm_scenario(sc), preset()).summary
                lc = metrics.is_limit_cycle({k: v for k, v in c.items() if k.startswith("tail_")})
                print(f"| {i} | {label} | {s['itae_deg_s2']:.1f} | {s['rudder_tv_deg']:.0f} | {lc} |", flush=True)
        shares = {f"share-{x:g}": {"servo_rate_share": x} for x in (1.0, 0.7, 0.5)}
        campaigns(shares, [("train", list(shares))], args.conditions)
    else:
        variants = {"preset": {}, "rate-0.1": {"rb_layer_rate": True, "rb_layer_ratio": 0.1},
                    "rate-0.3": {"rb_layer_rate": True, "rb_layer_ratio": 0.3}}
        hull_rows(variants, ("mariner",))
        campaigns(variants, [("train", list(variants)), ("hulls-train", list(variants))], args.conditions)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
