description: >-
  A realistic boat in moderate weather, the counterpart of `weak`: the same hull (Delta = 0.3) and 10 deg
  course step from 0 over 100 s, with a real rudder servo (20 deg/s rate limit, 0.1 s first-order lag),
  heading noise 0.1 deg RMS and yaw-rate noise 0.3 deg/s RMS (white, per ATTITUDE sample), ATTITUDE at
  50 Hz with a 20 ms transport delay, and a wind-and-wave yaw disturbance: a steady wind moment of
  1.0 deg/s^2, a first-order Gauss-Markov gust/current part (sigma 1.0 deg/s^2, correlation time 20 s) and a
  wave-frequency part 1.5 deg/s^2 at 1.2 rad/s with random phase. Its RMS (about 1.8 deg/s^2) matches the
  RMS of `weak`'s 2.5 sin(0.6 t). Seeded: the same seed gives the same run bit for bit.
vehicle: lanxin
run:
  duration_s: 100.0
  initial_course_deg: 0.0
  target_course_deg: 10.0
  control_rate_hz: 50.0
  seed: 1
plant:
  delta: 0.3
  plant_dt_s: 0.001
  rudder_rate_max_deg_s: 20.0
  rudder_lag_s: 0.1
  heading_noise_deg: 0.1
  yaw_rate_noise_deg_s: 0.3
  sensor_delay_s: 0.02
disturbance:
  kind: wind_wave
  mean_deg_s2: 1.0
  gm_sigma_deg_s2: 1.0
  gm_tau_s: 20.0
  wave_amplitude_deg_s2: 1.5
  wave_omega_rad_s: 1.2
