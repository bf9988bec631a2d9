"""The interface every controller implements, and the fixed internal step between calls.

A controller is one small callable object with injected time (as simple-pid is): the caller passes the
boat's time with each measurement, and the controller never reads a clock. Between two calls its internal
states are integrated with a fixed internal step of at most ``dt_internal_s`` (measurements held), whatever
the call rate. ``update`` returns a :class:`Command` with the rudder angle and every internal signal.

A course reference that moves (the course-change reference of usv_mav.guidance.turn) comes with its rate,
``target_rate_rad_s`` (0 for a fixed target, as in the paper's runs). A kind whose ``TRACKS_RATE`` is true
reads the yaw rate relative to it, r - r_ref, the derivative of its tracking error; the others read the
measured rate and take what they need of the reference from the course alone.
"""

from __future__ import annotations

import math
from typing import ClassVar

from ..common.params import ParamSet, ParamTable, Registry

# Bounds past which an input is not a measurement of any boat: the controllers' arithmetic (x2^3 of eq. 1)
# would overflow long before them. The autopilot's own vetting (FS_RATE_MAX) rejects far smaller values.
YAW_RATE_ABSURD_RAD_S = 1e3
COURSE_ABSURD_RAD = 1e6


def call_plan(have_prev: bool, t_prev_s: float, t_s: float, max_gap_s: float, dt_internal_s: float
              ) -> tuple[bool, int, float]:
    """What a call at ``t_s`` does: (restart, n, h): restart from this measurement, or ``n`` internal steps of
    ``h`` each (n = 0: same time, nothing to integrate). Pure, so the compiled in-process loop shares it."""
    if not have_prev or t_s < t_prev_s or t_s - t_prev_s > max_gap_s:
        return True, 0, 0.0
    dt = t_s - t_prev_s
    if dt > 0.0:
        n = max(1, math.ceil(dt / dt_internal_s - 1e-9))
        return False, n, dt / n
    return False, 0, 0.0


class Command:
    """The rudder angle to apply now [rad] and the controller's internal signals (internal units)."""

    __slots__ = ("rudder_rad", "signals")

    def __init__(self, rudder_rad: float, signals: dict[str, float]) -> None:
        self.rudder_rad = rudder_rad
        self.signals = signals

    def __repr__(self) -> str:
        return f"Command(rudder_rad={self.rudder_rad:.6g}, signals={len(self.signals)})"


class Tunable:
    """A parameter the tuner may move: its key and search bounds (edge units), log-scaled or not."""

    __slots__ = ("key", "lo", "hi", "log")

    def __init__(self, key: str, lo: float, hi: float, log: bool = True) -> None:
        self.key, self.lo, self.hi, self.log = key, lo, hi, log


