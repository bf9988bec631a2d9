# usv-autopilot: the SITL default (the simulator sends to 127.0.0.1:14551). Every key is optional; the
# parameter tables (link, actuator, servo, autopilot) are documented in docs/parameters.md.
description: SITL on this machine, rudder by MAV_CMD_DO_SET_SERVO on servo 1, 1100..1900 us = -35..+35 deg.
vehicle: udpin:127.0.0.1:14551   # pymavlink URL of the flight controller (see docs/on-a-boat.md)
controller: vbac                 # preset name in configs/controllers, or a YAML path
gains_scenario: null             # use the preset's per_scenario gains of this scenario (null: base values)
vehicle_model: lanxin            # the Norrbin model the controller is told (configs/vehicles), or a mapping
params_file: null                # where live parameter changes persist (null: nowhere)
link:
  sysid: 1                       # a companion computer shares the vehicle's system id ...
  compid: 191                    # ... as MAV_COMP_ID_ONBOARD_COMPUTER
  target_sysid: 1
  target_compid: 1
actuator:
  path: do_set_servo             # or rc_override
  release_on_exit: true
servo:
  channel: 1
  pwm_min_us: 1100
  pwm_trim_us: 1500
  pwm_max_us: 1900
  angle_max_deg: 35.0
  reversed: false
autopilot:
  start_mode: AUTO
  start_armed: true
  target_course_deg: 10.0
