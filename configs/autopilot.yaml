# usv-autopilot: the SITL default (the simulator sends to 127.0.0.1:14551). Every key is optional; the
# parameter tables (link, actuator, servo, autopilot) are documented in docs/parameters.md.
description: SITL on this machine, rudder by MAV_CMD_DO_SET_SERVO on servo 1, 1100..1900 us = -35..+35 deg.
vehicle: udpin:127.0.0.1:14551   # pymavlink URL of the flight controller (see docs/on-a-boat.md)
controller: vbac                 # preset name in configs/controllers, or a YAML path
gains_scenario: null             # use the preset's per_scenario gains of this scenario (null: base values)
vehicle_model: lanxin            # the Norrbin model the controller is told (configs/vehicles), or a mapping
params_file: null                # where live parameter changes persist (null: nowhere)
gcs_url: udpout:127.0.0.1:14550  # ground-station link: MAVProxy/QGroundControl listen here (null: none);
                                 # udpin:0.0.0.0:14550 listens instead (docs/ground-station.md)
gcs_key_file: null               # MAVLink 2 signing: 32 raw bytes or a passphrase (null: unsigned)
gcs_sign_state_file: null        # signing timestamp (null: signing-state.json beside params_file)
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
gcs:
  param_rate_hz: 200.0           # PARAM_VALUEs per second while a parameter list streams
  attitude_hz: 10.0              # telemetry rates (MAV_CMD_SET_MESSAGE_INTERVAL changes them at run time)
  position_hz: 4.0
  servo_hz: 4.0
  sys_status_hz: 1.0
  signals_hz: 2.0                # NAMED_VALUE_FLOAT of the controller's internal signals
