description: >-
  Tuning set: variations of `realistic` (the lanxin hull, a real servo, noisy delayed ATTITUDE, wind and
  waves) that the tuner may read. The autopilot keeps the nominal lanxin model while the true hull varies.
  Disjoint from `heldout` by construction: another condition stream (role train) and run seeds drawn from
  [0, 2^30) where heldout's come from [2^30, 2^31).
role: train
seed: 10
conditions: 200
base: realistic
nominal: base
controllers: [pid-tuned, cascade-tuned, adrc-tuned, vbac-tuned]
reference: cascade-defaults
vary:
  run.seed: {int: [0, 1073741823]}
  course_change_deg: {uniform: [5.0, 90.0], signed: true}
  vehicle.K_per_s: {scale: [0.5, 1.5]}
  vehicle.T_s: {scale: [0.5, 1.5]}
  vehicle.alpha_s2_rad2: {scale: [0.5, 1.5]}
  plant.delta: {uniform: [0.0, 0.6]}
  plant.rudder_rate_max_deg_s: {uniform: [10.0, 40.0]}
  plant.rudder_lag_s: {uniform: [0.05, 0.3]}
  plant.sensor_delay_s: {uniform: [0.0, 0.05]}
  plant.heading_noise_deg: {uniform: [0.0, 0.2]}
  plant.yaw_rate_noise_deg_s: {uniform: [0.0, 0.6]}
  run.control_rate_hz: {choice: [10.0, 20.0, 25.0, 50.0]}
  sea_scale: {uniform: [0.0, 3.0]}
  disturbance.gm_tau_s: {uniform: [5.0, 40.0]}
  disturbance.wave_omega_rad_s: {uniform: [0.6, 1.8]}
