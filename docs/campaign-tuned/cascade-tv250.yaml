# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'cascade-tv250: cascade tuned by usv-sitl tune on campaign train (optuna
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
    ang_p: 2.8853084011630923
    acc_max_deg_s2: 3.957628173525155
    rat_ff: 1.4546111928281171
    rat_p: 0.10828070625121561
    rat_i: 0.08173990947165438
    rat_d: 0.0040843277496431666
tuning:
  train:
    campaign: train
    conditions: 40
    reference: cascade
    budget: 320
    evaluations: 320
    seed: 2
    optimiser: optuna TPE + Nelder-Mead
    objective: 0.709808
    max_rudder_tv_deg_per_100s: 250.0
    no_limit_cycle: true
    check:
      objective: 0.709808
      itae_ratio_to_reference_mean: 0.709808
      limit_cycle_share: 0.0
      over_budget_share: 0.0
      constraints_met: true
    starts:
    - seed: 0
      evaluations: 80
      objective: 0.837453
    - seed: 1
      evaluations: 80
      objective: 0.858501
    - seed: 2
      evaluations: 80
      objective: 0.78714
    refine:
      from_seed: 2
      evaluations: 80
      step: 0.1
      objective: 0.709808
      improved: true
    validate:
      first_condition: 40
      conditions: 4960
      checked: 1
      kept_rank: 0
      limit_cycles: 0
      objective: 0.709808
