"""Any hull: identify each bundled hull from its own identification manoeuvre (small-amplitude rudder steps,
then the zig-zag 30/30: scenario ident-HULL), then run every preset, scaled to the
identified model (usv_mav.autopilot.scaling) with no hand-tuning, through a 10 deg and a 45 deg course change
on the true hull (tools/hulls.py writes docs/hulls.md from this).

The course-change runs are the limit-cycle criterion's calm runs (metrics.is_limit_cycle): the hull's
steering gear and a 20 ms sensor delay, no noise, no disturbance, the run and the tail window stretched by
the hull's time scale tau (100 s and 40 s on lanxin). A run passes when its overshoot is under 10 % of the
change, it does not limit-cycle and it has settled (|error| under 5 % of the change over the last tail).
"""

from __future__ import annotations

import numpy as np

from sim_vehicle.env import CourseEnv
from sim_vehicle.scenario import Scenario, load_scenario

from ..autopilot.presets import load_vehicle
from ..autopilot.scaling import hull_scales, plant_of
from ..autopilot.vehicle_model import VEHICLE_PARAMS
from ..common.configfiles import bundled_dir, load_yaml
from ..common.units import rad_to_deg, wrap_pi
from . import identify, metrics
from .compare import load_spec
from .sim import make_autopilot, run_inprocess

HULLS = ("lanxin", "otter", "mariner")
PRESETS = ("vbac-paper", "vbac", "vbac-tuned@realistic", "pid-paper", "pid-tuned@realistic", "cascade",
           "cascade-tuned@realistic", "adrc", "adrc-tuned@realistic")
STEPS_DEG = (10.0, 45.0)
OVERSHOOT_SHARE = 0.10
SETTLED_SHARE = 0.05
REF_TAU_S = 0.6          # lanxin's tau: the run lengths below are for it, stretched by tau / REF_TAU_S
RUN_S, TAIL_S = 100.0, 40.0


def manoeuvre_record(scenario: Scenario) -> identify.Record:
    """Run a manoeuvre scenario in-process and keep what the autopilot saw: the measured (noisy, delayed)
    course and yaw rate and the commanded rudder, as a log would."""
    step = 1.0 / scenario.run.control_rate_hz
    env = CourseEnv(scenario.vehicle, scenario.plant, scenario.make_disturbance(), step)
    ap = make_autopilot(scenario, load_spec("pid-paper", None)[0])
    obs, _ = env.reset(seed=scenario.run.seed, course_rad=scenario.run.initial_course_rad)
    t, c, r, u = [], [], [], []
    for _ in range(int(round(scenario.run.duration_s / step))):
        _, cmd = ap.attitude(obs.t_s, obs.t_s, wrap_pi(obs.course_rad), obs.yaw_rate_rad_s)
        t.append(obs.t_s)
        c.append(obs.course_rad)
        r.append(obs.yaw_rate_rad_s)
        u.append(0.0 if cmd is None else cmd)
        if ap.manoeuvre is not None and ap.manoeuvre.done:
            break
        obs, _ = env.step(u[-1])
    return identify.Record(np.array(t), np.unwrap(np.array(c)), np.array(r), np.array(u),
                           scenario.vehicle.rudder_max_rad, scenario.name, "commanded rudder", 0.0)


def true_model(scenario: Scenario) -> dict:
    """What an identification should find: eq. (1) with Delta folded in, and the steering gear."""
    p = scenario.plant
    v = plant_of(scenario.vehicle, p.delta)
    return {"K_per_s": v.K_per_s, "T_s": v.T_s, "alpha_s2_rad2": v.alpha_s2_rad2,
            "rudder_lag_s": p.rudder_lag_s, "rudder_rate_max_deg_s": rad_to_deg(p.rudder_rate_max_rad_s)}


def identified_vehicle(f: identify.Fit, rudder_max_deg: float):
    """The model the controllers are told: eq. (1) and the steering gear as identified (``usv-sitl identify``
    writes the same keys)."""
    v = f.values
    return VEHICLE_PARAMS.parse({"K_per_s": v["K_per_s"], "T_s": v["T_s"], "alpha_s2_rad2": v["alpha_s2_rad2"],
                                 "rudder_max_deg": rudder_max_deg, **f.servo_model()}, "<identified>")


def course_change(hull: str, step_deg: float, nominal, zigzag: Scenario) -> Scenario:
    """The calm course change on the true hull of ``zigzag`` (its plant without noise), stretched by tau."""
    k = hull_scales(zigzag.vehicle)[0] / REF_TAU_S
    plant = zigzag.plant.replace("<course change>", heading_noise_deg=0.0, yaw_rate_noise_deg_s=0.0)
    run = zigzag.run.replace("<course change>", duration_s=RUN_S * k, target_course_deg=step_deg,
                             initial_course_deg=0.0)
    return Scenario(f"{hull}-step{step_deg:g}", "", zigzag.vehicle, run, plant, {"kind": "none"}, zigzag.source,
                    hull=zigzag.hull)


