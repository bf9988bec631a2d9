# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'cascade-tv1000: cascade tuned by usv-sitl tune on campaign train (optuna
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
    ang_p: 3.4859141455594775
    acc_max_deg_s2: 4.618233804336279
    rat_ff: 1.5964482488127039
    rat_p: 3.301433199918987
    rat_i: 0.04318867190013859
    rat_d: 0.09795475086146586
tuning:
  train:
    campaign: train
    conditions: 40
    reference: cascade
    budget: 320
    evaluations: 320
    seed: 2
    optimiser: optuna TPE + Nelder-Mead
    objective: 0.270657
    max_rudder_tv_deg_per_100s: 1000.0
    no_limit_cycle: true
    check:
      objective: 0.270657
      itae_ratio_to_reference_mean: 0.241552
      limit_cycle_share: 0.0
      over_budget_share: 0.025
      constraints_met: false
    starts:
    - seed: 0
      evaluations: 80
      objective: 0.363589
    - seed: 1
      evaluations: 80
      objective: 0.275347
    - seed: 2
      evaluations: 80
      objective: 0.270657
    refine:
      from_seed: 2
      evaluations: 80
      step: 0.1
      objective: 0.229949
      improved: true
      kept: false
    validate:
      first_condition: 40
      conditions: 4960
      checked: 2
      kept_rank: 1
      limit_cycles: 0
      objective: 0.270657
