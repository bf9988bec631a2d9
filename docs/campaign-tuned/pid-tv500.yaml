# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'pid-tv500: pid tuned by usv-sitl tune on campaign train (optuna TPE
  + Nelder-Mead on the mean ITAE relative to cascade).'
kind: pid
params:
  kp: 0.7939
  ki: 0.02202
  kd: 7.28
  dt_internal_s: 0.001
  max_gap_s: 1.0
per_scenario:
  train:
    kp: 1.8322682450979568
    ki: 0.20076814197997694
    kd: 0.2575860967870289
tuning:
  train:
    campaign: train
    conditions: 40
    reference: cascade
    budget: 320
    evaluations: 320
    seed: 2
    optimiser: optuna TPE + Nelder-Mead
    objective: 0.469075
    max_rudder_tv_deg_per_100s: 500.0
    no_limit_cycle: true
    check:
      objective: 0.469075
      itae_ratio_to_reference_mean: 0.469075
      limit_cycle_share: 0.0
      over_budget_share: 0.0
      constraints_met: true
    starts:
    - seed: 0
      evaluations: 80
      objective: 0.498787
    - seed: 1
      evaluations: 80
      objective: 0.528751
    - seed: 2
      evaluations: 80
      objective: 0.498442
    refine:
      from_seed: 2
      evaluations: 80
      step: 0.1
      objective: 0.469075
      improved: true
    validate:
      first_condition: 40
      conditions: 4960
      checked: 1
      kept_rank: 0
      limit_cycles: 0
      objective: 0.469075
