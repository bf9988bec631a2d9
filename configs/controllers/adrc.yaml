description: >-
  Linear ADRC (usv_mav/control/adrc.py): third-order ESO on the course with observer bandwidth w_o = 8 rad/s,
  PD on the estimates with controller bandwidth w_c = 1 rad/s, b0 = K/T of the nominal model. Hand-picked
  textbook values (w_o about 5-10 x w_c); adrc-tuned holds the tuned ones.
kind: adrc
params:
  wo_rad_s: 8.0
  wc_rad_s: 1.0
  b0_scale: 1.0
  dt_internal_s: 0.001
