"""Compiled in-process closed loop (optional, needs numba): the daemon's own kernels, in one compiled loop.

The control laws, the plant and the disturbances are written once, as pure module-level kernels
(``kernel_start`` / ``kernel_advance`` / ``kernel_output`` / ``kernel_sane`` in each controller module,
``call_plan`` in usv_mav.control.base, ``plant_substep`` and friends in sim_vehicle, and the autopilot's
``attitude_drop_reason``). The daemon and the plain in-process path run them as ordinary Python. This module
registers the very same function objects with numba (usv_mav.autopilot.jit, ``register_jitable``: the Python functions are left
untouched) and compiles one driver loop per controller kind that calls them, so a run crosses from Python
into compiled code once. No law is written twice.

**The autopilot core.** The plain runner (usv_mav.experiments.sim) feeds every measurement through
``usv_mav.autopilot.core.Autopilot``: input validation, the stale-data failsafe, the controller-fault reset
and fallback. In a simulated run only one of its decisions normally happens: "pass the measurement to the
controller and send its rudder". The compiled loop makes exactly that decision with the same pure functions
(``attitude_drop_reason`` on the twice-wrapped course, as the plain loop passes it; the rudder finite and
``kernel_sane`` true, as ``Autopilot.on_attitude`` checks) and, the moment any other decision would be taken
(a measurement dropped, which may later make the data stale; a controller fault with its reset and fallback),
it stops and reports the step: :func:`run` then returns None and the caller runs the whole run on the plain
path. So the compiled path never implements a decision of its own, and a run that needs one costs the plain
path's time (``usv_mav.experiments.sim.FALLBACKS`` counts them).

**Bit for bit.** No fastmath; numba calls the same libm for exp, tanh, sin. The kernels never raise a float to
an *integer* power (``x ** 3``, ``decay ** n``): numba expands those into multiplications where CPython calls
pow(), so they are written ``x ** 3.0`` / ``decay ** float(n)`` (pow() in both; bit-identical in CPython), and
a square as ``d * d`` (LLVM folds pow(x, 2.0) into x * x, which differs from glibc's pow in about 0.1 % of
arguments by one ulp). The random stream is the same: all normals the plain run would draw one by one are
drawn in bulk after ``env.reset`` (numpy's Generator gives the same numbers either way) and consumed in the
same order. tests/unit/test_fastsim.py checks the agreement for every preset.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from sim_vehicle import disturbance as dist_mod
from sim_vehicle import env as env_mod

from ..autopilot import damper, failsafe, jit
from ..autopilot import turn as turn_mod
from ..common import units
from ..control import (adrc, base, cascade, estimator, observer, pid, rbf, reference, robust, saturation, servo,
                       shunting, tlc, vbac)
from ..guidance import turn as turn_law

KERNEL_MODULES = (units, base, observer, rbf, reference, robust, saturation, servo, shunting, tlc, estimator, vbac, pid,
                  cascade, adrc, env_mod, dist_mod, failsafe, damper, turn_law)
CONTROLLER_KERNELS = {cls: (mod.kernel_start, mod.kernel_advance, mod.kernel_output, mod.kernel_sane)
                      for cls, mod in ((vbac.VbacController, vbac), (pid.PidController, pid),
                                       (cascade.CascadeController, cascade), (adrc.AdrcController, adrc))}
DIST_KINDS = {dist_mod.NoDisturbance: 0, dist_mod.Constant: 1, dist_mod.Sinusoid: 2, dist_mod.WindWave: 3}

_drivers: dict = {}


def available() -> bool:
    """numba importable and not switched off ($USV_NO_JIT=1 forces the plain path)."""
    return jit.available()


def supports(ctrl, disturbance) -> bool:
    """The controller and disturbance kinds have kernels (a new kind runs on the plain path until it has)."""
    return type(ctrl) in CONTROLLER_KERNELS and type(disturbance) in DIST_KINDS


def source_hash() -> str:
    """Hash of every kernel module and of this one: the key of the on-disk cache of compiled code."""
    return jit.source_hash(KERNEL_MODULES + (inspect.getmodule(source_hash),))


def driver(ctrl_cls):
    """The compiled loop for one controller kind (numba's on-disk cache: compiled once per machine; one cache
    directory per kind, usv_mav.autopilot.jit.njit_cached says why)."""
    drv = _drivers.get(ctrl_cls)
    if drv is None:
        drv = jit.njit_cached(_make_drive(*CONTROLLER_KERNELS[ctrl_cls]),
                              KERNEL_MODULES + (inspect.getmodule(source_hash),), ctrl_cls.KIND)
        _drivers[ctrl_cls] = drv
    return drv


def _make_drive(k_start, k_advance, k_output, k_sane):
    call_plan = base.call_plan
    drop_reason = failsafe.attitude_drop_reason
    plant_substep, measure, lumped = env_mod.plant_substep, env_mod.measure, env_mod.lumped_disturbance
    clamp_command = env_mod.clamp_command
    damped_rudder, filtered_rate = damper.damped_rudder, damper.filtered_rate
    turn_step = turn_law.turn_step
    sin_fill, ww_fill, gm_coeffs = dist_mod.sinusoid_fill, dist_mod.wind_wave_fill, dist_mod.gauss_markov_coefficients
    wrap = units.wrap_pi

    def drive(c, dt_int, max_gap, rate_max, n_steps, nsub, h, kt, g, T, alpha, delta, lag_a, rate_step, umax,
              hn, yn, dkind, dconst, b, delay, Z, x1, x2, d, obs_t, obs_x1, obs_x2, target, nsig, k_d, u_told,
              filter_s, turn_rate_max, turn_accel_max, turn_gain, tracks_rate):
        damped = k_d > 0.0   # the yaw damper (usv_mav.autopilot.damper): its rudder is one more signal
        turned = turn_rate_max > 0.0  # the course-change reference (usv_mav.autopilot.turn): one more signal
        i_turn = 8 + nsig
        i_damp = i_turn + (1 if turned else 0)
        out = np.empty((n_steps + 1, i_damp + (1 if damped else 0)))
        steer = target
        turn_course = 0.0
        turn_rate = 0.0
        turn_t = 0.0
        u_d = 0.0
        rate_f = 0.0
        hx1 = np.empty(delay + 1)
        hx2 = np.empty(delay + 1)
        hx1[0] = x1
        hx2[0] = x2
        m = 1                      # states appended to the delay line so far (capped at its length)
        wpos = 1 % (delay + 1)     # where the next state goes: m mod (delay + 1), kept without a division
        zpos = 0
        rud = 0.0
        cmd_held = 0.0
        t_s = 0.0
        have_prev = False
        t_prev = 0.0
        s = k_start(c, obs_x1, obs_x2, target)
        rudder, s, sig = k_output(c, s, obs_x1, obs_x2, target)
        ds = np.zeros(2 * nsub + 1)   # d at the plant's half steps of one control period, refilled in place
        if dkind == 1:
            ds[:] = dconst[0]
        gm_a, gm_s = gm_coeffs(h, dconst[1]) if dkind == 3 else (0.0, 0.0)  # once per run, not per plant step
        for k in range(n_steps + 1):
            if k < n_steps:
                # -- the autopilot core's attitude(): only "pass it to the controller" is compiled ----------
                yaw = wrap(obs_x1)
                if drop_reason(yaw, obs_x2, 0, 0, 0, 0, rate_max) is not None:
                    return out, k      # a dropped measurement: the plain path decides from here
                if damped:  # the damper's low-pass, as Autopilot._damper_rate (the raw rate at the start)
                    rate_f = filtered_rate(rate_f, obs_x2, obs_t - t_prev, filter_s) if have_prev else obs_x2
                if turned:  # as CourseTurn.reference: from the measured course and rate at the first step
                    if not have_prev:
                        turn_course = yaw
                        turn_rate = max(-turn_rate_max, min(turn_rate_max, obs_x2))
                        turn_t = obs_t
                    turn_course, turn_rate = turn_step(turn_course, turn_rate, target, obs_t - turn_t,
                                                       turn_rate_max, turn_accel_max, turn_gain)
                    turn_t = obs_t
                    steer = turn_course
                rate_in = obs_x2 - turn_rate if tracks_rate else obs_x2  # as Controller.update (TRACKS_RATE)
                restart, n, hc = call_plan(have_prev, t_prev, obs_t, max_gap, dt_int)
                if restart:
                    if have_prev:
                        return out, k  # a restart mid-run (bumpless or not) is the plain path's
                    s = k_start(c, yaw, rate_in, steer)
                elif n:
                    s = k_advance(c, s, n, hc, yaw, rate_in, steer)
                t_prev = obs_t
                have_prev = True
                rudder, s, sig = k_output(c, s, yaw, rate_in, steer)
                if damped:  # as Autopilot.on_attitude: the controller's rudder plus -k_d r, held to the limit
                    rudder = damped_rudder(rudder, rate_f, k_d, u_told)
                    u_d = -k_d * rate_f
                if not (math.isfinite(rudder) and k_sane(c, s)):
                    return out, k      # a controller fault: reset and fallback are the plain path's
            # -- the trace row (internal units; the caller converts to the edge) ------------------------------
            row = out[k]
            row[0] = t_s
            row[1] = x1
            row[2] = wrap(x1 - target)
            row[3] = x2
            row[4] = rudder if k < n_steps else cmd_held
            row[5] = rud
            row[6] = d
            row[7] = lumped(d, delta, x2, alpha, T)
            for j in range(nsig):
                row[8 + j] = sig[j]
            if turned:
                row[i_turn] = steer
            if damped:
                row[i_damp] = u_d
            if k == n_steps:
                break
            # -- the boat's step(rudder) ----------------------------------------------------------------------
            cmd = clamp_command(rudder, umax)
            cmd_held = cmd
            t0 = (k * nsub) * h
            if dkind == 2:
                sin_fill(ds, dconst[0], dconst[1], dconst[2], t0, h, nsub)
            elif dkind == 3:
                b = ww_fill(ds, dconst, gm_a, gm_s, b, t0, h, nsub, Z, zpos)
                zpos += nsub
            for i in range(nsub):
                x1, x2, rud = plant_substep(x1, x2, rud, cmd, h, kt, g, T, alpha, lag_a, rate_step,
                                            ds[2 * i], ds[2 * i + 1], ds[2 * i + 2])
                hx1[wpos] = x1
                hx2[wpos] = x2
                wpos += 1
                if wpos > delay:
                    wpos = 0
                if m <= delay:
                    m += 1
            d = ds[2 * nsub]
            t_s = ((k + 1) * nsub) * h
            old = wpos if m > delay else 0   # the oldest state once the line is full (the deque's [0])
            z1 = 0.0
            z2 = 0.0
            if hn > 0:
                z1 = Z[zpos]
                zpos += 1
            if yn > 0:
                z2 = Z[zpos]
                zpos += 1
            obs_x1, obs_x2 = measure(hx1[old], hx2[old], hn, yn, z1, z2)
            obs_t = t_s
        return out, -1

    return drive


def run(env, obs, ap, n_steps: int):
    """Run the closed loop compiled: ``env`` just reset (``obs`` its observation), ``ap`` the autopilot core as
    :func:`usv_mav.experiments.sim.make_autopilot` leaves it (armed in AUTO, its controller just reset).

    Returns (array of rows in internal units, signal names), or None when the autopilot would have taken a
    decision other than passing a measurement to the controller (then run the plain path). Neither ``env``
    nor ``ap`` is advanced.
    """
    ctrl = ap.controller
    v, p, dist = env.vehicle, env.plant, env.disturbance
    dkind = DIST_KINDS[type(dist)]
    b = 0.0
    if dkind == 1:
        dconst = (float(dist.p.value_rad_s2), 0.0, 0.0, 0.0, 0.0, 0.0)
    elif dkind == 2:
        dconst = (float(dist.p.amplitude_rad_s2), float(dist.p.omega_rad_s), float(dist.p.phase_rad), 0.0, 0.0, 0.0)
    elif dkind == 3:
        dconst = tuple(float(x) for x in dist.const())
        b = float(dist._b)
    else:
        dconst = (0.0,) * 6
    nsub = env._substeps
    hn, yn = float(p.heading_noise_rad), float(p.yaw_rate_noise_rad_s)
    per_step = (nsub if dkind == 3 else 0) + (hn > 0) + (yn > 0)
    Z = env._rng.standard_normal(n_steps * per_step) if per_step else np.zeros(1)
    lag_a, rate_step = env_mod.servo_constants(env._h, p.rudder_lag_s, p.rudder_rate_max_rad_s)
    fs = ap.params.paramset("failsafe")
    k_d = ap.damper_gain_s()
    turn = ap.params.paramset("turn")
    rate_max, accel_max, gain = (turn_mod.turn_limits(turn, ap.model()) if turn.rate_share > 0.0
                                 else (0.0, 0.0, 0.0))
    out, stop = driver(type(ctrl))(
        ctrl._c, float(ctrl.p.dt_internal_s), float(ctrl.p.max_gap_s), float(fs.rate_max_rad_s), n_steps, nsub,
        float(env._h), float(v.K_per_s / v.T_s), float(1.0 + p.delta), float(v.T_s), float(v.alpha_s2_rad2),
        float(p.delta), float(lag_a), float(rate_step), float(v.rudder_max_rad), hn, yn, dkind, dconst, b,
        env._delay_steps, Z, float(env.x1_rad), float(env.x2_rad_s), float(env._d), float(obs.t_s),
        float(obs.course_rad), float(obs.yaw_rate_rad_s), float(ap.target_course_rad), len(ctrl.SIGNALS),
        float(k_d), float(ap.params.paramset("vehicle").rudder_max_rad),
        float(ap.damper_filter_s()),
        float(rate_max), float(accel_max), float(gain), bool(type(ctrl).TRACKS_RATE))
    if stop >= 0:
        return None
    return out, ctrl.SIGNALS + (("turn_ref_rad",) if rate_max > 0.0 else ()) + (("damper_rad",) if k_d > 0.0 else ())
