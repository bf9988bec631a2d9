# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'adrc-tv250: adrc tuned by usv-sitl tune on campaign train (Optuna TPE
  on the mean ITAE relative to cascade).'
kind: adrc
params:
  wo_rad_s: 8.0
  wc_rad_s: 1.0
  b0_scale: 1.0
  dt_internal_s: 0.001
  max_gap_s: 1.0
per_scenario:
  train:
    wo_rad_s: 1.7033038058570344
    wc_rad_s: 0.9913160029257693
    b0_scale: 2.08550852937256
tuning:
  train:
    campaign: train
    conditions: 40
    reference: cascade
    budget: 240
    evaluations: 240
    seed: 1
    optimiser: optuna TPE
    objective: 1.19647
    max_rudder_tv_deg_per_100s: 250.0
    no_limit_cycle: true
    check:
      objective: 1.19647
      itae_ratio_to_reference_mean: 1.07754
      limit_cycle_share: 0.0
      over_budget_share: 0.025
      constraints_met: false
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
