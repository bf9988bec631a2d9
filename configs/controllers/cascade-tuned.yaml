# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'The ArduPilot Rover-style cascade (usv_mav/control/cascade.py) with
  its gains (ATC_STR_ANG_P, ACC_MAX, RAT_FF, RAT_P, RAT_I, RAT_D) found per scenario
  by `usv-sitl tune` (tools/tune.py --all): seeded multi-start Nelder-Mead on ITAE,
  the same procedure, budget and constraints as every other tuned controller. Base
  values are ArduPilot''s defaults (the bundled reference cascade-defaults, the `cascade` preset when
  this was tuned); `tuning` records each search.'
kind: cascade
scaling:  # tuned in scenarios whose plant is lanxin with Delta 0.3, the controller told lanxin (docs/hulls.md)
  hull: lanxin
  plant_delta: 0.3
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
per_scenario:
  realistic+itae:
    ang_p: 0.988827
    acc_max_deg_s2: 384.026
    rat_ff: 0.952822
    rat_p: 44.7923
    rat_i: 10.0753
    rat_d: 0.00121228
  strong-realistic+itae:
    ang_p: 0.65556
    acc_max_deg_s2: 230.985
    rat_ff: 2.97556
    rat_p: 49.2167
    rat_i: 50.0
    rat_d: 0.000997671
  realistic:
    ang_p: 0.533936
    acc_max_deg_s2: 1.0
    rat_ff: 0.778988
    rat_p: 2.61075
    rat_i: 39.7201
    rat_d: 0.0124323
  strong-realistic:
    ang_p: 0.434643
    acc_max_deg_s2: 215.048
    rat_ff: 3.82979
    rat_p: 3.07555
    rat_i: 2.24995
    rat_d: 0.00238641
  weak:
    ang_p: 20.0
    acc_max_deg_s2: 946.394
    rat_ff: 1.3245
    rat_p: 47.3424
    rat_i: 50.0
    rat_d: 0.00177944
  strong:
    ang_p: 20.0
    acc_max_deg_s2: 946.394
    rat_ff: 1.3245
    rat_p: 47.3424
    rat_i: 50.0
    rat_d: 0.00177944
tuning:
  realistic+itae:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 274.963
    scenario: realistic
  strong-realistic+itae:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 656.563
    scenario: strong-realistic
  realistic:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 486.616
    max_rudder_tv_deg: 500.0
    no_limit_cycle: true
    check:
      itae_deg_s2: 486.616
      rudder_tv_deg: 499.751
      limit_cycle: false
      constraints_met: true
  strong-realistic:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 4826.34
    max_rudder_tv_deg: 500.0
    no_limit_cycle: true
    check:
      itae_deg_s2: 4826.34
      rudder_tv_deg: 499.492
      limit_cycle: false
      constraints_met: true
  weak:
    budget: 120
    evaluations: 120
    starts: 4
    seed: 0
    itae_deg_s2: 15.2765
  strong:
    budget: 120
    evaluations: 120
    starts: 4
    seed: 0
    itae_deg_s2: 35.7866
