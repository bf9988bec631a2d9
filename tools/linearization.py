#!/usr/bin/env python3
"""Where K(t) of eq. (18) is linearized (docs/paper-fidelity.md section 10): vbac with ``linearize_about``
measured against nominal (x2d, eq. 5) and auto (the preset's), on the calm course changes of tools/hulls.py
(told the identified model of docs/hulls.json) and the bundled scenarios; then measured against nominal on the
campaign ``train`` and measured against auto on ``hulls-train`` (never a heldout set).

    .venv/bin/python tools/linearization.py [--conditions 200]
"""

from __future__ import annotations

import argparse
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
from usv_mav.experiments import hulls  # noqa: E402
from usv_mav.experiments.sim import run_inprocess  # noqa: E402

MODES = ("measured", "nominal", "auto")


def preset(mode: str):
    p = load_preset("vbac")
    p.params = p.params.replace("linearize_about", linearize_about=mode)
    return p


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--conditions", type=int, default=200, help="first N conditions of each campaign")
    args = ap.parse_args()
    nominal = {h["hull"]: h["nominal"] for h in json.loads((ROOT / "docs" / "hulls.json").read_text())}
    print("| run | " + " | ".join(MODES) + " |\n|---|---|---|---|")
    for hull in ("otter", "lanxin", "mariner"):
        zz = load_scenario(f"ident-{hull}")
        veh = VEHICLE_PARAMS.parse(nominal[hull], "<identified>")
        tail_s = hulls.TAIL_S * hull_scales(zz.vehicle)[0] / hulls.REF_TAU_S
        for step in hulls.STEPS_DEG:
            cells = []
            for mode in MODES:
                j = hulls.judge(run_inprocess(hulls.course_change(hull, step, veh, zz), preset(mode), nominal=veh),
                                step, tail_s)
                cells.append(f"{j['itae_deg_s2']:.1f}, {'LIMIT CYCLE' if j['limit_cycle'] else 'no cycle'}, "
                             f"overshoot {100 * j['overshoot_share']:.0f} %, {'passes' if j['passed'] else 'fails'}")
            print(f"| {hull} {step:g} deg | " + " | ".join(cells) + " |", flush=True)
    for name in ("weak", "strong", "realistic", "strong-realistic"):
        cells = [f"{run_inprocess(load_scenario(name), preset(m)).summary['itae_deg_s2']:.1f}" for m in MODES]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    with tempfile.TemporaryDirectory() as d:
        paths = {}
        for mode in MODES:
            data = yaml.safe_load((ROOT / "configs" / "controllers" / "vbac.yaml").read_text())
            data["params"]["linearize_about"] = mode
            data.pop("per_scenario", None)
            path = Path(d) / f"vbac-{mode}.yaml"
            path.write_text(yaml.safe_dump(data, sort_keys=False))
            paths[mode] = str(path)
        for spec, pair in (("train", ("measured", "nominal")), ("hulls-train", ("measured", "auto"))):
            subprocess.run([sys.executable, "-m", "usv_mav.cli.sitl", "campaign", spec, "--out",
                            str(Path(d) / spec), "--workers", "1", "--quiet", "--conditions", str(args.conditions),
                            "--controllers", ",".join(paths[m] for m in pair)], check=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
