description: >-
  ArduPilot Rover's steering cascade (usv_mav/control/cascade.py) commissioned from lanxin's model (K 0.4 1/s,
  T 0.6 s, alpha 1 s^2/rad^2, u_M 35 deg, steering gear lag 0.1 s) as ArduPilot's documented procedure would
  (control.cascade.commissioned_gains): ATC_STR_RAT_MAX the steady turn rate at full rudder (13.29 deg/s),
  ATC_STR_ACC_MAX the yaw acceleration full rudder gives from rest (K u_M / T, 23.33 deg/s^2), the rate loop's
  FF, P and I as Rover's quick tune sets them (FF = 0.9 / (K u_M), P = I = 0.5 FF), and ATC_STR_ANG_P for a
  heading loop damped at 0.707 over that rate loop and the gear (0.973 1/s). Everything else is ArduPilot's
  default. Stated for lanxin and scaled to any other hull by the rule every preset follows (docs/hulls.md).
  ArduPilot's own defaults, untuned, are the bundled reference cascade-defaults
  (configs/references).
kind: cascade
params:
  ang_p: 0.9734
  rat_max_deg_s: 13.2857
  acc_max_deg_s2: 23.3333
  rat_ff: 3.6833
  rat_p: 1.8417
  rat_i: 1.8417
  rat_imax: 1.0
  rat_d: 0.0
  rat_fltt_hz: 0.0
  rat_flte_hz: 10.0
  rat_fltd_hz: 10.0
  dt_internal_s: 0.001
