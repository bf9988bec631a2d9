"""The link-fault relay: strict specs, seeded fault patterns, and measured faults over real UDP on 127.0.0.1.

Every test binds port 0, sends pymavlink-encoded ATTITUDE frames (time_boot_ms = datagram index) and waits on
sockets or on the relay's counters with timeouts; no sleep decides a result. Seeds are fixed.
"""

from __future__ import annotations

import json
import math
import socket
import statistics
import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from tests.helpers import ROOT
from usv_mav.common.errors import LinkFaultsError, PortInUseError, UsageError
from usv_mav.testing.fuzz import classify, parse_datagram
from usv_mav.testing.link_faults import KEYS, TABLE, FaultModel, Relay, clean_spec, parse_spec, unaccounted

try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # the [test] extra installs it; without it only the property tests are skipped
    given = None

LOCAL = "127.0.0.1"


# -- helpers ---------------------------------------------------------------------------------------------
def udp(timeout: float = 2.0) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
    s.bind((LOCAL, 0))
    s.settimeout(timeout)
    return s


_ENC = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def frames(n: int, start: int = 0) -> list[bytes]:
    out = []
    for i in range(start, start + n):
        _ENC.seq = i & 0xFF
        out.append(bytes(mavlink.MAVLink_attitude_message(i, 0.0, 0.0, 0.5, 0.0, 0.0, 0.01).pack(_ENC)))
    return out


def index_of(datagram: bytes) -> int:
    msgs = [m for m in parse_datagram(datagram) if m.get_type() == "ATTITUDE"]
    assert len(msgs) == 1, msgs
    return msgs[0].time_boot_ms


def read_n(sock: socket.socket, n: int) -> list[tuple[bytes, float]]:
    out = []
    while len(out) < n:
        data = sock.recv(65535)
        out.append((data, time.monotonic()))
    return out


def pump(relay: Relay, cli: socket.socket, tgt: socket.socket, data: list[bytes], batch: int = 100,
         idle: bool = True) -> list[tuple[bytes, float, float]]:
    """Send ``data`` up through the relay in batches (so no socket buffer overflows), reading at the target
    whatever the relay forwarded. Returns (datagram, t_sent of its batch's first, t_received)."""
    got: list[tuple[bytes, float, float]] = []
    sent = 0
    for k in range(0, len(data), batch):
        t_sent = time.monotonic()
        for d in data[k:k + batch]:
            cli.sendto(d, relay.address)
        sent += len(data[k:k + batch])
        assert relay.wait_received("up", sent, 5.0)
        if idle:
            assert relay.wait_idle(5.0)
        fwd = relay.stats()["up"]["forwarded"]
        got += [(d, t_sent, t) for d, t in read_n(tgt, fwd - len(got))]
    if not idle:
        assert relay.wait_idle(5.0)
        fwd = relay.stats()["up"]["forwarded"]
        got += [(d, 0.0, t) for d, t in read_n(tgt, fwd - len(got))]
    return got


# -- the specification ---------------------------------------------------------------------------------------
def test_spec_example_and_prefixes():
    s = parse_spec("loss=0.2,dup=0.01,reorder=0.01,delay_ms=20,jitter_ms=10,corrupt=0.001,outage=5-7,seed=3")
    for ps in (s.up, s.down):
        assert (ps.loss, ps.dup, ps.reorder, ps.delay_ms, ps.jitter_ms, ps.corrupt, ps.seed) == \
            (0.2, 0.01, 0.01, 20.0, 10.0, 0.001, 3)
        assert ps.jitter_dist == "uniform" and ps.reorder_k == 1
    assert s.up_outages == s.down_outages == ((5.0, 7.0),)
    # prefixed wins over unprefixed, whatever the order
    s = parse_spec("up.loss=0.2,loss=0.05,down.outage=1-2+3.5-4,jitter_dist=normal")
    assert (s.up.loss, s.down.loss) == (0.2, 0.05)
    assert s.up_outages == () and s.down_outages == ((1.0, 2.0), (3.5, 4.0))
    assert s.up.jitter_dist == s.down.jitter_dist == "normal"
    assert parse_spec(s.to_spec()) == s
    assert parse_spec("") == parse_spec("none") == parse_spec(None) == clean_spec()
    assert clean_spec().is_clean() and not s.is_clean()


