"""Shared helpers of the tests: the programs as subprocess argv, spawning and stopping them, and a running boat
with its ground-station link (``Boat``) and the small requests a ground station makes of it.

Real processes on real UDP sockets on 127.0.0.1 with free ports. Waits are bounded by wall-clock safety nets
(``WALL_LIMIT_S``, ``START_S``); nothing waits on the wall clock for correctness.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from usv_mav.autopilot.presets import load_preset
from usv_mav.mavlink.link import free_udp_port
from usv_mav.mavlink.link import mavlink as M
from usv_mav.testing.gcs_client import GcsClient

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
SITL = (PY, "-m", "usv_mav.cli.sitl")
SITL_RUN = (*SITL, "run", "--no-plots")  # a run whose PNG plots no test looks at (they take ~8 s)
AUTOPILOT = (PY, "-m", "usv_mav.cli.autopilot")
VEHICLE = (PY, "-m", "usv_mav.cli.vehicle")
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}  # for children started from another folder
WALL_LIMIT_S = 60.0  # a safety net only
START_S = 30.0


def spawn(argv, log: Path | None = None, **kw) -> subprocess.Popen:
    """A program with standard input on a pipe (for --exit-on-stdin-eof) and its output in ``log``."""
    out = open(log, "ab") if log is not None else subprocess.DEVNULL
    kw.setdefault("stdin", subprocess.PIPE)
    return subprocess.Popen(list(argv), stdout=out, stderr=subprocess.STDOUT, **kw)


def finish(proc: subprocess.Popen, timeout_s: float = 20.0) -> int:
    """Wait for ``proc`` to end; kill it if it does not within ``timeout_s``. Returns its exit status."""
    try:
        return proc.wait(timeout_s)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def stop(proc: subprocess.Popen, sig: int = signal.SIGTERM, timeout_s: float = 20.0) -> int:
    """Send ``sig`` (SIGTERM) and wait as :func:`finish` does."""
    if proc.poll() is None:
        proc.send_signal(sig)
    return finish(proc, timeout_s)


class Boat:
    """usv-autopilot (GCS link udpin on a free port), with sim-vehicle --realtime as its vehicle or none."""

    def __init__(self, d: Path, *extra: str, vehicle: bool = True) -> None:
        d.mkdir(parents=True, exist_ok=True)
        self.d = d
        vport, self.gport = free_udp_port(), free_udp_port()
        self.argv = [*AUTOPILOT, "--vehicle", f"udpin:127.0.0.1:{vport}",
                     "--gcs", f"udpin:127.0.0.1:{self.gport}", "--stats", str(d / "stats.json"),
                     "--params-file", str(d / "params.json"), "--gcs-tlog", str(d / "gcs.tlog"),
                     "--exit-on-stdin-eof", *extra]
        self._log = open(d / "autopilot.log", "ab")
        self.ap = subprocess.Popen(self.argv, stdin=subprocess.PIPE, stdout=self._log, stderr=subprocess.STDOUT)
        self.veh = None
        if vehicle:
            self._vlog = open(d / "vehicle.log", "ab")
            self.veh = subprocess.Popen(
                [*VEHICLE, "--out", f"udpout:127.0.0.1:{vport}",
                 "--realtime", "--duration", "0", "--exit-on-stdin-eof", "--set", "peer_timeout_s=30"],
                stdin=subprocess.PIPE, stdout=self._vlog, stderr=subprocess.STDOUT)
        self.clients: list[GcsClient] = []

    def client(self, hello: bool = True, **kw) -> GcsClient:
        c = GcsClient(("127.0.0.1", self.gport), **kw)
        self.clients.append(c)
        if hello:
            deadline = time.monotonic() + START_S
            while True:
                assert self.ap.poll() is None, self.log()
                assert time.monotonic() < deadline, "usv-autopilot never answered a HEARTBEAT"
                c.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
                try:
                    c.wait(is_t("HEARTBEAT"), 0.2)  # a new ground station is greeted at once
                    break
                except AssertionError:
                    pass
        return c

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return (self.d / "autopilot.log").read_text(errors="replace")

    def stop(self) -> dict:
        for p in (self.veh, self.ap):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in (self.veh, self.ap):
            if p is not None:
                finish(p)
        for c in self.clients:
            c.close()
        self._log.close()
        return json.loads((self.d / "stats.json").read_text())


def is_t(t):
    return lambda m: m.get_type() == t


def cmd(c: GcsClient, command: int, *params: float, confirmation: int = 0, timeout: float = 5.0):
    p = list(params) + [0.0] * (7 - len(params))
    c.send(M.MAVLink_command_long_message(1, 191, command, confirmation, *p))
    return c.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, timeout)


def nvf(c: GcsClient, name: str, timeout: float = 5.0) -> float:
    return c.wait(lambda m: m.get_type() == "NAMED_VALUE_FLOAT" and m.name == name, timeout).value


def nvf_settles(c: GcsClient, name: str, expected: float, tol: float, timeout: float = 5.0,
                hold_s: float = 1.0) -> None:
    """NAMED_VALUE_FLOAT ``name`` reaches ``expected`` (within ``tol``) within ``timeout`` and keeps it for
    ``hold_s`` (two batches at GCS_NVF_HZ 2). A batch reports the last control step's values, so one sent
    right after a command may still show what the step before it steered to (a CI run on a loaded machine
    saw the previous target); a value applied twice, or never, fails either way."""
    deadline = time.monotonic() + timeout
    seen = []
    while not seen or abs(seen[-1] - expected) > tol:
        assert time.monotonic() < deadline, f"{name}: {seen} never reached {expected}"
        seen.append(nvf(c, name, max(0.1, deadline - time.monotonic())))
    later = [m.value for m in c.collect(lambda m: m.get_type() == "NAMED_VALUE_FLOAT" and m.name == name, hold_s)]
    assert later and all(abs(v - expected) <= tol for v in later), f"{name}: {expected}, then {later}"


def bandwidth(c: GcsClient) -> tuple[float, float]:
    """(w_n, e_course [deg]) from one NAMED_VALUE_FLOAT batch (one control step)."""
    wn = c.wait(lambda m: m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "w_n")
    e = [m for m in c.received if m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "e_course"
         and m.time_boot_ms == wn.time_boot_ms]
    return wn.value, e[-1].value


def read(c: GcsClient, name: str = "", index: int = -1):
    c.send(M.MAVLink_param_request_read_message(1, 191, name.encode(), index))


def statustext(c: GcsClient, needle: str, timeout: float = 5.0) -> str:
    return c.wait_text(needle, timeout)


def heartbeat(c: GcsClient, pred=lambda m: True, timeout: float = 5.0):
    return c.wait(lambda m: m.get_type() == "HEARTBEAT" and pred(m), timeout)


def cached_packages(target: Path, what: str, pip_args: list[str], probe: str) -> dict:
    """Third-party packages installed once per clean checkout into ``target`` (gitignored) by this interpreter's
    pip with ``--no-deps --target`` (what they import besides is this venv's: pymavlink, numpy, pyserial), for a
    program run by this interpreter with ``PYTHONPATH=target``: seconds, where a venv of its own took 35 s. A
    failed install fails the calling test with pip's last lines, never skips. Returns the environment."""
    import pytest

    env = {**os.environ, "PYTHONPATH": str(target)}
    marker = target / ".usv-autopilot-install"
    spec = " ".join(pip_args)

    def ready() -> bool:
        if not (marker.exists() and marker.read_text() == spec):
            return False
        return subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, timeout=120).returncode == 0

    with open(target.parent / f".{target.name}.lock", "a+") as lock:  # pytest -n 2: one worker installs
        fcntl.flock(lock, fcntl.LOCK_EX)
        with run_lock(serial=False):
            if not ready():
                shutil.rmtree(target, ignore_errors=True)
                argv = [sys.executable, "-m", "pip", "install", "-q", "--disable-pip-version-check", "--no-deps",
                        "--target", str(target), *pip_args]
                r = subprocess.run(argv, capture_output=True, text=True, timeout=900)
                if r.returncode != 0:
                    tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-15:])
                    pytest.fail(f"installing {what} failed: {' '.join(argv)} exited with {r.returncode}:\n{tail}",
                                pytrace=False)
                marker.write_text(spec)
                if not ready():
                    pytest.fail(f"{what} was installed into {target} but `{probe}` fails there", pytrace=False)
    return env


