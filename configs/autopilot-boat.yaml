# usv-autopilot on a companion computer wired to the flight controller's TELEM2 port (ArduPilot Rover,
# SERIAL2_PROTOCOL = 2 (MAVLink 2), SERIAL2_BAUD = 921). Check every value below against the boat before the
# first run: docs/on-a-boat.md lists what to check and how to stop the autopilot safely.
description: Companion computer on /dev/ttyAMA0 at 921600 baud, rudder on SERVO1 by DO_SET_SERVO.
vehicle: /dev/ttyAMA0,921600     # or udpin:0.0.0.0:14551 behind mavlink-router / a UDP telemetry output
# The paper's controller with the real-boat changes (docs/paper-fidelity.md section 7): its observer and
# adaptive laws follow the servo model below, its robust term's boundary layer follows the servo's bandwidth,
# and it does not limit-cycle on the realistic boat (20 deg/s servo, noise, delay). The fallback (pid-tuned)
# takes its `realistic` gains.
controller: vbac
gains_scenario: realistic
vehicle_model:                   # REPRESENTATIVE values: identify your boat's K, T, alpha first
  K_per_s: 0.4
  T_s: 0.6
  alpha_s2_rad2: 1.0
  rudder_max_deg: 35.0
  rudder_rate_max_deg_s: 20.0    # your servo's slew rate (datasheet, or time a full sweep); 0 = ideal
  rudder_lag_s: 0.1              # its first-order lag
params_file: /var/lib/usv-autopilot/params.json
# The control laws as machine code (numba: pip install 'usv-autopilot[fast]'), compiled at the first start and
# cached (~/.cache/usv-autopilot-numba, or $USV_JIT_CACHE): vbac's update in about 40 us instead of about 150 us
# of plain Python on a 2 GHz x86 core (tools/bench.py --section core), more on an ARM companion. auto: plain
# Python, with a line saying so, when numba is not installed.
compiled_kernels: auto
# The daemon under SCHED_FIFO at this priority with its memory locked, as ArduPilot's Linux main loop (12), so
# other processes on the companion computer (a camera pipeline, a logger) never make a rudder command wait for
# a core. Needs root or LimitRTPRIO=12 and LimitMEMLOCK=infinity (configs/usv-autopilot.service); refused, it
# says so in one line and steers at the ordinary priority. null or 0: the ordinary scheduler.
realtime_priority: 12
# The ground station: over the companion's network (Wi-Fi, LTE, a radio bridge). udpout sends to the laptop
# running QGroundControl or MAVProxy (its address here); udpin:0.0.0.0:14550 listens and answers whoever
# connects. Sign the link at sea: the key file holds a passphrase (MAVProxy: signing key PASSPHRASE), mode 600.
gcs_url: udpout:192.168.1.100:14550
gcs_key_file: /etc/usv-autopilot/signing.key
gcs_sign_state_file: /var/lib/usv-autopilot/signing-state.json
link:
  sysid: 1
  compid: 191
  target_sysid: 1
  target_compid: 1
actuator:
  path: do_set_servo
  release_on_exit: true
servo:
  channel: 1                     # the rudder's SERVOn; its SERVOn_FUNCTION must be 0 or 1 for DO_SET_SERVO
  pwm_min_us: 1100               # = SERVOn_MIN
  pwm_trim_us: 1500              # = SERVOn_TRIM (rudder amidships)
  pwm_max_us: 1900               # = SERVOn_MAX
  angle_max_deg: 35.0            # measured rudder angle at pwm_max_us
  reversed: false                # = SERVOn_REVERSED
# Course changes on a turn the hull can make (docs/hulls.md): a new target course is reached on a reference
# that turns at most at half the steady full-rudder turn rate and accelerates and brakes at most at half the
# full-rudder yaw acceleration of vehicle_model, the other half of the rudder left for the sea. 0 = off (a
# new target goes to the controller as a step, as in the paper's runs).
turn:
  rate_share: 0.5
  accel_share: 0.5
# Yaw damper (docs/hulls.md): rudder against the yaw rate so that a hull whose rudder turns it faster than its
# own damping settles it (tau < T) shows the controller the damping of the hull the presets were stated for
# (T = tau, as lanxin). Nothing on a hull with tau = T. 0 = off.
damper:
  share: 1.0
autopilot:
  start_mode: MANUAL             # with a ground station: arm and choose the mode from it
  start_armed: false
  target_course_deg: 10.0
gcs:
  param_rate_hz: 20.0            # a telemetry radio is slow: a paced parameter list does not flood it
  signals_hz: 1.0
