# usv-autopilot on SITL with the rudder sent as RC_CHANNELS_OVERRIDE (whole microseconds) instead of
# MAV_CMD_DO_SET_SERVO. On ArduPilot the override is only accepted from the system id in MAV_GCS_SYSID
# (SYSID_MYGCS on older firmware): set that to link.sysid, see docs/on-a-boat.md.
description: SITL, rudder by RC_CHANNELS_OVERRIDE on channel 1.
vehicle: udpin:127.0.0.1:14551
controller: vbac
actuator:
  path: rc_override