@pytest.mark.parametrize("spec,needles", [
    ("loss=1.5", ["loss = '1.5'", "a number in [0, 1]"]),
    ("up.dup=-0.1", ["up.dup = '-0.1'", "[0, 1]"]),
    ("loss=nan", ["loss = 'nan'", "[0, 1]"]),
    ("delay_ms=fast", ["delay_ms = 'fast'", "a number in [0, 60000]"]),
    ("reorder_k=1.5", ["reorder_k = '1.5'", "an integer in [1, 1000]"]),
    ("jitter_dist=gauss", ["jitter_dist = 'gauss'", "one of uniform, normal"]),
    ("seed=-1", ["seed = '-1'", "an integer in [0, 4294967295]"]),
    ("up.seed=3", ["up.seed = '3'", "both directions"]),
    ("los=0.1", ["unknown key 'los'", "allowed: loss, dup"]),
    ("left.loss=0.1", ["unknown direction 'left'", "up, down"]),
    ("loss", ["item 'loss' is not KEY=VALUE"]),
    ("loss=0.1,,dup=0.1", ["empty item"]),
    ("loss=0.1,loss=0.2", ["loss given twice"]),
    ("outage=7-5", ["outage = '7-5'", "0 <= START < END"]),
    ("outage=1-3+2-4", ["outage = '1-3+2-4'", "not overlapping"]),
    ("down.outage=-1-2", ["down.outage = '-1-2'"]),
    ("outage=", ["outage = ''"]),
])
def test_spec_errors_are_one_line_and_name_field_value_allowed(spec, needles):
    with pytest.raises(LinkFaultsError) as ei:
        parse_spec(spec, "--link-faults")
    msg = str(ei.value)
    assert isinstance(ei.value, UsageError) and isinstance(ei.value, ValueError)
    assert "\n" not in msg and msg.startswith("--link-faults: ")
    for n in needles:
        assert n in msg, msg


def test_fault_table_declared_once():
    assert TABLE.name == "link faults"
    assert set(KEYS) == {p.key for p in TABLE.params} | {"outage"}
    for p in TABLE.params:
        assert p.doc and p.unit and len(p.mav) <= 16


if given is not None:
    _value = {
        "loss": st.floats(0, 1), "dup": st.floats(0, 1), "reorder": st.floats(0, 1), "corrupt": st.floats(0, 1),
        "delay_ms": st.floats(0, 60000), "jitter_ms": st.floats(0, 60000), "reorder_max_ms": st.floats(1, 60000),
        "reorder_k": st.integers(1, 1000), "corrupt_bytes": st.integers(1, 64), "queue_max": st.integers(1, 10**6),
        "jitter_dist": st.sampled_from(["uniform", "normal"]),
    }

    @st.composite
    def _specs(draw):
        items = {}
        for key, strat in _value.items():
            for scope in ("", "up.", "down."):
                if draw(st.booleans()) and draw(st.booleans()):
                    v = draw(strat)
                    items[scope + key] = repr(v) if isinstance(v, float) else str(v)
        if draw(st.booleans()):
            items["seed"] = str(draw(st.integers(0, 2**32 - 1)))
        if draw(st.booleans()):
            a = draw(st.floats(0, 100))
            b = a + draw(st.floats(0.001, 100))
            items[draw(st.sampled_from(["", "up.", "down."])) + "outage"] = f"{a!r}-{b!r}"
        return ",".join(f"{k}={v}" for k, v in items.items())

    @settings(max_examples=150, derandomize=True, database=None, deadline=None)
    @given(_specs())
    def test_spec_canonical_form_round_trips(text):
        s = parse_spec(text)
        assert parse_spec(s.to_spec()) == s

    @settings(max_examples=300, derandomize=True, database=None, deadline=None)
    @given(st.lists(st.sampled_from(list("=,.+-_ 0123456789e") + list(KEYS) + ["up", "down", "nan", "inf"]),
                    max_size=30).map("".join))
    def test_any_spec_text_parses_or_gives_one_line_error(text):
        try:
            parse_spec(text)
        except LinkFaultsError as exc:
            assert "\n" not in str(exc)
