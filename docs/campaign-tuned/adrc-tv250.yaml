# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'adrc-tv250: adrc tuned by usv-sitl tune on campaign train (optuna TPE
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
    wo_rad_s: 1.3892449885631788
    wc_rad_s: 1.7275149348422154
    b0_scale: 2.8695332814814707
tuning:
  train:
    campaign: train
    conditions: 40
    reference: cascade
    budget: 320
    evaluations: 320
    seed: 1
    optimiser: optuna TPE + Nelder-Mead
    objective: 1.23312
    max_rudder_tv_deg_per_100s: 250.0
    no_limit_cycle: true
    check:
      objective: 1.23312
      itae_ratio_to_reference_mean: 1.23312
      limit_cycle_share: 0.0
      over_budget_share: 0.0
      constraints_met: true
    starts:
    - seed: 0
      evaluations: 80
      objective: 1.197
    - seed: 1
      evaluations: 80
      objective: 1.19647
    - seed: 2
      evaluations: 80
      objective: 1.22283
    refine:
      from_seed: 1
      evaluations: 80
      step: 0.1
      objective: 1.23312
      improved: true
    validate:
      first_condition: 40
      conditions: 4960
      checked: 1
      kept_rank: 0
      limit_cycles: 0
      objective: 1.23312
