"""usv-autopilot: a course-keeping autopilot for unmanned surface vehicles that talks MAVLink.

Layout (mechanism apart from policy, as ArduPilot keeps it):
  usv_mav.control   pure control laws: no sockets, no clock, no pymavlink
  usv_mav.params    the one parameter table (units, range, doc) behind YAML, MAVLink and docs
  usv_mav.config    strict YAML loading of vehicles, controller presets and scenarios
  usv_mav.sim       in-process closed loop and metrics
  usv_mav.cli       the ``usv-sitl`` command
"""

__version__ = "0.1.0"
