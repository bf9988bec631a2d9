# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: PID with the same structure as pid-paper (derivative on measured yaw
  rate, anti-windup, 35 deg limit) and gains found per scenario by `usv-sitl tune`
  (seeded multi-start Nelder-Mead on ITAE, same rudder limit, same budget as every
  other tuned controller). Base values are pid-paper's; per_scenario holds the tuned
  gains.
kind: pid
params:
  kp: 0.7939
  ki: 0.02202
  kd: 7.28
per_scenario:
  weak:
    kp: 50.0
    ki: 0.0001
    kd: 50.0
  strong:
    kp: 50.0
    ki: 0.0001
    kd: 50.0
tuning:
  weak:
    budget: 120
    evaluations: 110
    starts: 4
    seed: 0
    itae_deg_s2: 216.263
  strong:
    budget: 120
    evaluations: 108
    starts: 4
    seed: 0
    itae_deg_s2: 621.571
