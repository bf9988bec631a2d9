"""Where a campaign's work runs: in this process, on a local process pool, or on a Ray cluster.

One interface for the runner and the tuner: ``imap(fn, shared, items)`` calls ``fn(shared, item)`` for every
item and yields ``(index, result)`` as each finishes (``None`` about once a second while none does, so the
caller can flush). ``shared`` is sent once per call (Ray: one object in its store; a pool: with each task).
Results never depend on the backend: ``fn`` is deterministic and the caller orders what comes back.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from ...common.cli import StopRequest
from ...common.errors import UsageError

BACKENDS = ("local", "ray")


def _worker_init(parent_pid: int) -> None:
    """In a pool worker: Ctrl-C is the parent's to handle (it flushes the finished rows and stops), so a
    worker finishes its task quietly instead of printing a traceback; and a worker whose parent died (SIGKILL)
    exits within a second instead of waiting on the task queue forever."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM stops a campaign as Ctrl-C does: finished rows flushed, workers stopped


class Backend:
    def __init__(self, kind: str = "local", workers: int | None = None, address: str | None = None) -> None:
        if kind not in BACKENDS:
            raise UsageError(f"--backend = {kind!r}: expected one of {', '.join(BACKENDS)}")
        self.kind, self.address = kind, address
        self.workers = workers or os.cpu_count() or 1
        self._pool: ProcessPoolExecutor | None = None
        self._ray = None
        self._remote: dict = {}
        self._old_term = None
        self._stop = StopRequest()

    def __enter__(self) -> "Backend":
        if self.kind == "ray":
            try:
                import ray
            except ImportError:
                raise UsageError("--backend = 'ray': Ray is not installed (pip install 'usv-autopilot[ray]')") from None
            if not ray.is_initialized():
                kw = {"address": self.address} if self.address else {"num_cpus": self.workers}
                try:
                    ray.init(log_to_driver=False, **kw)
                except ConnectionError as exc:
                    raise UsageError(f"--address = {self.address!r}: cannot reach a Ray cluster: {exc}") from None
            self._ray = ray
        elif self.workers > 1:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, initializer=_worker_init,
                                             initargs=(os.getpid(),))
        if threading.current_thread() is threading.main_thread():
            if self._pool is not None or self._ray is not None:
                self._stop.install()  # tasks elsewhere: the handler records, imap stops after its wait
            else:  # tasks in this process: Ctrl-C as Python raises it, SIGTERM the same way
                self._old_term = signal.signal(signal.SIGTERM, _terminate)
        return self

    def __exit__(self, *exc) -> None:
        self._stop.restore()
        if self._old_term is not None:
            signal.signal(signal.SIGTERM, self._old_term)
            self._old_term = None
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def imap(self, fn, shared, items: list):
        if self._ray is not None:
            ray = self._ray
            task = self._remote.get(fn) or self._remote.setdefault(fn, ray.remote(fn))
            ref = ray.put(shared)
            refs = {task.remote(ref, it): i for i, it in enumerate(items)}
            pending = list(refs)
            while pending:
                done, pending = ray.wait(pending, num_returns=1, timeout=1.0)
                self._stop.check()
                if not done:
                    yield None
                for f in done:
                    yield refs[f], ray.get(f)
        elif self._pool is not None:
            futs = {self._pool.submit(fn, shared, it): i for i, it in enumerate(items)}
            pending = set(futs)
            while pending:
                done, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
                self._stop.check()
                if not done:
                    yield None
                for f in done:
                    yield futs[f], f.result()
        else:
            for i, it in enumerate(items):
                yield i, fn(shared, it)