class Controller:
    """Base class. Subclasses define TABLE, SIGNALS, TUNABLES, ``_start`` and ``_advance``."""

    TABLE: ClassVar[ParamTable]
    SIGNALS: ClassVar[tuple[str, ...]]
    TUNABLES: ClassVar[tuple[Tunable, ...]] = ()
    KIND: ClassVar[str] = ""
    # True: the kernels read the yaw rate minus the reference's rate (a derivative term on the tracking error).
    TRACKS_RATE: ClassVar[bool] = False

    @classmethod
    def tunables(cls, params: ParamSet) -> tuple[Tunable, ...]:
        """What the tuner may move for these values: ``TUNABLES``, unless a kind says that some of them do not
        reach the rudder with these values (a structural choice) and others take their place."""
        return cls.TUNABLES

    def __init__(self, params: ParamSet, vehicle: ParamSet) -> None:
        if params.table is not self.TABLE:
            raise TypeError(f"{type(self).__name__} needs {self.TABLE.name} parameters, got {params.table.name}")
        self.p = params
        self.vehicle = vehicle
        self.u_max_rad = vehicle.rudder_max_rad
        self.resets = 0
        self.resume_rudder_rad: float | None = None  # where the next start finds the rudder (None: unknown)
        self.advance_kernel = None  # a compiled kernel_advance of this kind (usv_mav.autopilot.jit); None: plain
        self.reset()

    # -- public API -----------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget all internal state; the next ``update`` starts afresh from that measurement."""
        self._t_s: float | None = None
        self._last: Command | None = None

    def resume_from(self, rudder_rad: float | None) -> None:
        """Tell the controller where the rudder is before its next start (after a reset), so that a
        controller that can start bumplessly starts there; None: unknown (start from neutral)."""
        self.resume_rudder_rad = rudder_rad

    def use_advance(self, kernel) -> None:
        """Run ``kernel`` (the kind's ``kernel_advance`` compiled, same arguments and results) instead of the
        plain Python one; None goes back to the plain one."""
        self.advance_kernel = kernel

    def set_params(self, params: ParamSet) -> None:
        """Live retune: new parameter values take effect at the next call; internal states are kept."""
        if params.table is not self.TABLE:
            raise TypeError(f"{type(self).__name__} needs {self.TABLE.name} parameters")
        self.p = params
        self._params_changed()

    def update(self, t_s: float, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float,
               target_rate_rad_s: float = 0.0) -> Command:
        """Advance to time ``t_s`` with this measurement and return the rudder command; the target course turns
        at ``target_rate_rad_s`` (0: a fixed target).

        A call whose time goes backwards, or comes more than ``max_gap_s`` after the previous one, restarts
        the controller from this measurement (a vehicle reboot, or a link that was down).
        """
        if not (math.isfinite(t_s) and math.isfinite(course_rad) and math.isfinite(yaw_rate_rad_s)
                and math.isfinite(target_course_rad) and math.isfinite(target_rate_rad_s)):
            raise ValueError("controller input is not finite")
        if abs(yaw_rate_rad_s) > YAW_RATE_ABSURD_RAD_S or abs(course_rad) > COURSE_ABSURD_RAD:
            raise ValueError(f"controller input yaw rate = {yaw_rate_rad_s!r} rad/s, course = {course_rad!r} rad: "
                             f"expected abs(yaw rate) <= {YAW_RATE_ABSURD_RAD_S:g} rad/s and abs(course) <= "
                             f"{COURSE_ABSURD_RAD:g} rad")
        rate = yaw_rate_rad_s - target_rate_rad_s if self.TRACKS_RATE else yaw_rate_rad_s
        t_prev = self._t_s
        restart, n, h = call_plan(t_prev is not None, 0.0 if t_prev is None else t_prev, t_s, self.p.max_gap_s,
                                  self.p.dt_internal_s)
        if restart:
            if t_prev is not None:
                self.resets += 1
                self.resume_rudder_rad = self._last.rudder_rad if self._last is not None else None
            self._t_s = t_s
            self._start(course_rad, rate, target_course_rad)
            self.resume_rudder_rad = None
        else:
            if n:
                self._advance(n, h, course_rad, rate, target_course_rad)
            self._t_s = t_s
        cmd = self._output(course_rad, rate, target_course_rad)
        self._last = cmd
        return cmd

    __call__ = update

    @property
    def last(self) -> Command | None:
        return self._last

    def state_is_sane(self) -> bool:
        """False when an internal state is non-finite or past its bounds (the service then falls back)."""
        return True

    # -- to implement ---------------------------------------------------------------------------------
    def _start(self, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> None:
        raise NotImplementedError

    def _advance(self, n: int, h_s: float, course_rad: float, yaw_rate_rad_s: float,
                 target_course_rad: float) -> None:
        raise NotImplementedError

    def _output(self, course_rad: float, yaw_rate_rad_s: float, target_course_rad: float) -> Command:
        raise NotImplementedError

    def _params_changed(self) -> None:
        """Hook for derived constants after ``set_params``."""


CONTROLLERS = Registry("controller kind")


def register(kind: str):
    """Class decorator: make a controller class available by ``kind`` in presets."""

    def deco(cls):
        cls.KIND = kind
        CONTROLLERS.register(kind, cls)
        return cls

    return deco
