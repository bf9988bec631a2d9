# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: 'The paper''s controller (usv_mav/control/vbac.py) with its declared
  TUNABLES (wn_max, zeta, observer k1 and k2, robust gain rb_gamma and width rb_width,
  shunting decay shunt_a) found per scenario by `usv-sitl tune` (tools/tune.py --all):
  seeded multi-start Nelder-Mead on ITAE, the same procedure, budget and constraints
  as every other tuned controller. Base values are the `vbac` preset''s at the time
  of tuning; `tuning` records each search.'
kind: vbac
scaling:  # tuned in scenarios whose plant is lanxin with Delta 0.3, the controller told lanxin (docs/hulls.md)
  hull: lanxin
  plant_delta: 0.3
params:
  zeta: 0.707
  wn_max_rad_s: 0.5
  wn_min_rad_s: 0.3255
  e_switch_deg: 10.0
  bandwidth_mode: continuous
  reference_mode: prefilter
  ref_wf_rad_s: 2.0
  k1: 1.0
  k2: 30.0
  delta: 0.3
  nn_gamma: 1.0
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
  dt_internal_s: 0.001
  max_gap_s: 1.0
per_scenario:
  realistic+itae:
    wn_max_rad_s: 0.342967
    zeta: 0.744321
    k1: 29.2867
    k2: 97.4535
    rb_gamma: 1.99661
    rb_width: 0.000311984
    shunt_a: 62.4857
  strong-realistic+itae:
    wn_max_rad_s: 2.03316
    zeta: 0.748896
    k1: 0.294696
    k2: 0.538811
    rb_gamma: 2.04786
    rb_width: 0.064145
    shunt_a: 65.6583
  realistic:
    wn_max_rad_s: 1.86314
    zeta: 0.694607
    k1: 0.326416
    k2: 3.37883
    rb_gamma: 0.490017
    rb_width: 1.0
    shunt_a: 62.9518
  strong-realistic:
    wn_max_rad_s: 0.889421
    zeta: 0.713299
    k1: 0.179327
    k2: 0.555435
    rb_gamma: 4.35471
    rb_width: 0.267555
    shunt_a: 84.0031
  weak:
    wn_max_rad_s: 0.445067
    zeta: 0.745628
    k1: 1.03927
    k2: 93.2195
    rb_gamma: 0.657515
    rb_width: 0.00118346
    shunt_a: 18.1234
  strong:
    wn_max_rad_s: 0.574686
    zeta: 0.748675
    k1: 1.27868
    k2: 41.6359
    rb_gamma: 0.553831
    rb_width: 0.00129642
    shunt_a: 21.1416
tuning:
  realistic+itae:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 332.724
    scenario: realistic
  strong-realistic+itae:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 677.139
    scenario: strong-realistic
  realistic:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 702.349
    max_rudder_tv_deg: 500.0
    no_limit_cycle: true
    check:
      itae_deg_s2: 723.628
      rudder_tv_deg: 493.52
      limit_cycle: false
      constraints_met: true
  strong-realistic:
    budget: 400
    evaluations: 400
    starts: 4
    seed: 0
    itae_deg_s2: 198552.0
    max_rudder_tv_deg: 500.0
    no_limit_cycle: true
    check:
      itae_deg_s2: 845.587
      rudder_tv_deg: 1821.45
      limit_cycle: false
      constraints_met: false
  weak:
    budget: 120
    evaluations: 120
    starts: 4
    seed: 0
    itae_deg_s2: 12.8158
  strong:
    budget: 120
    evaluations: 120
    starts: 4
    seed: 0
    itae_deg_s2: 20.4753
