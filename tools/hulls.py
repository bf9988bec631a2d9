#!/usr/bin/env python3
"""Any hull (issue 15): identification from each bundled hull's identification manoeuvre (scenario ident-HULL:
four small-amplitude rudder steps, then the zig-zag 30/30), then every preset scaled to the
identified model through a 10 deg and a 45 deg course change, on the course-change reference of the boat
config (configs/autopilot-boat.yaml `turn`; --step: the target as a step instead) with its yaw damper
(`damper`; --no-damper: without); writes docs/hulls.json and prints a table.

    python tools/hulls.py [--hulls lanxin,otter,mariner] [--json docs/hulls.json] [--step] [--no-damper]
"""

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from usv_mav.experiments import hulls  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hulls", default=",".join(hulls.HULLS))
    ap.add_argument("--json", type=Path, default=ROOT / "docs" / "hulls.json")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--step", action="store_true", help="hand the controllers the new target as a step")
    ap.add_argument("--no-damper", action="store_true", help="without the boat config's yaw damper")
    a = ap.parse_args()
    names = a.hulls.split(",")
    with ProcessPoolExecutor(a.jobs) as ex:
        service = hulls.boat_service(turn=not a.step, damper=not a.no_damper)
        out = list(ex.map(partial(hulls.run_hull, service=service), names))
    a.json.write_text(json.dumps(out, indent=1, default=float) + "\n")
    print(f"course change: the boat config's {out[0]['service'] or 'nothing (a step, no damper)'}; "
          f"passed {sum(r['passed'] for h in out for r in h['rows'])} of {sum(len(h['rows']) for h in out)}")
    for h in out:
        t, fv, ci = h["true"], h["fit"], h["ci95"]
        print(f"## {h['hull']}: identified K {fv['K_per_s']:.4g} (true {t['K_per_s']:.4g}, "
              f"{100 * (fv['K_per_s'] / t['K_per_s'] - 1):+.1f} %), T {fv['T_s']:.4g} (true {t['T_s']:.4g}, "
              f"{100 * (fv['T_s'] / t['T_s'] - 1):+.1f} %), alpha {fv['alpha_s2_rad2']:.4g} (true "
              f"{t['alpha_s2_rad2']:.4g}, {100 * (fv['alpha_s2_rad2'] / t['alpha_s2_rad2'] - 1):+.1f} %)")
        print("\n".join(hulls.TABLE_HEADER))
        for r in h["rows"]:
            print(hulls.table_row(r["controller"], r["step_deg"], r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
