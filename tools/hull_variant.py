#!/usr/bin/env python3
"""Which dimensionless number of a hull makes a preset fail (docs/hulls.md, "The yaw damper"): the hull
judgement's course changes (usv_mav.experiments.hulls: calm, the hull's steering gear, 20 ms delay, the boat
config's turn reference and yaw damper) on a bundled hull changed by --set, each preset scaled to the changed
hull's true model (not an identified one: the question is the hull, not the fit).

    python tools/hull_variant.py --hull otter --presets adrc-tuned@realistic --steps 10 [--t-to-tau]
        [--set vehicle.alpha_s2_rad2=0.5] [--set plant.rudder_lag_s=0.05] [--step] [--no-damper]

--t-to-tau makes the hull's time constant its time scale tau (T = tau, K x tau / T: the same yaw
acceleration K u_M / T from full rudder, so the same tau), which turns a hull whose rudder turns it faster
than its own damping (tau < T, the Otter and the Mariner) into one like lanxin (tau = T).
"""

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sim_vehicle.scenario import Scenario, load_scenario  # noqa: E402
from usv_mav.autopilot.scaling import hull_scales  # noqa: E402
from usv_mav.experiments import hulls  # noqa: E402
from usv_mav.experiments.compare import load_spec  # noqa: E402
from usv_mav.experiments.sim import run_inprocess  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hull", default="otter", choices=hulls.HULLS)
    ap.add_argument("--presets", default=",".join(hulls.PRESETS))
    ap.add_argument("--steps", default="10,45", help="course changes [deg]")
    ap.add_argument("--set", action="append", default=[], metavar="vehicle.KEY=V|plant.KEY=V")
    ap.add_argument("--t-to-tau", action="store_true", help="T = tau with K u_M / T kept")
    ap.add_argument("--step", action="store_true", help="the target as a step, not on the turn reference")
    ap.add_argument("--no-damper", action="store_true", help="the boat config without its yaw damper")
    a = ap.parse_args()
    zz = load_scenario(f"ident-{a.hull}")
    vk, pk = {}, {}
    for item in a.set:
        key, _, val = item.partition("=")
        group, _, name = key.partition(".")
        if group not in ("vehicle", "plant") or not name or not val:
            ap.error(f"--set {item!r}: expected vehicle.KEY=VALUE or plant.KEY=VALUE")
        (vk if group == "vehicle" else pk)[name] = float(val)
    veh = zz.vehicle.replace("<--set>", **vk) if vk else zz.vehicle
    if a.t_to_tau:
        tau = hull_scales(veh)[0]
        veh = veh.replace("<--t-to-tau>", T_s=tau, K_per_s=veh.K_per_s * tau / veh.T_s)
    plant = zz.plant.replace("<--set>", **pk) if pk else zz.plant
    zz = Scenario(zz.name, "", veh, zz.run, plant, zz.disturbance_spec, zz.source, hull=zz.hull)
    told = zz.controller_vehicle()
    k = hull_scales(told)[0] / hulls.REF_TAU_S
    service = hulls.boat_service(turn=not a.step, damper=not a.no_damper)
    print(f"{a.hull}: K {veh.K_per_s:.4g} 1/s, T {veh.T_s:.4g} s, alpha {veh.alpha_s2_rad2:.4g}, tau "
          f"{hull_scales(told)[0]:.4g} s, lag {plant.rudder_lag_s:g} s, rate {plant.edge['rudder_rate_max_deg_s']:g} "
          f"deg/s; {', '.join(sorted(service)) or 'a step, no damper'}")
    print("\n".join(hulls.TABLE_HEADER))
    for spec in a.presets.split(","):
        preset, _ = load_spec(spec, None)
        for step in (float(s) for s in a.steps.split(",")):
            res = run_inprocess(hulls.course_change(a.hull, step, told, zz), preset, nominal=told, service=service)
            r = hulls.judge(res, step, hulls.TAIL_S * k)
            print(hulls.table_row(spec, step, r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