else:  # pragma: no cover
    @pytest.mark.skip(reason="hypothesis is not installed (pip install -e '.[test]')")
    def test_spec_property_tests_need_hypothesis():
        pass


# -- the pure fault model --------------------------------------------------------------------------------------
def _pattern(spec: str, n: int = 2000, direction: int = 0) -> list[tuple]:
    s = parse_spec(spec)
    m = FaultModel(s.up if direction == 0 else s.down, (), None, direction)
    out = []
    for d in frames(n):
        f = m.decide(d, 0.0)
        out.append((f.dropped, f.held, f.corrupted, tuple((round(x, 9), p) for x, p in f.copies)))
    return out


def test_same_seed_same_pattern_other_seed_other_pattern():
    spec = "loss=0.2,dup=0.05,reorder=0.05,corrupt=0.05,delay_ms=20,jitter_ms=10,seed=11"
    a, b = _pattern(spec), _pattern(spec)
    assert a == b
    assert a != _pattern(spec.replace("seed=11", "seed=12"))
    assert a != _pattern(spec, direction=1)  # the two directions draw from different generators
    # the loss pattern does not depend on the other faults' settings (same draws per datagram)
    drops = [x[0] for x in a]
    assert drops == [x[0] for x in _pattern("loss=0.2,seed=11")]


# -- over UDP -------------------------------------------------------------------------------------------------
def test_loss_20_percent_over_5000_datagrams_counts_add_up_and_seed_repeats():
    data = frames(5000)
    received_sets = []
    for _ in range(2):
        cli, tgt = udp(), udp()
        with Relay((LOCAL, 0), tgt.getsockname(), "loss=0.2,seed=7", trace=6000) as r:
            got = pump(r, cli, tgt, data, batch=200)
            st_ = r.stats()
            trace = r.trace()
        cli.close(), tgt.close()
        up = st_["up"]
        assert up["received"] == 5000 and up["dropped_loss"] + up["forwarded"] == 5000
        assert unaccounted(up) == 0 and unaccounted(st_["down"]) == 0 and st_["errors"] == 0
        assert len(got) == up["forwarded"]
        measured = 1 - len(got) / 5000
        assert abs(measured - 0.2) <= 0.02, measured
        idx = [index_of(d) for d, _, _ in got]
        assert len(set(idx)) == len(idx)
        assert set(idx) == {t[1] for t in trace if t[3] == "sent"}
        received_sets.append(idx)
    assert received_sets[0] == received_sets[1]  # same seed, same packets lost


def test_different_seed_loses_different_datagrams():
    data = frames(1000)
    kept = []
    for seed in (1, 2):
        cli, tgt = udp(), udp()
        with Relay((LOCAL, 0), tgt.getsockname(), f"loss=0.2,seed={seed}") as r:
            kept.append({index_of(d) for d, _, _ in pump(r, cli, tgt, data)})
        cli.close(), tgt.close()
    assert kept[0] != kept[1]


