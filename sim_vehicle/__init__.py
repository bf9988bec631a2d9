"""sim_vehicle: the simulated boat.

``model``        Norrbin course model (eq. 1 of the paper) with its constants, units and references
``disturbance``  external yaw disturbances d(t) (sinusoid, constant, none, wind-and-wave)
``env``          a Gymnasium-like ``reset(seed=...)`` / ``step(rudder)`` environment (RK4, fixed step)
``mavlink_vehicle``  the same boat behind a MAVLink link, like a flight controller (``sim-vehicle``)
"""

from .env import CourseEnv, Observation  # noqa: F401
from .model import VEHICLE_PARAMS, norrbin_rhs  # noqa: F401
