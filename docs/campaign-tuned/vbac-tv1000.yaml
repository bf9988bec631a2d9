# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'vbac-tv1000: vbac tuned by usv-sitl tune on campaign train (optuna TPE
  + Nelder-Mead on the mean ITAE relative to cascade).'
kind: vbac
params:
  zeta: 0.707
  wn_max_rad_s: 0.5
  wn_min_rad_s: 0.3255
  e_switch_deg: 10.0
  bandwidth_mode: continuous
  reference_mode: prefilter
  ref_wf_rad_s: 2.0
  k1: 11.2
  k2: 64.0
  delta: 0.3
  nn_gamma: 0.0
  nn_kappa: 0.01
  nn_n: 7
  nn_span_deg_s: 20.0
  nn_width_deg_s: 8.0
  rb_gamma: 0.2
  rb_iota: 0.001
  rb_width: 0.005
  shunt_a: 20.0
  shunt_b0: 20.0
  signal_unit_deg: 57.29578
  aux_c: 100.0
  aux_k_ue: 100.0
  nu_lambda: 0.4
  nu_eps0: 1.8744
  nu_freeze: true
  nu_eps_max: 50.0
  lyapunov_mode: frozen
  servo_aware: true
  estimate_gains: false
  estimator: kalman_d
  kf_course: true
  kf_rate_walk_deg_s: 0.5
  kf_d_walk_deg_s2: 2.5
  kf_course_noise_deg: 0.1
  kf_rate_noise_deg_s: 0.3
  dob_wn_rad_s: 0.0
  dob_zeta: 0.7
  rb_layer_ratio: 0.3
  servo_rate_share: 1.0
  rb_layer_rate: false
  linearize_about: auto
  bumpless: true
  kf_adapt_tau_s: 10.0
  duty_target_deg_s: 5.0
  duty_tau_s: 20.0
  duty_min_scale: 0.05
  duty_servo_exp: 0.0
  servo_lag_adapt_s: 5.0
  servo_lag_max_ratio: 10.0
  dt_internal_s: 0.001
  max_gap_s: 1.0
per_scenario:
  train:
    wn_max_rad_s: 0.49999999999999994
    zeta: 0.707
    rb_gamma: 0.19999999999999998
    rb_width: 0.005000000000000002
    shunt_a: 19.999999999999996
    rb_layer_ratio: 0.30000000000000004
    kf_d_walk_deg_s2: 2.5
    kf_rate_walk_deg_s: 0.49999999999999994
    duty_target_deg_s: 4.999999999999998
tuning:
  train:
    campaign: train
    conditions: 40
    reference: cascade
    budget: 320
    evaluations: 320
    seed: 0
    optimiser: optuna TPE + Nelder-Mead
    objective: 0.206954
    max_rudder_tv_deg_per_100s: 1000.0
    no_limit_cycle: true
    check:
      objective: 0.206954
      itae_ratio_to_reference_mean: 0.206954
      limit_cycle_share: 0.0
      over_budget_share: 0.0
      constraints_met: true
    starts:
    - seed: 0
      evaluations: 80
      objective: 0.206954
    - seed: 1
      evaluations: 80
      objective: 0.206954
    - seed: 2
      evaluations: 80
      objective: 0.206954
    refine:
      from_seed: 0
      evaluations: 80
      step: 0.1
      objective: 0.170889
      improved: true
      kept: false
    validate:
      first_condition: 40
      conditions: 4960
      checked: 2
      kept_rank: 1
      limit_cycles: 0
      objective: 0.206954