@pytest.mark.parametrize("spec,lo,hi,mean,sd", [
    ("delay_ms=20,jitter_ms=10,seed=5", 10.0, 30.0, 20.0, 10 / math.sqrt(3)),
    ("delay_ms=50,jitter_ms=10,jitter_dist=normal,seed=5", 20.0, 80.0, 50.0, 9.87),
])
@pytest.mark.serial  # delays measured in wall-clock time
def test_delay_and_jitter_measured_on_received_datagrams(spec, lo, hi, mean, sd):
    cli, tgt = udp(), udp()
    sent_at = {}
    got = {}
    with Relay((LOCAL, 0), tgt.getsockname(), spec, trace=1000) as r:
        data = frames(400)
        for k in range(0, 400, 40):
            for i, d in enumerate(data[k:k + 40]):
                sent_at[k + i] = time.monotonic()
                cli.sendto(d, r.address)
            assert r.wait_received("up", k + 40)
            for d, t in read_n(tgt, 40):
                got[index_of(d)] = (t - sent_at[index_of(d)]) * 1000.0
        fates = [t for t in r.trace() if t[0] == "up" and t[3] == "sent"]
        s = r.stop()
    cli.close(), tgt.close()
    assert s["up"]["forwarded"] == 400 and unaccounted(s["up"]) == 0
    assert sorted(got) == list(range(400)) and [t[1] for t in fates] == list(range(400))
    drawn = [t[4][0] * 1000.0 for t in fates]  # the delay the model drew for datagram i (seeded)
    lat = [got[i] for i in range(400)]
    late = [got[i] - drawn[i] for i in range(400)]  # what the wall clock added to it
    assert lo <= min(drawn) and max(drawn) <= hi                   # the model's own bounds
    assert abs(statistics.mean(drawn) - mean) < 3.0, statistics.mean(drawn)
    assert abs(statistics.pstdev(drawn) - sd) < 2.0, statistics.pstdev(drawn)
    assert min(late) >= -0.5, min(late)                            # never early
    # Each datagram is held for its own draw: typically under 3 ms late (about 0.7 ms on an idle core), and at
    # most 25 ms late at the 99th percentile. The host of this VM sometimes takes the core for a while (one
    # datagram in a fresh clone's CI run came 60.7 ms late, and once the mean of the 400 was 4.2 ms late; this
    # test runs alone): the median and the percentile keep such an episode from failing the relay.
    assert statistics.median(late) < 3.0, statistics.median(late)
    assert sorted(late)[int(0.99 * len(late))] <= 25.0, sorted(late)[-5:]
    print(f"\n{spec}: latency mean {statistics.mean(lat):.2f} ms sd {statistics.pstdev(lat):.2f} ms "
          f"min {min(lat):.2f} max {max(lat):.2f} (drawn mean {statistics.mean(drawn):.2f}; lateness median "
          f"{statistics.median(late):.2f} p99 {sorted(late)[int(0.99 * len(late))]:.2f})")


def test_outage_window_drops_everything_inside_and_nothing_outside():
    cli, tgt = udp(), udp()
    window = (0.3, 0.7)
    sends = []  # (index, t_sent relative to relay start)
    with Relay((LOCAL, 0), tgt.getsockname(), f"outage={window[0]}-{window[1]},seed=1", trace=2000) as r:
        data = frames(2000)
        i = 0
        while time.monotonic() - r.t0 < 1.0:
            t = time.monotonic() - r.t0
            cli.sendto(data[i], r.address)
            sends.append((i, t))
            i += 1
            assert r.wait_received("up", i)
            if i % 10 == 0:
                time.sleep(0.005)  # pacing only: about 1,000 datagrams a second over one second
        assert r.wait_idle()
        fwd = r.stats()["up"]["forwarded"]
        got = {index_of(d) for d, _ in read_n(tgt, fwd)}
        trace = r.trace()
        s = r.stop()
    cli.close(), tgt.close()
    assert s["up"]["received"] == len(sends) and unaccounted(s["up"]) == 0
    # exact, on the relay's own arrival times
    for direction, idx, t, outcome, _, _ in trace:
        assert (outcome == "outage") == (window[0] <= t < window[1]), (idx, t, outcome)
    assert s["up"]["dropped_outage"] == sum(1 for x in trace if x[3] == "outage") > 20
    assert got == {x[1] for x in trace if x[3] == "sent"}
    # and as the sender sees it: datagram i reached the relay between its send and the next send
    bounds = [(t, sends[k + 1][1] if k + 1 < len(sends) else math.inf) for k, (_, t) in enumerate(sends)]
    inside = {i for (i, _), (a, b) in zip(sends, bounds) if window[0] <= a and b < window[1]}
    outside = {i for (i, _), (a, b) in zip(sends, bounds) if b < window[0] or a >= window[1]}
    assert len(inside) > 20 and len(outside) > 40
    assert not (inside & got) and outside <= got


def test_outage_in_one_direction_only():
    cli, tgt = udp(), udp()
    with Relay((LOCAL, 0), tgt.getsockname(), "down.outage=0-1000") as r:
        for d in frames(20):
            cli.sendto(d, r.address)
        got = read_n(tgt, 20)
        for d, _ in got:
            tgt.sendto(d, r.target_side_address)  # replies
        assert r.wait_received("down", 20)
        s = r.stop()
    cli.close(), tgt.close()
    assert s["up"]["forwarded"] == 20 and s["down"]["dropped_outage"] == 20 and s["down"]["forwarded"] == 0


