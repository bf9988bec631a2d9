# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'cascade-tv500: cascade tuned by usv-sitl tune on campaign train (optuna
  TPE + Nelder-Mead on the mean ITAE relative to cascade).'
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
  max_gap_s: 1.0
per_scenario:
  train:
    ang_p: 8.426210551074172
    acc_max_deg_s2: 17.565635248649677
    rat_ff: 0.5732864314937277
    rat_p: 0.6057770591280738
    rat_i: 0.08214281754879907
    rat_d: 0.002598878910606301
tuning:
  train:
    campaign: train
    conditions: 40
    reference: cascade
    budget: 320
    evaluations: 320
    seed: 0
    optimiser: optuna TPE + Nelder-Mead
    objective: 0.377673
    max_rudder_tv_deg_per_100s: 500.0
    no_limit_cycle: true
    check:
      objective: 0.377673
      itae_ratio_to_reference_mean: 0.377673
      limit_cycle_share: 0.0
      over_budget_share: 0.0
      constraints_met: true
    starts:
    - seed: 0
      evaluations: 80
      objective: 0.420125
    - seed: 1
      evaluations: 80
      objective: 0.488986
    - seed: 2
      evaluations: 80
      objective: 0.482554
    refine:
      from_seed: 0
      evaluations: 80
      step: 0.1
      objective: 0.377673
      improved: true
    validate:
      first_condition: 40
      conditions: 4960
      checked: 1
      kept_rank: 0
      limit_cycles: 0
      objective: 0.377673
