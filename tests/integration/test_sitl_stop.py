"""The SITL run loop's stop (usv_mav.experiments.sitl): usv-sitl's SIGINT/SIGTERM handler only records the
signal in a StopRequest, and the loop, which polls it, stops both processes. (A handler that raised
KeyboardInterrupt could land inside subprocess.Popen.wait while it held its waitpid lock; CI once saw the stop
then wait forever.) Real child processes that would run a minute; the stop asks them to end with SIGTERM."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

from usv_mav.common.cli import StopRequest
from usv_mav.experiments import sitl

SLEEPER = [sys.executable, "-c", "import time; time.sleep(60)"]


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_a_recorded_signal_stops_the_loop_and_both_processes(tmp_path, monkeypatch):
    started = []
    real = sitl._Proc.__init__

    def spy(self, *a, **k):
        real(self, *a, **k)
        started.append(self.p.pid)

    monkeypatch.setattr(sitl._Proc, "__init__", spy)
    stop = StopRequest()
    assert not stop
    # the signal arrives while the loop runs, as Ctrl-C does, from outside the loop
    timer = threading.Timer(0.5, stop, args=(signal.SIGINT, None))
    timer.start()
    t0 = time.monotonic()
    interrupted = sitl._run_processes(SLEEPER, SLEEPER, tmp_path, 0.0, stop=stop)
    took_s = time.monotonic() - t0
    timer.join()
    assert interrupted is True and stop.signals == [signal.SIGINT]
    assert len(started) == 2 and all(_gone(pid) for pid in started)
    assert took_s < 0.5 + 2 * sitl.STOP_WAIT_S  # SIGTERM ends a sleeper at once: far less in practice


def test_a_stop_requested_before_the_loop_still_stops_at_once(tmp_path):
    stop = StopRequest()
    stop(signal.SIGTERM, None)
    assert stop and stop.signals == [signal.SIGTERM]
    assert sitl._run_processes(SLEEPER, SLEEPER, tmp_path, 0.0, stop=stop) is True


def test_without_a_stop_the_loop_waits_for_the_vehicle_to_finish(tmp_path):
    quick = [sys.executable, "-c", "pass"]
    assert sitl._run_processes(quick, SLEEPER, tmp_path, 0.0, stop=StopRequest()) is False