def test_forced_outage_switch():
    cli, tgt = udp(), udp()
    with Relay((LOCAL, 0), tgt.getsockname(), "", trace=100) as r:
        data = frames(30)
        for i, d in enumerate(data):
            if i in (10, 20):
                r.force_outage(i == 10, "up")
            cli.sendto(d, r.address)
            assert r.wait_received("up", i + 1)
        got = {index_of(d) for d, _ in read_n(tgt, 20)}
        s = r.stop()
    cli.close(), tgt.close()
    assert got == set(range(10)) | set(range(20, 30)) and s["up"]["dropped_outage"] == 10
    assert unaccounted(s["up"]) == 0


def test_duplication_and_reordering_counts_and_order():
    cli, tgt = udp(), udp()
    n = 3000
    with Relay((LOCAL, 0), tgt.getsockname(), "dup=0.1,reorder=0.1,reorder_k=2,reorder_max_ms=50,seed=21",
               trace=n + 10) as r:
        got = pump(r, cli, tgt, frames(n), batch=100, idle=False)
        trace = r.trace()
        s = r.stop()
    cli.close(), tgt.close()
    up = s["up"]
    order = [index_of(d) for d, _, _ in got]
    held = [x[1] for x in trace if x[3] == "held"]
    dups = {x[1] for x in trace if len(x[4]) == 2}
    assert unaccounted(up) == 0 and up["forwarded"] == n + up["duplicated"] == len(order)
    assert up["duplicated"] == len(dups) and abs(up["duplicated"] - 300) < 60
    assert up["reordered"] + up["reorder_expired"] == len(held) and abs(len(held) - 300) < 60
    assert up["reorder_expired"] <= 3  # only holds at the very end lack two successors
    counts = {i: order.count(i) for i in set(order)}
    assert {i for i, c in counts.items() if c == 2} == dups and set(counts) == set(range(n))
    # a held datagram comes out after the next two datagrams that were not held themselves
    heldset = set(held)
    last_pos = {i: p for p, i in enumerate(order)}
    first_pos = {}
    for p, i in enumerate(order):
        first_pos.setdefault(i, p)
    checked = 0
    for i in held:
        succ = [j for j in range(i + 1, n) if j not in heldset][:2]
        if len(succ) == 2:
            assert last_pos[i] > first_pos[succ[1]], (i, succ)
            checked += 1
    assert checked >= len(held) - 3
    print(f"\ndup/reorder over {n}: duplicated {up['duplicated']}, reordered {up['reordered']}, "
          f"expired {up['reorder_expired']}")


@pytest.mark.parametrize("nbytes", [1, 3])
def test_corrupted_datagrams_are_rejected_by_pymavlink_and_counted(nbytes):
    cli, tgt = udp(), udp()
    n = 2000
    with Relay((LOCAL, 0), tgt.getsockname(), f"corrupt=0.05,corrupt_bytes={nbytes},seed=9", trace=n) as r:
        got = pump(r, cli, tgt, frames(n), batch=200)
        corrupted = {x[1] for x in r.trace() if x[5]}
        s = r.stop()
    cli.close(), tgt.close()
    originals = frames(n)
    assert len(got) == n and s["up"]["corrupted"] == len(corrupted) and 60 < len(corrupted) < 140
    intact = 0
    for d, _, _ in got:
        msgs = parse_datagram(d)
        if classify(msgs) == "valid":
            att = [m for m in msgs if m.get_type() == "ATTITUDE"]
            assert len(att) == 1 and bytes(att[0].get_msgbuf()) == originals[att[0].time_boot_ms]
            intact += 1
    # every corrupted datagram decodes to no known message (CRC, framing or an unknown id); the rest decode
    assert intact == n - s["up"]["corrupted"]


