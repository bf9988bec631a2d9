#!/usr/bin/env python3
"""The similarity check of the scaling rule (docs/paper-fidelity.md section 17), with its figures: each preset on
lanxin's calm 10 deg change, on the same hull made 20 times slower in time, and on it turned twice as hard by
half the rudder (usv_mav.experiments.hulls.similar_change). A correctly scaled preset shows the same overshoot,
the same rudder travel in units of the rudder limit and ITAE / k^2; tests/unit/test_scaling_invariance.py
asserts it.

    python tools/similarity.py [--presets vbac,vbac-paper,vbac-tuned@realistic,adrc,pid-paper,cascade]
"""

import argparse
import dataclasses
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from usv_mav.autopilot.presets import load_preset, load_vehicle  # noqa: E402
from usv_mav.experiments import hulls  # noqa: E402
from usv_mav.experiments.sim import run_inprocess  # noqa: E402

CASES = ((1.0, 1.0), (20.0, 1.0), (1.0, 2.0))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--presets", default="vbac,vbac-paper,vbac-tuned@realistic,adrc,pid-paper,cascade")
    a = ap.parse_args()
    print("| preset | hull (time x k, rudder x m) | overshoot [deg] | rudder travel x m [deg] | ITAE / k^2 [deg*s^2] |")
    print("|---|---|---|---|---|")
    for spec in a.presets.split(","):
        name, _, entry = spec.partition("@")
        preset = load_preset(name, entry or None)
        if entry:  # a tuned preset is stated for the plant it was tuned on; here for lanxin's model, as the rest
            preset = dataclasses.replace(preset, design=load_vehicle("lanxin"))
        for k, m in CASES:
            scen = hulls.similar_change(k, m)
            s = run_inprocess(scen, preset, nominal=scen.controller_vehicle()).summary
            print(f"| {spec} | k {k:g}, m {m:g} | {s['overshoot_deg']:.3f} | {s['rudder_tv_deg'] * m:.1f} | "
                  f"{s['itae_deg_s2'] / k ** 2:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
