description: >-
  The corners of `train`'s ranges where a controller told the base boat's servo is most likely to limit-cycle:
  the slowest steering gears (10-12 deg/s against the 20 deg/s it is told, lag 0.25-0.3 s), large course
  changes, the largest sensor delay or none, the lowest and highest control rates, a moderate sea. Derived from
  `train`'s ranges, never from `heldout`; a train-side set (tuning and defaults may read it).
role: train
seed: 11
conditions: 160
base: realistic
nominal: base
controllers: [vbac, pid-tuned, cascade-tuned, adrc-tuned]
reference: cascade-defaults
vary:
  run.seed: {int: [0, 1073741823]}
  course_change_deg: {choice: [45.0, 90.0, -90.0]}
  vehicle.K_per_s: {scale: [0.5, 1.5]}
  vehicle.T_s: {scale: [0.5, 1.5]}
  vehicle.alpha_s2_rad2: {scale: [0.5, 1.5]}
  plant.delta: {uniform: [0.0, 0.6]}
  plant.rudder_rate_max_deg_s: {choice: [10.0, 12.0]}
  plant.rudder_lag_s: {choice: [0.25, 0.3]}
  plant.sensor_delay_s: {choice: [0.0, 0.05]}
  plant.heading_noise_deg: {uniform: [0.0, 0.2]}
  plant.yaw_rate_noise_deg_s: {uniform: [0.0, 0.6]}
  run.control_rate_hz: {choice: [10.0, 50.0]}
  sea_scale: {uniform: [0.0, 1.0]}
  disturbance.gm_tau_s: {uniform: [5.0, 40.0]}
  disturbance.wave_omega_rad_s: {uniform: [0.6, 1.8]}
