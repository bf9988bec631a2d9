"""How the operating system schedules a process: real-time for the autopilot daemon, batch for the simulator;
and the garbage collector kept out of the daemon's loop.

The daemon answers each ATTITUDE within a millisecond of its own CPU time, but on a machine whose cores other
processes also want (a companion computer running a camera, a logger, a flood of datagrams it refuses) the
ordinary time-sharing scheduler can leave it waiting for a core for a whole time slice, several milliseconds.
ArduPilot's Linux HAL runs its main loop under ``SCHED_FIFO`` (priority 12, ``APM_LINUX_MAIN_PRIORITY`` in
``libraries/AP_HAL_Linux/Scheduler.cpp``) and locks its memory (``mlockall``) for that reason; the daemon does
the same when asked (``realtime_priority`` in its config, ``--realtime-priority``). The daemon only sleeps in
``select`` between datagrams, so a real-time priority cannot starve the machine, and Linux keeps 5 % of every
second for the other processes anyway (``/proc/sys/kernel/sched_rt_runtime_us``). Measured in
docs/reliability.md."""

from __future__ import annotations

import ctypes
import gc
import os
import resource
import sys
import time

from .libc import load_libc

REALTIME_PRIORITY_MIN, REALTIME_PRIORITY_MAX = 1, 99  # SCHED_FIFO's range on Linux (sched_get_priority_max)
MCL_CURRENT, MCL_FUTURE = 1, 2  # <sys/mman.h> on Linux


def realtime_scheduling(priority: int) -> dict:
    """This process under SCHED_FIFO at ``priority`` with its memory locked; 0: nothing is changed. Needs root,
    CAP_SYS_NICE or an rtprio limit (``ulimit -r``, ``LimitRTPRIO=`` of systemd) for the priority, CAP_IPC_LOCK
    or an unlimited memlock limit (``LimitMEMLOCK=infinity``) for the lock. Returns what was granted,
    ``{"policy": "fifo" | "other", "priority": int, "memory_locked": bool, "refused": [reasons]}``: a refusal is
    reported, never fatal, because the boat is better steered at an ordinary priority than not at all."""
    out = {"policy": "other", "priority": 0, "memory_locked": False, "refused": []}
    if not priority:
        return out
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        out["policy"], out["priority"] = "fifo", priority
    except AttributeError:
        out["refused"].append("this platform has no SCHED_FIFO")
    except OSError as exc:
        out["refused"].append(f"SCHED_FIFO priority {priority}: {exc.strerror} (needs root, CAP_SYS_NICE or an "
                              f"rtprio limit: LimitRTPRIO= in the systemd unit)")
    why = _lock_memory()
    if why is None:
        out["memory_locked"] = True
    else:
        out["refused"].append(f"mlockall: {why}")
    return out


def _lock_memory() -> str | None:
    """mlockall(MCL_CURRENT | MCL_FUTURE), so no page of the daemon is ever paged out under it; None when done.
    Only where the lock cannot later make an allocation fail: as root or with an unlimited memlock limit (a
    finite limit with MCL_FUTURE would turn the daemon's growth past it into MemoryError)."""
    if not sys.platform.startswith("linux"):
        return "not on this platform"
    soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    if soft != resource.RLIM_INFINITY and os.geteuid() != 0:
        return f"the memlock limit is {soft} bytes, not unlimited (LimitMEMLOCK=infinity in the systemd unit)"
    libc = load_libc()
    if libc is None:
        return "no C library to call mlockall in"
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        return os.strerror(ctypes.get_errno())
    return None


def batch_scheduling() -> bool:
    """On Linux, SCHED_BATCH for this process: its wake-ups never preempt another process. On a boat the flight
    controller is another processor; in the SITL it shares the cores with the autopilot, and without this a
    rudder command the autopilot writes wakes the simulator, which took the autopilot's core in the middle of
    its sendto (about 0.4 ms of the autopilot's command latency, measured, docs/reliability.md). Unprivileged;
    False where the platform has no SCHED_BATCH."""
    try:
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    except (AttributeError, OSError):
        return False
    return True


def freeze_startup_heap() -> int:
    """Collect once, then move every object alive now (modules, the dialect's message classes, the parameter
    tables, the compiled kernels: about 50,000 objects) out of the garbage collector's sight (``gc.freeze``).
    Without it every full collection in the loop traverses them all: 36 ms of CPU on this machine
    (tools/bench.py --section stalls), at a moment nobody chooses, in the middle of a rudder command. Call it
    once the daemon is set up, before its loop. Returns how many objects were frozen."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


class GcPauses:
    """Freezes the start-up heap (freeze_startup_heap), then times every garbage collection (``gc.callbacks``):
    how many per generation, and the longest, for the daemon's stats. Costs two clock reads per collection.
    ``close`` undoes both, so a caller that runs the daemon in-process (the tests do) gets its process back."""

    def __init__(self) -> None:
        self.frozen_at_start = freeze_startup_heap()
        self.count = [0, 0, 0]
        self.longest_ns = [0, 0, 0]
        self._t0 = 0
        gc.callbacks.append(self._on_gc)

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = time.perf_counter_ns()
            return
        g = info.get("generation", 2)
        self.count[g] += 1
        self.longest_ns[g] = max(self.longest_ns[g], time.perf_counter_ns() - self._t0)

    def close(self) -> None:
        if self._on_gc in gc.callbacks:
            gc.callbacks.remove(self._on_gc)
            gc.unfreeze()

    def stats(self) -> dict:
        return {"collections": list(self.count), "longest_us": [round(n / 1e3, 1) for n in self.longest_ns],
                "frozen_objects": gc.get_freeze_count(), "frozen_at_start": self.frozen_at_start}


class ThreadSchedStat:
    """The calling thread's scheduler statistics (Linux ``/proc/thread-self/schedstat``): CPU time on the
    kernel's scheduler clock, time spent runnable but waiting for a core (run_delay) and how many times it was
    put on a core, all in ns / counts. Between two reads, a wall-clock stretch that neither the CPU time nor
    the run delay explains, with no switch at all, is time the thread was on its core and not running: the
    hypervisor's (steal) or an interrupt's. ``available`` is False where the file is missing; ``read`` then
    returns None. One ``pread`` per read (about 5 us)."""

    PATH = "/proc/thread-self/schedstat"

    def __init__(self) -> None:
        try:
            self._fd = os.open(self.PATH, os.O_RDONLY)
        except (OSError, AttributeError):
            self._fd = None
        self.available = self._fd is not None and self.read() is not None

    def read(self) -> tuple[int, int, int] | None:
        if self._fd is None:
            return None
        try:
            cpu, wait, slices = os.pread(self._fd, 128, 0).split()[:3]
            return int(cpu), int(wait), int(slices)
        except (OSError, ValueError):
            return None

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
