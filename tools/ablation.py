#!/usr/bin/env python3
"""Ablation of the paper's controller: the evidence behind docs/paper-fidelity.md.

Runs in process, on the bundled `weak` and `strong` scenarios:
  * the path from `vbac-paper` to `vbac`, one change at a time (cumulative);
  * `vbac` with each of its changes reverted alone;
  * readings of the paper that we rejected (degrees in eqs. 10 and 28, no eps freeze, ...);
  * with --real-boat: the real-boat changes of `vbac` (docs/paper-fidelity.md section 7), one at a time, on
    `realistic` and `strong-realistic` and their calm twins (the limit-cycle verdict), and the P(t) choice
    (frozen vs fixed) on `weak` and `strong`;
  * with --estimator N: `vbac` with the Kalman filter of usv_mav.control.estimator off and on (section 13) on
    those four scenarios and on the first N conditions of the campaign's `train` set (never `heldout`).

    .venv/bin/python tools/ablation.py [--markdown docs/ablation.md] [--jobs 2]
    .venv/bin/python tools/ablation.py --real-boat
    .venv/bin/python tools/ablation.py --estimator 200 --jobs 1
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sim_vehicle.scenario import load_scenario  # noqa: E402
from usv_mav.autopilot.presets import load_preset  # noqa: E402
from usv_mav.control.vbac import NOISE_AWARE_OFF  # noqa: E402
from usv_mav.experiments import metrics  # noqa: E402
from usv_mav.experiments.campaign.runner import run_pair  # noqa: E402
from usv_mav.experiments.campaign.spec import load_campaign  # noqa: E402
from usv_mav.experiments.campaign.summary import markdown, summarize  # noqa: E402
from usv_mav.experiments.compare import calm_scenario  # noqa: E402
from usv_mav.experiments.sim import run_inprocess  # noqa: E402

# Cumulative path vbac-paper -> vbac; each entry: (label, overrides added at this step).
PATH = [
    ("vbac-paper (printed design + repairs)", {}),
    ("+ continuous variable bandwidth (Remark 1)", {"bandwidth_mode": "continuous", "wn_min_rad_s": 0.3255}),
    ("+ consistent pre-filter, w_f = 2 rad/s", {"reference_mode": "prefilter", "ref_wf_rad_s": 2.0}),
    ("+ robust smoothing width 0.005", {"rb_width": 0.005}),
    ("+ shunting filter A = b0 = 20", {"shunt_a": 20.0, "shunt_b0": 20.0}),
    ("+ RBF Gamma = 1", {"nn_gamma": 1.0}),
    ("+ observer at 8 rad/s, zeta 0.7: k1 = 11.2, k2 = 64", {"k1": 11.2, "k2": 64.0}),
    ("+ RBF adaptation off, Gamma = 0", {"nn_gamma": 0.0}),
    ("+ Kalman filter's yaw rate and disturbance, q_d 2.5", {"estimator": "kalman_d", "kf_d_walk_deg_s2": 2.5}),
    ("+ its noises matched over 10 s", {"kf_adapt_tau_s": 10.0}),
    ("+ its course in the errors", {"kf_course": True}),
    ("+ duty governor at 5 deg/s", {"duty_target_deg_s": 5.0}),
    ("+ servo lag adapted while rate-limited, 5 s (= vbac)", {"servo_lag_adapt_s": 5.0}),
]

# NOISE_AWARE_OFF (usv_mav.control.vbac) is the default before its noise-aware changes: the studies of sections
# 7, 8 and 13 start from it, as they did when they chose those changes.

# vbac with one change reverted to the paper's value.
REVERT = [
    ("vbac, printed bandwidth", {"bandwidth_mode": "printed"}),
    ("vbac, printed G1/G2 reference", {"reference_mode": "printed", "ref_wf_rad_s": 4.0}),
    ("vbac, pre-filter at the paper's w_f = 4", {"ref_wf_rad_s": 4.0}),
    ("vbac, robust width 0.05 (vbac-paper's)", {"rb_width": 0.05}),
    ("vbac, shunting A = b0 = 1 (paper)", {"shunt_a": 1.0, "shunt_b0": 1.0}),
    ("vbac, RBF Gamma = 1e-4 (paper)", {"nn_gamma": 1e-4}),
    ("vbac, RBF Gamma = 1", {"nn_gamma": 1.0}),
    ("vbac, observer k1 = 1, k2 = 30 (paper), no filter", {**NOISE_AWARE_OFF, "k1": 1.0, "k2": 30.0}),
    ("vbac, no Kalman filter (the observer's d^)", NOISE_AWARE_OFF),
    ("vbac, the filter's noises fixed as told", {"kf_adapt_tau_s": 0.0}),
    ("vbac, the measured course in the errors", {"kf_course": False}),
    ("vbac, no duty governor", {"duty_target_deg_s": 0.0}),
    ("vbac, the servo's lag as told", {"servo_lag_adapt_s": 0.0}),
]

# Readings of vbac-paper that we considered and rejected, and sensitivity of what the paper leaves open.
READINGS = [
    ("vbac-paper, signals in degrees in (10), (28)", {"signal_unit_deg": 1.0}),
    ("vbac-paper, eps not frozen while saturated", {"nu_freeze": False}),
    ("vbac-paper, robust width 0.005", {"rb_width": 0.005}),
    ("vbac-paper, robust width 0.5", {"rb_width": 0.5}),
    ("vbac-paper, no robust term (gamma = 0)", {"rb_gamma": 0.0}),
    ("vbac-paper, no observer (k1 = k2 = 0)", {"k1": 0.0, "k2": 0.0}),
]


# The real-boat changes of vbac, cumulative from the old default (all off, the paper's observer k1 = 1, k2 = 30,
# the RBF network adapting) to the new one; then two alternatives to the default.
_OFF = {**NOISE_AWARE_OFF, "servo_aware": False, "rb_layer_ratio": 0.0, "bumpless": False}
_PAPER_DOB = {**NOISE_AWARE_OFF, "k1": 1.0, "k2": 30.0, "nn_gamma": 1.0}
REAL_BOAT = [
    ("old default (no real-boat change)", {**_OFF, **_PAPER_DOB}),
    ("+ servo model for observer and adaptation, freeze while rate-limited", {**_OFF, "servo_aware": True,
                                                                               **_PAPER_DOB}),
    ("+ robust boundary layer at 0.3 x servo bandwidth", dict(_PAPER_DOB)),
    ("+ observer at 8 rad/s, zeta 0.7: k1 = 11.2, k2 = 64", {**NOISE_AWARE_OFF, "nn_gamma": 1.0}),
    ("+ RBF adaptation off, Gamma = 0", NOISE_AWARE_OFF),
    ("+ Kalman filter's yaw rate and disturbance, q_d 2.5, its noises matched", {"duty_target_deg_s": 0.0,
                                                                                  "kf_course": False,
                                                                                  "servo_lag_adapt_s": 0.0}),
    ("+ its course in the errors", {"duty_target_deg_s": 0.0, "servo_lag_adapt_s": 0.0}),
    ("+ duty governor at 5 deg/s", {"servo_lag_adapt_s": 0.0}),
    ("+ servo lag adapted while rate-limited (= vbac)", {}),
    ("(no filter) + gains on the estimate", {**NOISE_AWARE_OFF, "estimate_gains": True}),
    ("(no filter) with the observer at 3 rad/s, zeta 0.7", {**NOISE_AWARE_OFF, "dob_wn_rad_s": 3.0, "dob_zeta": 0.7}),
]

# The default's observer and RBF adaptation, chosen on the campaign's train set (never heldout): vbac variants
# beside the tuned PID as the common peer (docs/paper-fidelity.md section 8).
OBSERVER_TRAIN = [
    ("paper observer k1 = 1, k2 = 30, RBF Gamma = 1 (the old default)", dict(_PAPER_DOB)),
    ("observer at 2 rad/s, zeta 0.7, RBF Gamma = 1",
     {**NOISE_AWARE_OFF, "dob_wn_rad_s": 2.0, "dob_zeta": 0.7, "nn_gamma": 1.0}),
    ("observer at 4 rad/s, zeta 0.7, RBF Gamma = 1",
     {**NOISE_AWARE_OFF, "dob_wn_rad_s": 4.0, "dob_zeta": 0.7, "nn_gamma": 1.0}),
    ("observer at 8 rad/s, zeta 0.7, RBF Gamma = 1", {**NOISE_AWARE_OFF, "nn_gamma": 1.0}),
    ("observer at 8 rad/s, zeta 0.7, RBF Gamma = 0.1", {**NOISE_AWARE_OFF, "nn_gamma": 0.1}),
    ("observer at 8 rad/s, zeta 0.7, RBF Gamma = 0 (= vbac)", {**NOISE_AWARE_OFF}),
    ("observer at 4 rad/s, zeta 0.7, RBF Gamma = 0", {**NOISE_AWARE_OFF, "dob_wn_rad_s": 4.0, "dob_zeta": 0.7}),
    ("vbac + gains on the estimate", {**NOISE_AWARE_OFF, "estimate_gains": True}),
]


def _observer_pair(job):
    label, over, index = job
    spec = load_campaign("train", ["pid-tuned"])
    cond = spec.condition(index)
    if over is None:
        row = run_pair(spec, cond, 0)
    else:
        base = load_preset("vbac")
        row = run_pair(spec, cond, 0, dataclasses.replace(base, params=base.params.replace("<ablation>", **over)))
    row["controller"] = label
    return row


def observer_campaign(n: int, jobs: int) -> str:
    """The OBSERVER_TRAIN variants and pid-tuned over the first ``n`` train conditions: the campaign summary."""
    labels = [lab for lab, _ in OBSERVER_TRAIN] + ["pid-tuned"]
    work = [(lab, over, i) for i in range(n) for lab, over in OBSERVER_TRAIN + [("pid-tuned", None)]]
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        rows = list(ex.map(_observer_pair, work, chunksize=8))
    return markdown(summarize(rows, labels), f"vbac's observer on the first {n} train conditions")


# The Kalman filter of usv_mav.control.estimator against the default (docs/paper-fidelity.md section 13).
# The filter's defaults (kf_d_walk 1.24 deg/s^2/sqrt(s), kf_rate_walk 0.5 deg/s/sqrt(s)) come from `realistic`'s
# noise; the q_d rows are its knob (the first 50 train conditions chose them); the observer-bandwidth rows are
# the default's own knob, for the trade of ITAE against rudder travel at equal travel.
ESTIMATOR = [
    ("vbac (no filter)", {**NOISE_AWARE_OFF}),
    ("vbac + gains on the observer's x2^ (estimate_gains)", {**NOISE_AWARE_OFF, "estimate_gains": True}),
    ("vbac + KF yaw rate for the gains (estimator: kalman)", {**NOISE_AWARE_OFF, "estimator": "kalman"}),
    ("vbac + KF yaw rate and course (kalman, kf_course)",
     {**NOISE_AWARE_OFF, "estimator": "kalman", "kf_course": True}),
    ("vbac + KF yaw rate, KF d for u_dob (kalman_d)", {**NOISE_AWARE_OFF, "estimator": "kalman_d"}),
    ("kalman_d, q_d 2.5", {**NOISE_AWARE_OFF, "estimator": "kalman_d", "kf_d_walk_deg_s2": 2.5}),
    ("kalman_d, q_d 4", {**NOISE_AWARE_OFF, "estimator": "kalman_d", "kf_d_walk_deg_s2": 4.0}),
    ("kalman_d, q_d 6", {**NOISE_AWARE_OFF, "estimator": "kalman_d", "kf_d_walk_deg_s2": 6.0}),
    ("kalman_d, q_d 6, q_r 0.2",
     {**NOISE_AWARE_OFF, "estimator": "kalman_d", "kf_d_walk_deg_s2": 6.0, "kf_rate_walk_deg_s": 0.2}),
    ("no filter, observer at 4 rad/s, zeta 0.7", {**NOISE_AWARE_OFF, "dob_wn_rad_s": 4.0, "dob_zeta": 0.7}),
    ("no filter, observer at 6 rad/s, zeta 0.7", {**NOISE_AWARE_OFF, "dob_wn_rad_s": 6.0, "dob_zeta": 0.7}),
    ("no filter, observer at 10 rad/s, zeta 0.7", {**NOISE_AWARE_OFF, "dob_wn_rad_s": 10.0, "dob_zeta": 0.7}),
    ("kalman_d, q_d 2.5, its noises matched over 10 s", {"duty_target_deg_s": 0.0}),
    ("kalman_d, q_d 2.5, noises matched, duty governor 5 deg/s (= vbac)", {}),
    ("kalman_d, q_d 2.5, noises matched, duty governor 3 deg/s", {"duty_target_deg_s": 3.0}),
]

_TRAIN = {}


def _train_spec():
    if "spec" not in _TRAIN:
        _TRAIN["spec"] = load_campaign("train", ["pid-tuned"])
    return _TRAIN["spec"]


def _estimator_pair(job):
    label, over, index = job
    spec = _train_spec()
    base = load_preset("vbac")
    row = run_pair(spec, spec.condition(index), 0, dataclasses.replace(base, params=base.params.replace(
        "<ablation>", **over)))
    row["controller"] = label
    return row


def _map(fn, work, jobs: int):
    """fn over work: in this process with one job (no worker process), else in a pool of ``jobs``."""
    if jobs <= 1:
        return [fn(w) for w in work]
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        return list(ex.map(fn, work, chunksize=4))


def estimator_study(n: int, jobs: int, variants=None) -> str:
    """The ESTIMATOR variants on realistic, strong-realistic and their calm twins, and on the first ``n`` train
    conditions: ITAE, rudder travel per 100 s, limit cycles; on train also the per-condition ITAE ratio to
    the variant without the filter (the first) and the campaign summary against the best listed variant."""
    variants = variants or ESTIMATOR
    scens = ("realistic", "strong-realistic")
    res = _map(_real_boat_run, [(lab, over, sc, calm) for lab, over in variants for sc in scens
                                for calm in (False, True)], jobs)
    lines = _scenario_table(variants, scens, res)
    if n <= 0:
        return "\n".join(lines)
    rows = _map(_estimator_pair, [(lab, over, i) for i in range(n) for lab, over in variants], jobs)
    ref = variants[0][0]
    base_itae = {r["condition_index"]: r["itae_deg_s2"] for r in rows if r["controller"] == ref}
    lines += ["", f"First {n} `train` conditions (ITAE [deg*s^2]; travel per 100 s of run; ratio: per condition, "
                  f"to `{ref}`):", "",
              "| vbac variant | ITAE mean | median | ITAE / no filter: mean | median | p90 | worst | "
              "limit cycle | travel per 100 s: mean [deg] | median |", "|---|---|---|---|---|---|---|---|---|---|"]
    for lab, _ in variants:
        mine = [r for r in rows if r["controller"] == lab]
        itae = [r["itae_deg_s2"] for r in mine]
        ratio = [r["itae_deg_s2"] / base_itae[r["condition_index"]] for r in mine]
        tv100 = [100.0 * r["rudder_tv_deg"] / r["duration_s"] for r in mine]
        lc = sum(bool(r["limit_cycle"]) for r in mine) / len(mine)
        lines.append(f"| {lab} | {_mean(itae):.0f} | {_median(itae):.0f} | {_mean(ratio):.3f} | {_median(ratio):.3f} | "
                     f"{_pct(ratio, 90):.3f} | {max(ratio):.2f} | {100 * lc:.1f} % | {_mean(tv100):.0f} | "
                     f"{_median(tv100):.0f} |")
    lines += ["", markdown(summarize(rows, [lab for lab, _ in variants]),
                           f"The same rows, the campaign summary (ratio to the best other listed variant)")]
    return "\n".join(lines)


def _mean(x):
    return sum(x) / len(x)


def _median(x):
    return _pct(x, 50)


def _pct(x, q):
    return float(np.percentile(np.asarray(x, dtype=float), q))


P_CHOICE = [("vbac-paper", "frozen"), ("vbac-paper", "fixed"), ("vbac", "frozen"), ("vbac", "fixed")]


def _real_boat_run(job):
    label, over, scen_name, calm = job
    scen = load_scenario(scen_name)
    if calm:
        scen = calm_scenario(scen)
    preset = load_preset("vbac")
    ctrl = preset.cls(preset.params.replace("<ablation>", **over), scen.controller_vehicle())
    s = run_inprocess(scen, preset, ctrl).summary
    tail = {k: v for k, v in s.items() if k.startswith("tail_")}
    return label, scen_name, calm, s["itae_deg_s2"], s["rudder_tv_deg"], metrics.is_limit_cycle(tail)


def _p_run(job):
    base, mode, scen_name = job
    scen = load_scenario(scen_name)
    preset = load_preset(base)
    ctrl = preset.cls(preset.params.replace("<ablation>", lyapunov_mode=mode), scen.controller_vehicle())
    return base, mode, scen_name, run_inprocess(scen, preset, ctrl).summary["itae_deg_s2"]


def _scenario_table(variants, scens, res) -> list[str]:
    """Markdown rows, one per variant: ITAE / travel on each scenario and the calm twin's verdict."""
    by = {(lab, sc, calm): (itae, tv, lc) for lab, sc, calm, itae, tv, lc in res}
    lines = ["| vbac variant | realistic ITAE / travel [deg] | calm twin | strong-realistic ITAE / travel | "
             "calm twin |", "|---|---|---|---|---|"]
    for lab, _ in variants:
        cells = []
        for sc in scens:
            itae, tv, _ = by[(lab, sc, False)]
            _, ctv, lc = by[(lab, sc, True)]
            cells += [f"{itae:.1f} / {tv:.0f}", f"{'LIMIT CYCLE' if lc else 'settles'} ({ctv:.0f} deg)"]
        lines.append(f"| {lab} | " + " | ".join(cells) + " |")
    return lines


