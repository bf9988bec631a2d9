description: >-
  The product's default: the paper's structure with the changes the ablation (tools/ablation.py) justifies, each
  measured in docs/paper-fidelity.md: a consistent, slower reference pre-filter (a feasible nominal rudder), the
  continuous variable bandwidth of Remark 1, a narrower robust-term smoothing width, a shunting filter twenty
  times faster, and an RBF network that adapts fast enough to do something. For a real servo (the vehicle
  model's rudder rate limit and lag): the observer and the adaptive laws see the rudder the servo model says the
  boat has and stop adapting while the servo is rate-limited, the robust term's boundary layer follows the
  servo's bandwidth, and every restart is bumpless. With an ideal servo (the paper's scenarios) these changes do
  nothing. Chosen on the campaign's train set (docs/paper-fidelity.md section 8): the disturbance observer has a
  bandwidth of 8 rad/s and a damping of 0.7 (k1 = 2 zeta w = 11.2, k2 = w^2 = 64) instead of the paper's k1 = 1,
  k2 = 30 (damping 0.09), with which vbac limit-cycled in 39 % of the conditions (the true hull's K above the
  nominal one); and the RBF network's adaptation is off (nn_gamma = 0: the network stays in the law with W = 0;
  VB_NN_GAMMA turns it on), because on a noisy boat it learns the noise: on train it cost 1.7x in ITAE. K(t) is
  linearized about the nominal trajectory x2d (eq. 5) on a hull whose cubic yaw damping at the full-rudder turn
  exceeds its linear damping (the Otter, ships), about the measured yaw rate otherwise (lanxin): linearize_about
  auto, chosen on hulls-train (docs/paper-fidelity.md section 10). Noise-aware (docs/paper-fidelity.md sections
  13-14): the time-varying gains, the yaw-rate error and the disturbance compensation u_dob take the yaw rate
  and the disturbance, and the course errors the course, of a Kalman filter on the Norrbin model with the servo
  (estimator kalman_d, kf_course), which matches
  its two measurement noises to its innovations over 10 s (kf_adapt_tau_s), so it is neither slow on exact
  sensors nor noisy on poor ones, its disturbance a random walk of 2.5 deg/s^2/sqrt(s) (twice realistic's sea:
  it also carries the error of the hull model, chosen on train); and a rudder duty governor holds the mean
  rudder speed to 5 deg/s (duty_target_deg_s, ArduPilot Rover's 500 deg per 100 s) by slowing the command
  filter, the filter's disturbance estimate and the robust term when the sea or the noise would make the rudder
  work harder. The filtered course costs the untuned default 1 % of median ITAE on train (2018 against 1997
  deg*s^2) and saves the rudder the heading noise moves, which a rudder budget pays for: the vbac tuned at 500 deg
  per 100 s, with the filtered course, has 13 % less median ITAE on train (2883 against 3303) with 6 % less
  travel (docs/paper-fidelity.md section 13). The servo model's lag adapts
  to the steering gear's while the model is on its rate limit (servo_lag_adapt_s 5 s, at most 10x the told lag;
  docs/paper-fidelity.md section 15): a gear slower than its datasheet made the law limit-cycle (train-corners:
  1.9 % of the conditions; with the adaptation none, for 1 % of median ITAE on train, 2018 -> 2037 deg*s^2). On
  train the default has no limit cycle (the default before these changes: 1 %), 505 deg of
  rudder travel per 100 s (819) and a median ITAE of 2037 deg*s^2 (1735).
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
  servo_aware: true
  rb_layer_ratio: 0.3
  bumpless: true
  estimator: kalman_d
  kf_adapt_tau_s: 10.0
  kf_d_walk_deg_s2: 2.5
  kf_course: true
  duty_target_deg_s: 5.0
  servo_lag_adapt_s: 5.0
  linearize_about: auto
  dt_internal_s: 0.001
