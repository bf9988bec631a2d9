"""The daemon's real-time scheduling (``realtime_priority``, usv_mav.common.scheduling): granted as root or with
the systemd unit's rtprio and memlock limits, refused in one line and never fatal otherwise, and a bad value is
one line naming the key, the value and what is allowed. Each case runs in its own process, the way the daemon
asks for it, with the limits and the user it would have."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time

import pytest
import yaml

from tests.helpers import ROOT
from usv_mav.common.errors import ConfigError
from usv_mav.common.scheduling import ThreadSchedStat
from usv_mav.mavlink.config import load_service_config

NOBODY = 65534
as_root = pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0 or not hasattr(os, "SCHED_FIFO"),
                             reason="dropping to another user and raising limits needs root on Linux")

CHILD = """
import json, os, sys
from usv_mav.common.scheduling import realtime_scheduling
if len(sys.argv) > 1:  # become the ordinary user the daemon runs as, after the imports (the checkout may be root's)
    os.setgid(int(sys.argv[1]))
    os.setuid(int(sys.argv[1]))
got = realtime_scheduling(12)
locked_kb = [int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmLck:")][0]
print(json.dumps({"got": got, "policy": os.sched_getscheduler(0), "priority": os.sched_getparam(0).sched_priority,
                  "locked_kb": locked_kb}))
"""


def can_raise_limits() -> bool:
    """Raising a hard limit needs CAP_SYS_RESOURCE, which a container may not have (this machine's has not)."""
    probe = ("import resource as r; r.setrlimit(r.RLIMIT_RTPRIO, (12, 12)); "
             "r.setrlimit(r.RLIMIT_MEMLOCK, (r.RLIM_INFINITY, r.RLIM_INFINITY))")
    return subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=60).returncode == 0


def run_child(user: int | None = None, rtprio: int | None = None, memlock_infinite: bool = False) -> dict:
    def limits():
        if rtprio is not None:
            resource.setrlimit(resource.RLIMIT_RTPRIO, (rtprio, rtprio))
        if memlock_infinite:
            resource.setrlimit(resource.RLIMIT_MEMLOCK, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
        else:  # a distribution's default for an ordinary user (root's CAP_IPC_LOCK ignores it)
            resource.setrlimit(resource.RLIMIT_MEMLOCK, (8 << 20, 8 << 20))

    out = subprocess.run([sys.executable, "-c", CHILD] + ([str(user)] if user is not None else []),
                         capture_output=True, text=True, cwd=ROOT, timeout=60, preexec_fn=limits,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@as_root
def test_as_root_the_daemon_runs_fifo_at_its_priority_with_its_memory_locked():
    r = run_child()
    assert r["got"] == {"policy": "fifo", "priority": 12, "memory_locked": True, "refused": []}
    assert r["policy"] == os.SCHED_FIFO and r["priority"] == 12
    assert r["locked_kb"] > 1000  # the interpreter and what it imported, locked


@as_root
def test_an_ordinary_user_is_refused_in_words_and_keeps_running_at_the_ordinary_priority():
    r = run_child(user=NOBODY)
    got = r["got"]
    assert got["policy"] == "other" and got["priority"] == 0 and got["memory_locked"] is False
    # whatever the parent ran under (a pytest worker that ran sim-vehicle's main in-process is SCHED_BATCH)
    assert r["policy"] in (os.SCHED_OTHER, os.SCHED_BATCH) and r["locked_kb"] == 0
    assert len(got["refused"]) == 2
    assert "SCHED_FIFO priority 12" in got["refused"][0] and "LimitRTPRIO" in got["refused"][0]
    assert "memlock limit is 8388608 bytes" in got["refused"][1] and "LimitMEMLOCK=infinity" in got["refused"][1]


def test_the_boat_config_asks_for_it_and_the_systemd_unit_grants_it():
    unit = (ROOT / "configs/usv-autopilot.service").read_text()
    assert "LimitRTPRIO=12" in unit and "LimitMEMLOCK=infinity" in unit and "User=usv" in unit
    boat = load_service_config(ROOT / "configs/autopilot-boat.yaml", vehicle="udpin:127.0.0.1:14551",
                               gcs_url="none")
    assert boat.realtime_priority == 12


@as_root
def test_the_systemd_units_limits_are_enough_for_an_ordinary_user():
    if not can_raise_limits():
        pytest.skip("this machine cannot raise RLIMIT_RTPRIO / RLIMIT_MEMLOCK (no CAP_SYS_RESOURCE), as systemd "
                    "does for the unit")
    r = run_child(user=NOBODY, rtprio=12, memlock_infinite=True)
    assert r["got"] == {"policy": "fifo", "priority": 12, "memory_locked": True, "refused": []}
    assert r["policy"] == os.SCHED_FIFO and r["locked_kb"] > 1000


@pytest.mark.parametrize("value", [100, -1, 2.5, "high", True])
def test_a_bad_priority_is_one_line_naming_the_key_the_value_and_the_range(tmp_path, value):
    cfg = tmp_path / "a.yaml"
    cfg.write_text(yaml.safe_dump({"realtime_priority": value}))
    with pytest.raises(ConfigError) as ei:
        load_service_config(cfg)
    msg = str(ei.value)
    assert "\n" not in msg and f"realtime_priority = {value!r}" in msg and "1..99" in msg and str(cfg) in msg


def test_the_config_default_is_the_ordinary_scheduler_and_the_cli_overrides_it(tmp_path):
    cfg = tmp_path / "a.yaml"
    cfg.write_text(yaml.safe_dump({"realtime_priority": 12}))
    assert load_service_config(ROOT / "configs/autopilot.yaml").realtime_priority == 0
    assert load_service_config(cfg).realtime_priority == 12
    assert load_service_config(cfg, realtime_priority=0).realtime_priority == 0
    out = subprocess.run([sys.executable, "-m", "usv_mav.cli.autopilot", "--config", str(cfg),
                          "--realtime-priority", "100"], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "--realtime-priority = 100" in out.stderr and "1..99" in out.stderr


@pytest.mark.skipif(not ThreadSchedStat().available, reason="no /proc/thread-self/schedstat (Linux only)")
def test_the_thread_schedstat_splits_time_into_cpu_wait_and_switches():
    ss = ThreadSchedStat()
    a, t_a = ss.read(), time.thread_time_ns()
    x = 0
    for i in range(300_000):  # some CPU of our own
        x += i
    b, t_b = ss.read(), time.thread_time_ns()
    time.sleep(0.002)  # blocking always takes the thread off its core: one switch at least
    c = ss.read()
    ss.close()
    assert ss.read() is None
    assert b[0] - a[0] >= 0.5 * (t_b - t_a) > 0  # the same scheduler clock as the thread's CPU time
    assert b[1] >= a[1] and c[1] >= b[1]  # run delay never goes back
    assert c[2] >= b[2] + 1
