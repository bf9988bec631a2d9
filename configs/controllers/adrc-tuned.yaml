# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'Linear ADRC (usv_mav/control/adrc.py) with w_o, w_c and b0_scale found
  per scenario by `usv-sitl tune` (tools/tune.py --all): seeded multi-start Nelder-Mead
  on ITAE, the same procedure, budget and constraints as every other tuned controller.
  Base values are the `adrc` preset''s; `tuning` records each search.'
kind: adrc
scaling:  # tuned in scenarios whose plant is lanxin with Delta 0.3, the controller told lanxin (docs/hulls.md)
  hull: lanxin
  plant_delta: 0.3
params:
  wo_rad_s: 8.0
  wc_rad_s: 1.0
  b0_scale: 1.0
  dt_internal_s: 0.001
per_scenario:
  realistic+itae:
    wo_rad_s: 8.93921
    wc_rad_s: 0.930433
    b0_scale: 0.360911
  strong-realistic+itae:
    wo_rad_s: 9.05484
    wc_rad_s: 0.873859
    b0_scale: 0.230321
  realistic:
    wo_rad_s: 1.44393
    wc_rad_s: 1.01989
    b0_scale: 0.217301
  strong-realistic:
    wo_rad_s: 1.86753
    wc_rad_s: 0.863203
    b0_scale: 0.418332
  weak:
    wo_rad_s: 47.8595
    wc_rad_s: 10.0
    b0_scale: 0.243995
  strong:
    wo_rad_s: 60.977
    wc_rad_s: 10.0
    b0_scale: 0.230152
tuning:
  realistic+itae:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 521.884
    scenario: realistic
  strong-realistic+itae:
    budget: 400
    evaluations: 387
    starts: 4
    seed: 0
    itae_deg_s2: 1320.32
    scenario: strong-realistic
  realistic:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 861.375
    max_rudder_tv_deg: 500.0
    no_limit_cycle: true
    check:
      itae_deg_s2: 861.377
      rudder_tv_deg: 492.783
      limit_cycle: false
      constraints_met: true
  strong-realistic:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 3783.18
    max_rudder_tv_deg: 500.0
    no_limit_cycle: true
    check:
      itae_deg_s2: 3783.19
      rudder_tv_deg: 499.984
      limit_cycle: false
      constraints_met: true
  weak:
    budget: 120
    evaluations: 120
    starts: 4
    seed: 0
    itae_deg_s2: 5.29483
  strong:
    budget: 120
    evaluations: 120
    starts: 4
    seed: 0
    itae_deg_s2: 7.49552