@contextmanager
def run_lock(serial: bool):
    """The run's reader-writer lock under pytest -n 2 (tests/conftest.py): a ``serial`` test holds it exclusively,
    anything else (a test, a pip install in a session fixture) shared. The turnstile keeps a waiting serial test
    from being starved: once it is queued, nothing new starts. Without xdist (no lock paths) it does nothing."""
    paths = os.environ.get("USV_TEST_SERIAL_LOCK", "")
    if not paths:
        yield
        return
    turnstile, lock = paths.split(os.pathsep)
    with open(turnstile, "a+") as t, open(lock, "a+") as f:
        fcntl.flock(t, fcntl.LOCK_EX if serial else fcntl.LOCK_SH)
        if not serial:
            fcntl.flock(t, fcntl.LOCK_UN)
        fcntl.flock(f, fcntl.LOCK_EX if serial else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
            fcntl.flock(t, fcntl.LOCK_UN)


_BARRIER = [0]


def until_barrier(c: GcsClient, since: int, timeout: float = 5.0, others: tuple = ()) -> list:
    """The messages ``c`` received from index ``since`` up to the answer to a PING it sends now.

    The service handles the datagrams of its ground-station socket in the order they came and its answers
    reach a station in the order they were sent (on loopback a datagram is in the receiver's queue when
    ``sendto`` returns), so whatever a request sent before the PING was going to cause has arrived by then:
    "nothing arrives" is shown, not waited for. ``others`` (clients) are read up to that moment too."""
    _BARRIER[0] += 1
    seq = (0x5EED0000 + _BARRIER[0]) & 0xFFFFFFFF
    c.send(M.MAVLink_ping_message(123, seq, 0, 0))
    answer = c.wait(lambda m: m.get_type() == "PING" and m.seq == seq and m.target_system != 0, timeout,
                    since=since)
    for o in others:
        o.poll(0.0)
    return c.received[since:c.received.index(answer)]


def sitl_run(tmp_path, name, *args):
    """``usv-sitl run --out TMP/NAME ARGS...`` from TMP (this checkout on the path): (out folder, summary)."""
    out = tmp_path / name
    r = subprocess.run([*SITL_RUN, "--out", str(out), *args], capture_output=True,
                       text=True, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=180)
    assert r.returncode == 0, r.stderr
    return out, json.loads((out / "summary.json").read_text())


def printed_vbac():
    """vbac-paper without the three servo repairs it carries for a boat with a steering gear (servo_aware,
    rb_layer_ratio, linearize_about at the table's defaults): the paper's design as printed, which chatters on a
    real servo (docs/paper-fidelity.md section 19)."""
    p = load_preset("vbac-paper")
    return dataclasses.replace(p, params=p.params.replace(
        "<printed, no servo repairs>", servo_aware=False, rb_layer_ratio=0.0, linearize_about="measured"))
