description: >-
  The realistic boat of `realistic` in rough weather, the counterpart of `strong`: every disturbance part
  three times larger (steady wind moment 3.0 deg/s^2, Gauss-Markov sigma 3.0 deg/s^2 with 20 s correlation
  time, wave-frequency part 4.5 deg/s^2 at 1.2 rad/s, random phase), so its RMS (about 5.3 deg/s^2) matches
  the RMS of `strong`'s 7.5 sin(0.6 t). Same servo (20 deg/s, 0.1 s lag), sensors (0.1 deg, 0.3 deg/s RMS),
  50 Hz ATTITUDE with 20 ms delay, Delta = 0.3, 10 deg step over 100 s. Seeded.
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
  mean_deg_s2: 3.0
  gm_sigma_deg_s2: 3.0
  gm_tau_s: 20.0
  wave_amplitude_deg_s2: 4.5
  wave_omega_rad_s: 1.2
