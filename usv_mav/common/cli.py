"""The one command-line wrapper of every program (``usv-sitl``, ``usv-autopilot``, ``sim-vehicle``,
``fuzz_mavlink``, ``link_faults``): a usage error or a bad file is one line ``PROG: error: ...`` and exit
status 2, never a traceback; Ctrl-C is exit status 130."""

from __future__ import annotations

import argparse
import math
import signal
import sys
from typing import Callable, Sequence

from .errors import UsageError, UsvError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class StopRequest:
    """A stop asked for by SIGINT or SIGTERM: installed as their handler, it only records the signal, and the
    loop that waits (the SITL run's, a pooled campaign's) polls it and stops at a point of its own. A handler
    that raises KeyboardInterrupt instead can land inside ``subprocess.Popen.wait`` or
    ``concurrent.futures.wait`` while they hold a lock: the lock stays held, and the stop then waits on it for
    good (CI saw a Ctrl-C'd SITL run hang so). SIGINT is set explicitly, because a shell starts a background
    job with SIGINT ignored."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signals: list[int] = []
        self._before: dict = {}

    def __call__(self, signum, frame) -> None:
        self.signals.append(signum)

    def __bool__(self) -> bool:
        return bool(self.signals)

    def check(self) -> None:
        """Raise KeyboardInterrupt here, at the caller's safe point, once a signal came."""
        if self.signals:
            raise KeyboardInterrupt

    def install(self) -> "StopRequest":
        """Become the SIGINT and SIGTERM handler (main thread only); :meth:`restore` puts the old ones back."""
        self._before = {sig: signal.signal(sig, self) for sig in self.SIGNALS}
        return self

    def restore(self) -> None:
        for sig, handler in self._before.items():
            signal.signal(sig, handler)
        self._before = {}


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the field, the value, what is allowed)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        raise UsageError(message)


def number(name: str, lo: float = 0.0, allow_equal: bool = True):
    """An argparse type: a finite float >= lo (or > lo)."""
    def conv(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a number") from None
        if not math.isfinite(value) or value < lo or (not allow_equal and value == lo):
            op = ">=" if allow_equal else ">"
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a finite number {op} {lo:g}")
        return value

    return conv


def integer(name: str, lo: int = 0):
    """An argparse type: an integer >= lo."""
    def conv(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected an integer") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected an integer >= {lo}")
        return value

    return conv


def run_main(prog: str, body: Callable[[], int]) -> int:
    """Run a program's body; UsvError or OSError -> one line and exit 2, Ctrl-C -> exit 130."""
    try:
        return body()
    except UsvError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:  # a file or socket the user named: one line, never a traceback
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"{prog}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE


def argv_or_default(argv: Sequence[str] | None) -> list[str]:
    return list(sys.argv[1:] if argv is None else argv)
