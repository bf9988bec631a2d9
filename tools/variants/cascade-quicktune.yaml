description: >-
  Tried and not kept (docs/hulls.md, the judgement): ArduPilot's defaults (the reference cascade-defaults, the
  `cascade` preset then) with the rate gains ArduPilot's Rover quick tune would set on lanxin's model: FF = 0.9 x steering per turn rate in a steady
  turn (0.9 x 1 / (K u_M) = 0.9 x 4.1), P = I = 0.5 x FF; everything else ArduPilot's default.
kind: cascade
params:
  ang_p: 2.0
  rat_max_deg_s: 120.0
  acc_max_deg_s2: 120.0
  rat_ff: 3.7
  rat_p: 1.85
  rat_i: 1.85
  rat_imax: 1.0
  rat_d: 0.0
  rat_fltt_hz: 0.0
  rat_flte_hz: 10.0
  rat_fltd_hz: 10.0
  dt_internal_s: 0.001
