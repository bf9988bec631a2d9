"""Gains relative to the hull: one dimensional rule turns every controller's parameters, stated for one hull
(or relative to the model), into the absolute values right for the boat's model, at load time.

The Norrbin model (eq. 1 of the paper) has two scales a controller's numbers depend on:

* a time scale tau: the hull's time constant T, or, for a hull whose rudder turns it faster than that, the
  time full rudder needs to turn it by PSI_REF from rest, sqrt(2 PSI_REF / a_u) with a_u = K u_M / T the yaw
  acceleration its rudder can produce (:func:`hull_scales`);
* a rudder scale u_ref = T / (K tau^2): the rudder angle that gives a yaw acceleration of 1 rad per tau^2
  (eq. 1 with x2 = 0: x2' = (K / T) u).

Course angles are not scaled (a 10 deg course change is 10 deg on every boat). A parameter whose unit is
rudder^p time^s (per u_M^n where it is a share of the rudder limit, as ArduPilot's normalised steering is)
is multiplied by (u_ref'/u_ref)^p (tau'/tau)^s (u_M/u_M')^n from the hull it was stated for to the boat's
model: a bandwidth (1/s) by tau/tau', a PID's kp (rudder per course) by u_ref'/u_ref, its kd by
(u_ref' tau')/(u_ref tau), a rate limit (course per time) by tau/tau'. Dimensionless numbers (damping
ratios, b0 as a multiple of K/T, the model-based parts of vbac, leakages, course thresholds) are left as
they are. With this rule the PID's closed-loop poles in units of 1/tau are the same on every hull, up to
the hull's own damping 1/T where tau < T. The same rule holds for every controller, peers included
(:data:`DIMENSIONS` lists each parameter's exponents); the numerical steps (dt_internal_s, max_gap_s) scale
with tau too, held in their declared range.

One exception: a steering gear slower against the hull than the presets were designed with. The bundled
presets were designed and tuned with a gear lag of about 0.22 tau; scaled to a hull whose told gear lags more,
they ask for a bandwidth the gear cannot follow, and the tuned ones limit-cycle (docs/hulls.md). There the time
scale is the gear's (:func:`loop_scales`).

A preset states where its numbers are right: ``scaling: {hull: NAME}`` (the bundled presets: lanxin, the
default), ``scaling: relative`` (the numbers are the relative values themselves: tau = 1 s, u_ref = 1 rad,
u_M = 1 rad) or ``scaling: absolute`` (used as written, on any boat). Live changes of VEH_K / VEH_T over
MAVLink do not rescale the gains: scaling happens when the autopilot is built.

A preset *tuned* in a scenario whose plant is not the model the controller was told states both:
``scaling: {hull: NAME, plant_delta: D}`` (:class:`TunedOn`): told NAME, the numbers were found on NAME's
hull with the modelling error Delta = D of the scenario folded in (eq. 1: K / (1 + D), T / (1 + D)). Told
NAME's K, T and rudder limit, they are used as written (the tuning's own situation); told another model,
that model is taken for the boat (an identified one is) and the numbers are scaled from the plant they were
tuned on, not from the model that plant was mistaken for. The bundled ``*-tuned`` presets were tuned in
scenarios with Delta = 0.3 told lanxin's nominal model: scaled from the nominal one, their bandwidths came
out 1.3x the tuned ones relative to the plant on an identified lanxin, and the tuned ADRC and cascade
limit-cycled on their own hull (docs/hulls.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..common.errors import ConfigError
from ..common.params import ParamSet
from ..common.units import deg_to_rad

PSI_REF_RAD = deg_to_rad(10.0)  # the paper's course step (Section 5)

# (rudder exponent p, time exponent s, per-u_M exponent n) of each scaled parameter, by controller kind.
RATE, RATE2, TIME = (0, -1, 0), (0, -2, 0), (0, 1, 0)  # (a walk's time exponent is a half-integer)
THETA, ADAPT, LEAK = (0, 2, 0), (0, -5, 0), (0, 4, 0)  # vbac's Theta_2 and the laws driven by it (below)
NUMERIC = ("dt_internal_s", "max_gap_s")  # scaled with tau but held in the declared range
DIMENSIONS: dict[str, dict[str, tuple[float, float, float]]] = {
    "pid": {"kp": (1, 0, 0), "ki": (1, -1, 0), "kd": (1, 1, 0), "dt_internal_s": TIME, "max_gap_s": TIME},
    "cascade": {"ang_p": RATE, "rat_max_deg_s": RATE, "acc_max_deg_s2": RATE2, "rat_ff": (1, 1, 1),
                "rat_p": (1, 1, 1), "rat_i": (1, 0, 1), "rat_d": (1, 2, 1), "rat_fltt_hz": RATE,
                "rat_flte_hz": RATE, "rat_fltd_hz": RATE, "dt_internal_s": TIME, "max_gap_s": TIME},
    "adrc": {"wo_rad_s": RATE, "wc_rad_s": RATE, "dt_internal_s": TIME, "max_gap_s": TIME},
    # vbac builds its feed-forward and feedback gains from the model (eqs. 16-18) and the bandwidth: only the
    # bandwidths, the reference filter, the observer (19), the adaptation rates (22), (24), (28), the
    # shunting filter (10), the auxiliary system (26)-(28) and the RBF centres' yaw-rate span scale, and the
    # constants the paper leaves without units: Theta_2 = e1^T P g2 is a time squared, so the laws it drives
    # adapt as tau^-5, leak as tau^4 and are smoothed over tau^2 (docs/paper-fidelity.md section 17).
    "vbac": {"wn_max_rad_s": RATE, "wn_min_rad_s": RATE, "wn_slope_per_s": RATE, "lyap_q2_s2": (0, 2, 0),
             "ref_wf_rad_s": RATE, "k1": RATE, "k2": RATE2,
             "nn_gamma": ADAPT, "nn_kappa": LEAK, "nn_x2_weight_s3": (0, 3, 0), "nn_span_deg_s": RATE,
             "nn_width_deg_s": RATE, "rb_gamma": ADAPT, "rb_iota": LEAK, "rb_width": THETA,
             "shunt_a": RATE, "shunt_b0": RATE, "aux_c": RATE, "aux_k_ue": RATE, "nu_lambda": (0, 2, 0),
             "signal_unit_deg": (1, 1, 0),
             # the Kalman filter's random walks: a yaw rate's and a yaw acceleration's change per sqrt(s)
             "kf_rate_walk_deg_s": (0, -1.5, 0), "kf_d_walk_deg_s2": (0, -2.5, 0),
             "kf_adapt_tau_s": TIME, "duty_target_deg_s": RATE, "duty_tau_s": TIME, "servo_lag_adapt_s": TIME,
             "dt_internal_s": TIME, "max_gap_s": TIME},
}
RELATIVE = "relative"
ABSOLUTE = "absolute"


@dataclass(frozen=True)
class TunedOn:
    """Where a tuned preset's numbers are right: ``plant`` (the scenario's true hull), told ``told``."""

    told: ParamSet
    plant: ParamSet


def plant_of(told: ParamSet, delta: float, source: str = "") -> ParamSet:
    """The hull of eq. (1) with the modelling error Delta folded in: K / (1 + Delta), T / (1 + Delta)."""
    g = 1.0 + delta
    return told.replace(f"{source or 'hull'} (Delta {delta:g} folded in)", K_per_s=told.K_per_s / g,
                        T_s=told.T_s / g)


def hull_scales(vehicle: ParamSet) -> tuple[float, float, float]:
    """(tau [s], u_ref [rad], u_M [rad]) of a vehicle model (eq. 1): see the module docstring."""
    K, T, u_max = vehicle.K_per_s, vehicle.T_s, vehicle.rudder_max_rad
    a_u = K * u_max / T                      # yaw acceleration full rudder gives from rest (eq. 1, x2 = 0)
    tau = min(T, math.sqrt(2.0 * PSI_REF_RAD / a_u))
    return tau, rudder_scale(vehicle, tau), u_max


def rudder_scale(vehicle: ParamSet, tau_s: float) -> float:
    """u_ref = T / (K tau^2) [rad]: the rudder that gives a yaw acceleration of 1 rad per tau^2 (eq. 1, x2 = 0)."""
    return vehicle.T_s / (vehicle.K_per_s * tau_s * tau_s)


# The steering gear's lag as a share of the hull's time scale that the bundled presets were designed and tuned
# with: the `realistic` scenario's 0.1 s on the tuning plant's tau, 0.4615 s (lanxin with Delta 0.3 folded in),
# rounded. Derived, not fitted: docs/hulls.md shows the tuned presets' cycles start beyond it.
GEAR_LAG_SHARE_MAX = 0.22


def loop_scales(vehicle: ParamSet) -> tuple[float, float, float]:
    """The scales a preset is scaled to (:func:`scale_params`): :func:`hull_scales`, unless the told steering
    gear is slower, against the hull, than the presets were designed with (lag > GEAR_LAG_SHARE_MAX tau). Then
    the time scale is the gear's, lag / GEAR_LAG_SHARE_MAX, and the rudder scale T / (K tau^2) is taken at it:
    the preset flies the hull as it would a hull that slow, at the bandwidth the gear can follow. The turn
    reference and the damper keep the hull's own tau."""
    paced = gear_paced(vehicle)
    if paced is None:
        return hull_scales(vehicle)
    return paced[1], rudder_scale(vehicle, paced[1]), vehicle.rudder_max_rad


