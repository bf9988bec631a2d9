"""Pure control laws: no sockets, no clock, no pymavlink.

Each component lives in its own module with one function per equation of the paper:
reference (G1, G2, pre-filter), tlc (16)-(18), observer (19)-(20), rbf (21)-(22), robust (23)-(24),
shunting (10), saturation (11)-(13), (26)-(28). ``vbac`` composes them; ``pid`` is the paper's baseline.
Controllers are found by kind in ``CONTROLLERS`` (presets in configs/controllers name the kind).
"""

from . import adrc, cascade, pid, vbac  # noqa: F401  (registration)
from .base import CONTROLLERS, Command, Controller, Tunable  # noqa: F401