def judge(result, step_deg: float, tail_s: float) -> dict:
    tr, s = result.trace, result.summary
    tail = metrics.tail_oscillation(tr["t_s"], tr["error_deg"], tr["rudder_deg"], tail_s)
    late = tr["t_s"] >= tr["t_s"][-1] - tail_s
    settled = float(np.max(np.abs(tr["error_deg"][late]))) <= SETTLED_SHARE * step_deg
    lc = metrics.is_limit_cycle(tail)
    over = s["overshoot_deg"] / step_deg
    return {"itae_deg_s2": s["itae_deg_s2"], "overshoot_share": over, "limit_cycle": lc, "settled": settled,
            "rudder_tv_deg": s["rudder_tv_deg"], "passed": bool(over < OVERSHOOT_SHARE and not lc and settled)}


TABLE_HEADER = ("| controller | step [deg] | ITAE [deg*s^2] | overshoot [% of step] | limit cycle | settled | rudder "
                "travel [deg] | passed |", "|---|---|---|---|---|---|---|---|")


def table_row(controller: str, step_deg: float, r: dict) -> str:
    """One judged course change (:func:`judge`'s dict) as a row under TABLE_HEADER (tools/hulls.py,
    tools/hull_variant.py)."""
    return (f"| {controller} | {step_deg:g} | {r['itae_deg_s2']:.1f} | {100 * r['overshoot_share']:.1f} | "
            f"{'yes' if r['limit_cycle'] else 'no'} | {'yes' if r['settled'] else 'no'} | "
            f"{r['rudder_tv_deg']:.0f} | {'yes' if r['passed'] else 'NO'} |")


def boat_service(turn: bool = True, damper: bool = True) -> dict:
    """The boat service config's course-change reference and yaw damper (configs/autopilot-boat.yaml ``turn``,
    ``damper``; either left out on request): what the daemon on a boat runs, and so what a course change is
    judged with."""
    doc = load_yaml(bundled_dir() / "autopilot-boat.yaml")
    return {name: dict(doc.get(name) or {}) for name, on in (("turn", turn), ("damper", damper)) if on}


def run_hull(hull: str, presets=PRESETS, steps=STEPS_DEG, service: dict | None = None) -> dict:
    """Identify ``hull`` from its identification manoeuvre (scenario ident-HULL: small steps, then the zig-zag
    30/30), then every preset (scaled to the identified model) on each course change of the true hull, with
    the boat config's course-change settings (``service``: None = :func:`boat_service`; {} = the defaults, a
    step, no damper)."""
    service = boat_service() if service is None else service
    zz = load_scenario(f"ident-{hull}")
    f = identify.fit(manoeuvre_record(zz))
    nominal = identified_vehicle(f, rad_to_deg(zz.vehicle.rudder_max_rad))
    k = hull_scales(zz.vehicle)[0] / REF_TAU_S
    rows = []
    for spec in presets:
        preset, _ = load_spec(spec, None)
        for step in steps:
            res = run_inprocess(course_change(hull, step, nominal, zz), preset, nominal=nominal, service=service)
            rows.append({"hull": hull, "controller": spec, "step_deg": step, **judge(res, step, TAIL_S * k)})
    return {"hull": hull, "service": service, "true": true_model(zz), "fit": f.values, "ci95": f.ci95,
            "tau_s": hull_scales(nominal)[0], "rows": rows, "nominal": dict(nominal.edge),
            "design": dict(load_vehicle("lanxin").edge)}


def similar_change(k: float, m: float = 1.0) -> Scenario:
    """The calm 10 deg change on lanxin (the ``realistic`` scenario's hull and steering gear, told its true
    model) made k times slower in time (T x k, K / k, alpha x k^2, the gear's lag x k and rate / k, the loop and
    the plant's step k times longer, a 20 ms delay x k) and m times stronger in rudder (K x m with the rudder's
    limit and rate / m: the same yaw accelerations from a smaller rudder). A correctly scaled preset flies it
    as on lanxin: the same overshoot, rudder travel / m and ITAE x k^2 (tests/unit/test_scaling_invariance.py,
    tools/similarity.py)."""
    base = load_scenario("realistic")
    v = base.vehicle
    vehicle = v.replace("<similar hull>", K_per_s=v.K_per_s * m / k, T_s=v.T_s * k,
                        alpha_s2_rad2=v.alpha_s2_rad2 * k * k, rudder_max_deg=v.edge["rudder_max_deg"] / m)
    p = base.plant
    plant = p.replace("<similar hull>", delta=0.0, heading_noise_deg=0.0, yaw_rate_noise_deg_s=0.0,
                      rudder_lag_s=p.rudder_lag_s * k,
                      rudder_rate_max_deg_s=p.edge["rudder_rate_max_deg_s"] / (k * m),
                      plant_dt_s=p.plant_dt_s * k, sensor_delay_s=0.02 * k)
    run = base.run.replace("<similar hull>", duration_s=100.0 * k, control_rate_hz=50.0 / k, target_course_deg=10.0,
                           initial_course_deg=0.0)
    return Scenario(f"step10-x{k:g}-m{m:g}", "", vehicle, run, plant, {"kind": "none"}, base.source)