def gear_paced(vehicle: ParamSet) -> tuple[float, float] | None:
    """(the hull's tau [s], the gear's time scale lag / GEAR_LAG_SHARE_MAX [s]) when the told steering gear sets
    the time scale presets are scaled to (:func:`loop_scales`); None when the hull's does."""
    tau = hull_scales(vehicle)[0]
    slow = vehicle.rudder_lag_s / GEAR_LAG_SHARE_MAX
    return (tau, slow) if slow > tau else None


def scale_params(ps: ParamSet, kind: str, design, vehicle: ParamSet, source: str = "") -> ParamSet:
    """``ps`` (stated for ``design``: a vehicle ParamSet, RELATIVE or ABSOLUTE) turned into the values right
    for ``vehicle`` (at its :func:`loop_scales`). One line (ConfigError) when a scaled value leaves its declared
    range."""
    if design == ABSOLUTE or kind not in DIMENSIONS:
        return ps
    if design == RELATIVE:
        d_tau, d_u, d_um = 1.0, 1.0, 1.0
    elif isinstance(design, TunedOn):
        if hull_scales(design.told) == hull_scales(vehicle):
            return ps  # told the model it was told when it was tuned (its servo aside): exactly as written
        d_tau, d_u, d_um = hull_scales(design.plant)
    else:
        if design.edge == vehicle.edge:
            return ps  # the hull it was stated for: exactly as written
        d_tau, d_u, d_um = hull_scales(design)
    tau, u_ref, u_m = loop_scales(vehicle)
    new = {}
    for key, (p, s, n) in DIMENSIONS[kind].items():
        prm = ps.table.by_key[key]
        f = (u_ref / d_u) ** p * (tau / d_tau) ** s * (d_um / u_m) ** n
        v = ps.edge[key] * f
        if key in NUMERIC:
            v = min(max(v, prm.lo), prm.hi)
        elif (prm.lo is not None and v < prm.lo) or (prm.hi is not None and v > prm.hi):
            raise ConfigError(f"{source or kind}: {key} = {ps.edge[key]:g} scaled to this hull (x {f:.4g}) is "
                              f"{v:.6g}, outside {prm.allowed()}: state it for a hull nearer this one")
        new[key] = v
    return ps.replace(f"{source or kind} (scaled to the hull)", **new)