def test_relay_survives_any_datagram_and_replies_go_to_the_last_sender():
    cli1, cli2, tgt = udp(), udp(), udp()
    odd = [b"", b"\xfd", b"\xfe" * 300, bytes(range(256)) * 4, b"\x00" * 65507]
    with Relay((LOCAL, 0), tgt.getsockname(), "up.corrupt=0.5,up.dup=0.5,seed=4") as r:
        for d in odd:
            cli1.sendto(d, r.address)
        assert r.wait_received("up", len(odd)) and r.wait_idle()
        fwd = r.stats()["up"]["forwarded"]
        got = read_n(tgt, fwd)
        cli2.sendto(b"second client", r.address)
        while tgt.recv(65535) != b"second client":
            pass
        tgt.sendto(b"reply", r.target_side_address)
        assert cli2.recvfrom(100)[0] == b"reply"
        s = r.stop()
    assert len(got) == fwd and s["errors"] == 0 and unaccounted(s["up"]) == 0 and unaccounted(s["down"]) == 0
    for sk in (cli1, cli2, tgt):
        sk.close()


def test_bounded_queue_and_stop_accounting():
    cli, tgt = udp(), udp()
    r = Relay((LOCAL, 0), tgt.getsockname(), "delay_ms=5000,queue_max=10")
    r.start()
    for d in frames(50):
        cli.sendto(d, r.address)
    assert r.wait_received("up", 50)
    mid = r.stats()["up"]
    s = r.stop()
    assert r.stop() == s  # idempotent
    cli.close(), tgt.close()
    assert mid["pending"] == 10 and mid["dropped_queue"] == 40
    assert s["up"]["dropped_stop"] == 10 and s["up"]["pending"] == 0 and unaccounted(s["up"]) == 0


def test_learned_target_for_a_udpout_peer_and_port_in_use():
    cli, tgt = udp(), udp()
    hold = udp()
    with pytest.raises(PortInUseError):
        Relay(hold.getsockname(), tgt.getsockname())
    hold.close()
    with Relay((LOCAL, 0), None, "", target_bind=(LOCAL, 0)) as r:
        cli.sendto(b"early", r.address)  # no target known yet: counted, not sent
        assert r.wait_until(lambda s: s["up"]["dropped_no_peer"] == 1, 2.0)
        tgt.sendto(b"hello from target", r.target_side_address)  # the target speaks first (udpout:)
        assert r.wait_received("down", 1)
        cli.sendto(b"to target", r.address)
        assert tgt.recvfrom(100)[0] == b"to target"
        s = r.stop()
    cli.close(), tgt.close()
    assert s["down"]["forwarded"] == 1 and s["up"]["forwarded"] == 1 and unaccounted(s["up"]) == 0


def test_cli_runs_and_reports_json_and_rejects_bad_spec(tmp_path):
    bad = subprocess.run([sys.executable, str(ROOT / "tools/link_faults.py"), "--listen", "0", "--target",
                          "127.0.0.1:9", "--faults", "loss=2"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "link_faults: error: --faults: loss = '2': expected a number in [0, 1]"]
    tgt = udp()
    probe = udp()
    port = probe.getsockname()[1]
    probe.close()
    out = tmp_path / "stats.json"
    proc = subprocess.Popen([sys.executable, str(ROOT / "tools/link_faults.py"), "--listen", str(port),
                             "--target", "%s:%d" % tgt.getsockname(), "--faults", "up.loss=0.5,seed=2",
                             "--duration", "2", "--stats-every", "0", "--json", str(out)],
                            stderr=subprocess.PIPE, text=True)
    try:
        assert "listening on" in proc.stderr.readline()
        cli = udp()
        for d in frames(100):
            cli.sendto(d, (LOCAL, port))
        tgt.settimeout(1.0)
        n = 0
        try:
            while True:
                tgt.recv(65535)
                n += 1
        except socket.timeout:
            pass
        proc.wait(timeout=30)
    finally:
        proc.kill()
    stats = json.loads(out.read_text())
    assert proc.returncode == 0 and stats["spec"] == "up.loss=0.5,seed=2"
    assert stats["up"]["received"] == 100 and stats["up"]["forwarded"] == n
    assert stats["unaccounted"] == {"up": 0, "down": 0}
    cli.close(), tgt.close()
