"""Crash safety of the parameter file: 200 SIGKILLs at random moments during a PARAM_SET storm.

The service is a real process (forked from this already-imported interpreter so that 200 restarts stay fast,
then running ``usv_mav.cli.autopilot.main`` exactly as the console script does), killed with SIGKILL at a seeded
random moment while a ground station (this test, real UDP, real pymavlink encoding) sets parameters as fast as
they are acknowledged. After every kill the parameter file must parse, hold every parameter, and hold for each
stormed parameter either the last acknowledged value or one sent after it whose acknowledgement the kill cut
off: an acknowledged value is never lost, and nothing that was never sent appears. Values are compared as the
float32 they travel as (issue 12: float32 against 6-decimal doubles matched about once in 10,000, so every sent
value counted as allowed and a reverted one passed); a store that loses values is caught.
"""

import gc
import json
import os
import random
import select
import signal
import socket
import struct
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from usv_mav.cli.autopilot import main as autopilot_main  # noqa: E402
from usv_mav.mavlink.link import free_udp_port  # noqa: E402

# Not serial: nothing here is timed. A kill lands wherever it lands and every moment must be safe; the one
# count (more acknowledgements than kills) holds beside the other worker. Serial, it held the whole suite for
# its 120 s.

KILLS = 200
STORM = ("VB_DOB_K2", "VB_RB_WIDTH", "PID_KP")


def _child(argv):
    # The fork inherits this pytest worker's heap, which a real daemon process never has: frozen, the daemon's
    # start-up collection (freeze_startup_heap) walks only its own objects, and does not copy every page of the
    # worker's heap on write (0.20 -> 0.135 s a cycle, measured in a small process; more in a worker).
    gc.freeze()
    devnull = os.open(os.devnull, os.O_RDWR)
    os.dup2(devnull, 0)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    try:
        code = autopilot_main(argv)
    except BaseException:
        code = 70
    os._exit(code)


def _param_value(sock, timeout_s):
    t_end = time.monotonic() + timeout_s
    while True:
        left = t_end - time.monotonic()
        if left <= 0:
            return None
        r, _, _ = select.select([sock], [], [], left)
        if not r:
            return None
        data, _ = sock.recvfrom(65535)
        p = mavlink.MAVLink(None)
        p.robust_parsing = True
        for m in p.parse_buffer(data) or []:
            if m.get_type() == "PARAM_VALUE":
                return m


_F32 = struct.Struct("<f")


def f32(x: float) -> bytes:
    """The float32 a value travels as in PARAM_SET / PARAM_VALUE: two values are the same parameter value
    exactly when these bytes are equal (the file holds the shortest decimal of that float32)."""
    return _F32.pack(x)


def check_file(values: dict, sent: dict, last_ack: dict, cycle: int) -> int:
    """Every stormed parameter in the file holds the last acknowledged value or one sent after it (persisted,
    its acknowledgement cut off by the kill); raises AssertionError naming a lost or foreign value. Returns
    how many values were persisted but not acknowledged."""
    unacked = 0
    for name, history in sent.items():
        got = values[name]
        last = last_ack.get(name)
        keys = [f32(v) for v in history]
        start = max((i for i, k in enumerate(keys) if last is not None and k == f32(last)), default=-1)
        allowed = ([f32(last)] if last is not None else []) + keys[start + 1:]
        if f32(got) not in allowed:
            raise AssertionError(f"cycle {cycle}: {name} = {got} in the file: an acknowledged value was lost "
                                 f"(last acknowledged {last}, sent since {history[start + 1:][-5:]})")
        unacked += last is None or f32(got) != f32(last)
    return unacked


