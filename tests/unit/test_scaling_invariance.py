"""Gains relative to the hull, checked on the one case where the right answer is known exactly.

A hull slowed down by a factor k in time (T' = k T, K' = K / k, alpha' = k^2 alpha, its steering gear's lag
k times and rate 1/k times, the control loop and the plant's step k times longer) is the same boat seen on a
slower clock: eq. (1) in t' = k t is eq. (1) in t. The rule of usv_mav/autopilot/scaling.py gives it tau' =
k tau and the same rudder scale, so a preset scaled to it must fly the same course change on the slow clock:
the same overshoot and rudder travel, ITAE k^2 times larger (ITAE = int t |e| dt). Any parameter whose
declared dimension is wrong breaks this, and in vbac six did (docs/paper-fidelity.md section 17):
- the shunting filter's b0 (eq. 10), which must equal A for the equilibrium beta = alpha, was unscaled while A
  scaled as a rate: on a 28x slower hull the filter passed 28x the control it was given;
- Theta_2 = e1^T P g2 grows as tau^2, so the robust and RBF adaptation rates (eqs. 22, 24) scale as tau^-5,
  their leakages as tau^4 and the robust term's smoothing width as tau^2 (they were a rate and two numbers);
- four constants the paper leaves unwritten carry units: the 1 (1/s) of the printed bandwidth rule
  wn = 0.5 - |e|, the 1 s^2 of Q = I in eq. (8), the 1 s^3 with which eq. (22) adds x2~ to Theta_3, and the
  unit in which eqs. (10) and (28) read the rudder (rudder x time; the Nussbaum rate lambda then as tau^2).
Each is now a parameter with its dimension, 1 (or the paper's unit) on lanxin, so nothing changes there.
The same holds for the rudder: a hull whose rudder turns it m times harder per degree, with a limit and a rate
m times smaller, has the same yaw accelerations; the rule gives it a rudder scale 1/m times, and a preset
must fly the same change with m times less rudder travel (every controller passes; this checks the rudder
exponents, e.g. ArduPilot's normalised gains per u_M).
"""

from __future__ import annotations

import dataclasses

import pytest

from usv_mav.autopilot.presets import load_preset, load_vehicle
from usv_mav.experiments import hulls
from usv_mav.experiments.sim import run_inprocess

K_SLOW = 20.0  # a 0.6 s hull made a 12 s one
M_STRONG = 2.0  # and one whose rudder turns it twice as hard per degree, with half the rudder


@pytest.mark.parametrize("spec", ["vbac", "vbac-paper", ("vbac-tuned", "realistic"), "adrc", "pid-paper",
                                  "cascade"])
def test_a_preset_flies_a_time_dilated_hull_as_its_own_hull_on_a_slower_clock(spec):
    name, entry = spec if isinstance(spec, tuple) else (spec, None)
    preset = load_preset(name, entry)
    if entry:  # a tuned preset is stated for the plant it was tuned on; here for lanxin's model, as the others
        preset = dataclasses.replace(preset, design=load_vehicle("lanxin"))
    fast = hulls.similar_change(1.0)
    a = run_inprocess(fast, preset, nominal=fast.controller_vehicle()).summary
    for k, m in ((K_SLOW, 1.0), (1.0, M_STRONG)):
        other = hulls.similar_change(k, m)
        b = run_inprocess(other, preset, nominal=other.controller_vehicle()).summary
        # the same manoeuvre: overshoot within 0.5 deg of a 10 deg change, rudder travel (in units of the
        # rudder's limit) within 10 %, ITAE within 10 % of k^2 times the design hull's (what "the same preset
        # is right for a boat 20 times slower" means)
        assert b["overshoot_deg"] == pytest.approx(a["overshoot_deg"], abs=0.5), (k, m)
        assert b["rudder_tv_deg"] * m == pytest.approx(a["rudder_tv_deg"], rel=0.10), (k, m)
        assert b["itae_deg_s2"] / k ** 2 == pytest.approx(a["itae_deg_s2"], rel=0.10), (k, m)
