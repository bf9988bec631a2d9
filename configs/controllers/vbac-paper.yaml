description: >-
  The paper's design as printed (Section 3, Section 5 values), with only the repairs needed to make it work:
  stable observer sign (19), leakage signs (22) and (24), causal w_bar (28) using beta' instead of e2',
  eps starting at N(eps0) = -1 and frozen while |beta| >= u_M. Signals are read in radians in the
  unit-dependent eqs. (10) and (28). On a boat with a steering gear (which the paper's model has not), three
  more: the observer and adaptive laws see the rudder the servo model says the boat has (servo_aware), the
  robust term's boundary layer follows the servo's bandwidth (rb_layer_ratio 0.3), and K(t) is linearized about
  x2d on a hull whose cubic damping dominates (linearize_about auto). Each is the identity with an ideal servo
  on lanxin, so the paper's scenarios are unchanged bit for bit. See docs/paper-fidelity.md (sections 3, 19).
kind: vbac
params:
  zeta: 0.707
  wn_max_rad_s: 0.5
  e_switch_deg: 10.0
  bandwidth_mode: printed
  reference_mode: printed
  ref_wf_rad_s: 4.0
  k1: 1.0
  k2: 30.0
  delta: 0.3
  nn_gamma: 0.0001
  nn_kappa: 0.01
  rb_gamma: 0.2
  rb_iota: 0.001
  rb_width: 0.05
  shunt_a: 1.0
  shunt_b0: 1.0
  signal_unit_deg: 57.29578
  aux_c: 100.0
  aux_k_ue: 100.0
  nu_lambda: 0.4
  nu_eps0: 1.8744
  nu_freeze: true
  servo_aware: true
  rb_layer_ratio: 0.3
  linearize_about: auto
  dt_internal_s: 0.001