def storm(tmp_path, kills: int, seed: int, child_prepare=None) -> dict:
    """``kills`` cycles of: start the service (forked; ``child_prepare()`` runs in the child first), read the
    stormed values, storm PARAM_SETs, SIGKILL at a seeded random moment, check the file."""
    rng = random.Random(seed)
    params_file = tmp_path / "params.json"
    gcs_port, veh_port = free_udp_port(), free_udp_port()
    argv = ["--vehicle", f"udpin:127.0.0.1:{veh_port}", "--gcs", f"udpin:127.0.0.1:{gcs_port}",
            "--params-file", str(params_file)]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    enc = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)

    def pk(msg) -> bytes:  # encode with a fresh sequence number, as a ground station does
        data = msg.pack(enc)
        enc.seq = (enc.seq + 1) % 256
        return data
    last_ack: dict[str, float] = {}
    sent: dict[str, list[float]] = {}
    sets = acks = unacked_persisted = 0

    def _ack(pv) -> int:
        name = pv.param_id
        if name in sent and f32(pv.param_value) in {f32(v) for v in sent[name]}:
            last_ack[name] = pv.param_value
            return 1
        return 0

    try:
        for cycle in range(kills):
            pid = os.fork()
            if pid == 0:
                if child_prepare is not None:
                    child_prepare()
                _child(argv)
            try:
                # Wait until the service answers (a read of the first stormed parameter).
                up = False
                for _ in range(200):
                    sock.sendto(pk(mavlink.MAVLink_param_request_read_message(1, 0, STORM[0].encode(), -1)),
                                ("127.0.0.1", gcs_port))
                    if _param_value(sock, 0.05) is not None:
                        up = True
                        break
                assert up, f"cycle {cycle}: the service did not come up"
                for name in STORM:  # what the restarted service holds: the file's values (checked below)
                    sock.sendto(pk(mavlink.MAVLink_param_request_read_message(1, 0, name.encode(), -1)),
                                ("127.0.0.1", gcs_port))
                    pv = _param_value(sock, 1.0)
                    while pv is not None and pv.param_id != name:
                        pv = _param_value(sock, 1.0)
                    assert pv is not None, f"cycle {cycle}: no answer for {name}"
                    if name in last_ack:
                        assert f32(pv.param_value) == f32(last_ack[name]), (cycle, name)
                    last_ack[name] = pv.param_value
                    sent[name] = [pv.param_value]
                # The storm: a PARAM_SET every ~1 ms without waiting, acks read as they come, SIGKILL at a
                # random moment in the middle of it.
                kill_at = time.monotonic() + rng.uniform(0.005, 0.08)
                while time.monotonic() < kill_at:
                    name = rng.choice(STORM)
                    value = round(rng.uniform(1.0, 10.0) if name != "VB_RB_WIDTH" else rng.uniform(0.001, 0.5), 6)
                    sent.setdefault(name, []).append(value)
                    sock.sendto(pk(mavlink.MAVLink_param_set_message(1, 0, name.encode(), value,
                                                                  mavlink.MAV_PARAM_TYPE_REAL32)),
                                ("127.0.0.1", gcs_port))
                    sets += 1
                    while (pv := _param_value(sock, 0.001)) is not None:
                        acks += _ack(pv)
            finally:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            while (pv := _param_value(sock, 0.01)) is not None:  # acks that left before the kill
                acks += _ack(pv)
            if not params_file.exists():  # killed before its first accepted set: nothing was acknowledged
                assert acks == 0, f"cycle {cycle}: values were acknowledged but no parameter file exists"
                last_ack.clear()
                continue
            values = json.loads(params_file.read_text())["params"]  # must parse after every kill
            assert len(values) > 50, f"cycle {cycle}: the file lost parameters"
            unacked_persisted += check_file(values, sent, last_ack, cycle)
            for name in sent:  # what the service holds now: the next cycle starts from it
                last_ack[name] = values[name]
                sent[name] = [values[name]]
            leftovers = [p for p in params_file.parent.iterdir() if p.name.startswith(".params.json.")]
            assert len(leftovers) <= 1  # at most the temp file the kill interrupted, never a growing pile
    finally:
        sock.close()
    return {"sets": sets, "acks": acks, "unacked_persisted": unacked_persisted}


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_200_sigkills_during_a_param_set_storm_never_corrupt_the_parameter_file(tmp_path):
    st = storm(tmp_path, KILLS, 20261213)
    print(f"\n{KILLS} SIGKILLs, {st['sets']} PARAM_SETs sent, {st['acks']} acknowledged before the kills; "
          f"{st['unacked_persisted']} times a value persisted whose ack the kill cut off; the file parsed every "
          f"time and never lost an acknowledged value")
    assert st["acks"] > KILLS and st["sets"] > st["acks"]


def _store_that_saves_only_once():
    """A parameter store that loses values: after its first write it answers sets without writing them."""
    from usv_mav.autopilot.param_store import ParamStore

    real = ParamStore.save
    done = []

    def save(self):
        if not done:
            done.append(1)
            real(self)

    ParamStore.save = save


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_the_check_catches_a_store_that_loses_an_acknowledged_value(tmp_path):
    """The same storm against a store that acknowledges values it never writes: the check must fail (with the
    comparison of float32 to 6-decimal doubles it passed, since nearly every sent value counted as allowed)."""
    with pytest.raises(AssertionError, match="an acknowledged value was lost"):
        storm(tmp_path, 20, 7, child_prepare=_store_that_saves_only_once)
