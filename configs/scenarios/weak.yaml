description: "Section 5.1: weak disturbance d = 2.5 sin(0.6 t) deg/s^2, 10 deg course step from 0, 100 s, Delta = 0.3."
vehicle: lanxin
run:
  duration_s: 100.0
  initial_course_deg: 0.0
  target_course_deg: 10.0
  control_rate_hz: 50.0
  seed: 0
plant:
  delta: 0.3
  plant_dt_s: 0.001
disturbance:
  kind: sinusoid
  amplitude_deg_s2: 2.5
  omega_rad_s: 0.6
  phase_rad: 0.0
