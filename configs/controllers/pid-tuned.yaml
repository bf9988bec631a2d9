# Written by usv-sitl tune (per_scenario and tuning); edit description and params by hand.
description: PID with the same structure as pid-paper (derivative on measured yaw
  rate, anti-windup, 35 deg limit) and gains found per scenario by `usv-sitl tune`
  (seeded multi-start Nelder-Mead on ITAE, same rudder limit, same budget as every
  other tuned controller). Base values are pid-paper's; per_scenario holds the tuned
  gains.
kind: pid
scaling:  # tuned in scenarios whose plant is lanxin with Delta 0.3, the controller told lanxin (docs/hulls.md)
  hull: lanxin
  plant_delta: 0.3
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
  realistic+itae:
    kp: 42.4574
    ki: 0.0001286
    kd: 46.0901
  strong-realistic+itae:
    kp: 38.6264
    ki: 0.000215688
    kd: 50.0
  realistic:
    kp: 4.60583
    ki: 0.133689
    kd: 0.970077
  strong-realistic:
    kp: 1.78239
    ki: 0.996627
    kd: 1.74824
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
  realistic+itae:
    budget: 400
    evaluations: 344
    starts: 4
    seed: 0
    itae_deg_s2: 273.546
    scenario: realistic
  strong-realistic+itae:
    budget: 400
    evaluations: 350
    starts: 4
    seed: 0
    itae_deg_s2: 685.91
    scenario: strong-realistic
  realistic:
    budget: 400
    evaluations: 372
    starts: 4
    seed: 0
    itae_deg_s2: 1679.89
    max_rudder_tv_deg: 500.0
    no_limit_cycle: true
    check:
      itae_deg_s2: 1679.89
      rudder_tv_deg: 499.952
      limit_cycle: false
      constraints_met: true
  strong-realistic:
    budget: 400
    evaluations: 374
    starts: 4
    seed: 0
    itae_deg_s2: 5382.47
    max_rudder_tv_deg: 500.0
    no_limit_cycle: true
    check:
      itae_deg_s2: 5382.47
      rudder_tv_deg: 499.991
      limit_cycle: false
      constraints_met: true
