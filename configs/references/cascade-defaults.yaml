description: >-
  A bundled reference, not a preset: ArduPilot Rover's steering cascade (usv_mav/control/cascade.py) out of the
  box, with ArduPilot's default steering parameters: ATC_STR_ANG_P 2, ATC_STR_RAT_MAX 120 deg/s,
  ATC_STR_ACC_MAX 120 deg/s^2, ATC_STR_RAT_FF 0.2, _P 0.2, _I 0.2, _IMAX 1, _D 0, error and derivative filters
  10 Hz. Nobody's tuned gains, so it is the yardstick the campaigns divide ITAE by (`reference`) and the start
  cascade-tuned was searched from. It was the `cascade` preset until 2026-12-17: far too soft for lanxin (it
  needs FF about 4.1 for a steady turn), it overshoots every judged course change by 27-48 % (docs/hulls.md), and
  ArduPilot asks for these gains to be tuned. The `cascade` preset now holds the gains commissioned from the model.
kind: cascade
params:
  ang_p: 2.0
  rat_max_deg_s: 120.0
  acc_max_deg_s2: 120.0
  rat_ff: 0.2
  rat_p: 0.2
  rat_i: 0.2
  rat_imax: 1.0
  rat_d: 0.0
  rat_fltt_hz: 0.0
  rat_flte_hz: 10.0
  rat_fltd_hz: 10.0
  dt_internal_s: 0.001
