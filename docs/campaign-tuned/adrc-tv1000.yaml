# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'adrc-tv1000: adrc tuned by usv-sitl tune on campaign train (optuna TPE
  + Nelder-Mead on the mean ITAE relative to cascade).'
kind: adrc
params:
  wo_rad_s: 8.0
  wc_rad_s: 1.0
  b0_scale: 1.0
  dt_internal_s: 0.001
  max_gap_s: 1.0
per_scenario:
  train:
    wo_rad_s: 1.4786747259884085
    wc_rad_s: 1.330243279017148
    b0_scale: 0.5247219752923492
tuning:
  train:
    campaign: train
    conditions: 40
    reference: cascade
    budget: 320
    evaluations: 320
    seed: 2
    optimiser: optuna TPE + Nelder-Mead
    objective: 0.30127
    max_rudder_tv_deg_per_100s: 1000.0
    no_limit_cycle: true
    check:
      objective: 0.30127
      itae_ratio_to_reference_mean: 0.30127
      limit_cycle_share: 0.0
      over_budget_share: 0.0
      constraints_met: true
    starts:
    - seed: 0
      evaluations: 80
      objective: 0.310259
    - seed: 1
      evaluations: 80
      objective: 0.324645
    - seed: 2
      evaluations: 80
      objective: 0.30127
    refine:
      from_seed: 2
      evaluations: 80
      step: 0.1
      objective: 0.294423
      improved: true
      kept: false
    validate:
      first_condition: 40
      conditions: 4960
      checked: 2
      kept_rank: 1
      limit_cycles: 0
      objective: 0.30127