def real_boat(jobs: int) -> str:
    scens = ("realistic", "strong-realistic")
    work = [(lab, over, sc, calm) for lab, over in REAL_BOAT for sc in scens for calm in (False, True)]
    res = _map(_real_boat_run, work, jobs)
    pres = _map(_p_run, [(b, m, sc) for b, m in P_CHOICE for sc in ("weak", "strong")], jobs)
    lines = _scenario_table(REAL_BOAT, scens, res)
    lines += ["", "| preset | P | ITAE weak | ITAE strong |", "|---|---|---|---|"]
    pb = {(b, m, sc): v for b, m, sc, v in pres}
    for b, m in P_CHOICE:
        lines.append(f"| {b} | {m} | {pb[(b, m, 'weak')]:.1f} | {pb[(b, m, 'strong')]:.1f} |")
    return "\n".join(lines)


def _variants():
    out, acc = [], {}
    for label, over in PATH:
        acc = {**acc, **over}
        out.append(("path", label, "vbac-paper", dict(acc)))
    out += [("revert", label, "vbac", over) for label, over in REVERT]
    out += [("reading", label, "vbac-paper", over) for label, over in READINGS]
    return out


def _run(job):
    group, label, base, over, scen_name = job
    scen = load_scenario(scen_name)
    preset = load_preset(base, scen_name)
    try:
        ctrl = preset.cls(preset.params.replace("<ablation>", **over), scen.controller_vehicle())
        r = run_inprocess(scen, preset, ctrl)
    except (ArithmeticError, ValueError) as exc:
        return group, label, scen_name, {"error": type(exc).__name__}
    s = r.summary
    tr = r.trace
    nn = float(max(abs(x) for x in tr["sig_u_nn_deg"])) if "sig_u_nn_deg" in tr else math.nan
    return group, label, scen_name, {"itae": s["itae_deg_s2"], "overshoot": s["overshoot_deg"],
                                     "max_rudder": s["max_abs_rudder_deg"], "sat": s["saturated_fraction"],
                                     "max_u_nn": nn, "eps_end": float(tr["sig_eps"][-1])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", type=Path, default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--real-boat", action="store_true", help="the real-boat changes and the P(t) choice instead")
    ap.add_argument("--observer-campaign", type=int, default=0, metavar="N",
                    help="the default's observer against alternatives on the first N train conditions instead")
    ap.add_argument("--estimator", type=int, default=None, metavar="N",
                    help="vbac with the Kalman filter off and on, on the real-boat scenarios and the first N train "
                         "conditions (0: the scenarios only) instead")
    args = ap.parse_args()
    if args.estimator is not None:
        print(estimator_study(args.estimator, args.jobs))
        return 0
    if args.observer_campaign:
        print(observer_campaign(args.observer_campaign, args.jobs))
        return 0
    if args.real_boat:
        print(real_boat(args.jobs))
        return 0
    jobs = [(g, lab, base, over, s) for g, lab, base, over in _variants() for s in ("weak", "strong")]
    with ProcessPoolExecutor(max_workers=args.jobs) as ex:
        results = list(ex.map(_run, jobs))
    table = {}
    for g, lab, s, res in results:
        table.setdefault((g, lab), {})[s] = res
    lines = ["| group | variant | ITAE weak | ITAE strong | overshoot weak [deg] | max rudder [deg] | "
             "saturated | max abs u_nn [deg] | eps at end |", "|---|---|---|---|---|---|---|---|---|"]

    def cell(res, key, fmt):
        if "error" in res:
            return res["error"]
        v = res[key]
        return fmt.format(v) if math.isfinite(v) else "diverged"

    for (g, lab), by in table.items():
        w, st = by["weak"], by["strong"]
        lines.append(f"| {g} | {lab} | {cell(w, 'itae', '{:.1f}')} | {cell(st, 'itae', '{:.1f}')} | "
                     f"{cell(w, 'overshoot', '{:.2f}')} | {cell(w, 'max_rudder', '{:.1f}')} | {cell(w, 'sat', '{:.3f}')} | "
                     f"{cell(w, 'max_u_nn', '{:.4f}')} | {cell(w, 'eps_end', '{:.4g}')} |")
    text = "\n".join(lines)
    print(text)
    if args.markdown:
        args.markdown.write_text("# Ablation of the paper's controller\n\nGenerated by `.venv/bin/python tools/ablation.py "
                                 "--markdown docs/ablation.md` (in-process, bundled `weak`/`strong` scenarios, "
                                 "50 Hz calls, 1 ms internal step). ITAE in deg*s^2.\n\n" + text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
