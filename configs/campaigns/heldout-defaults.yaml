description: >-
  The bundled heldout conditions (same condition stream, ranges and seeds as heldout.yaml) with the untuned
  `vbac` default beside the presets tuned on `realistic` alone: how the default does on conditions that
  nothing was tuned on. Reporting only: usv-sitl tune --campaign refuses it, as it refuses heldout.
role: heldout
seed: 20
conditions: 1000
base: realistic
nominal: base
controllers: [vbac, vbac-tuned, cascade-tuned, adrc-tuned, pid-tuned]
reference: cascade-defaults
vary:
  run.seed: {int: [1073741824, 2147483647]}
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
