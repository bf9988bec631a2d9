description: >-
  Missions in many currents (docs/missions.md): every condition sails one of the bundled held-out plans
  (zigzag6: six 45 m legs at 4 m/s; survey6: a 1.5 km lawnmower at 2 m/s) from `mission-calm` (the
  realistic boat's servo and delay, no noise, no yaw disturbance) in a steady current of 0 to 0.8 m/s toward
  any direction, with each of the four tuned presets (their `realistic` gains) and each guidance law. Held
  out: the guidance gains were chosen on mission-train with the train-triangle and train-zigzag plans, and
  nothing tunes on this spec (usv-sitl tune --campaign refuses it).
role: heldout
seed: 14
conditions: 100
base: mission-calm
nominal: base
missions: [zigzag6.waypoints, survey6.plan]
controllers: [pid-tuned, cascade-tuned, adrc-tuned, vbac-tuned]
guidance: [los, ilos, alos]
reference: cascade-defaults
vary:
  run.seed: {int: [1073741824, 2147483647]}
  motion.current_speed_m_s: {uniform: [0.0, 0.8]}
  motion.current_dir_deg: {uniform: [0.0, 360.0]}
