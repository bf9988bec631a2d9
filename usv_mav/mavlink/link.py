"""One MAVLink 2 endpoint given by a pymavlink URL, with bounded polling and an optional telemetry log.

Shared by the autopilot service and the simulated vehicle. pymavlink's ``mavutil.mavlink_connection`` opens
the transport (``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``, ``tcpin:HOST:PORT`` or a
serial device ``/dev/ttyACM0[,BAUD]``); messages are encoded and decoded with the MAVLink 2 ``ardupilotmega``
dialect (a superset of ``common``). Received bytes are parsed straight from the transport
(``MAVLink.parse_buffer``) instead of through ``mavfile.recv_msg``, which keeps the per-message cost low and
lets one poll handle at most a given number of messages.

UDP links (``udpin:``, ``udpout:``) use :class:`UdpPeers` instead of pymavlink's ``mavudp``, which remembers
every sender for ever and writes every packet to all of them (20,000 one-datagram senders to the daemon's
vehicle port made every rudder command 20,000 ``sendto`` calls: issue 12). A sender becomes a peer only by a
datagram holding a well-formed known message from the expected system/component (``accept``), the peers are
bounded (``max_peers``) and forgotten after ``peer_timeout_s`` of silence, writes go to the peers only (or to
the ``udpout:`` destination), and while the peer table is full a datagram from any other address is dropped
unparsed and counted (``foreign``): it costs one ``recvfrom``. With a single peer (the vehicle link's
``LNK_MAX_PEERS`` = 1, its default) the socket is ``connect``-ed to it once learned, so that the kernel itself
refuses datagrams from any other address (``udp(7)``: a connected socket receives from its peer only): junk
then never wakes the daemon nor waits in its socket queue ahead of the flight controller's ATTITUDE. The
association is dissolved (``connect(2)`` with ``AF_UNSPEC``) when the peer falls silent for ``peer_timeout_s``
or the identity changes, and the next valid sender is learned as before.

The ``.tlog`` written by :class:`Tlog` is the format QGroundControl, MAVProxy and pymavlink's
``mavlogdump.py`` read: each packet preceded by its wall-clock time as a big-endian 64-bit count of
microseconds since 1970. It holds both directions: what this endpoint received and what it sent.
"""

from __future__ import annotations

import ctypes
import errno
import ipaddress
import os
import platform
import random
import signal
import socket
import struct
import sys
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")  # pymavlink picks the wire protocol at import time

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from ..common.errors import PortInUseError, UsageError, UsvError  # noqa: E402
from ..common.libc import load_libc  # noqa: E402
from ..common.netaddr import parse_url  # noqa: E402

UDP_MAX = 65535
FOREIGN_PER_POLL = 4096  # datagrams from non-peers dropped (unparsed) in one poll at most, besides the budget
RCVBUF_BYTES = 1 << 20   # a burst of junk must not make the kernel drop the flight controller's datagrams
# Linux's SO_TIMESTAMPNS in the generic numbering (alpha, mips, parisc and sparc number it otherwise, and Python
# does not name it): the kernel's arrival time of each datagram, so that a measured latency includes the time a
# datagram waited in the socket queue behind others.
_SO_TIMESTAMPNS = 35 if sys.platform.startswith("linux") and not platform.machine().startswith(
    ("mips", "sparc", "parisc", "alpha")) else None
_TIMESPEC = struct.Struct("@qq")
# struct sockaddr with sa_family = AF_UNSPEC: connect(2) with it dissolves a UDP socket's association. Python's
# socket.connect cannot pass it, so libc's connect is called directly (Linux and the BSDs; elsewhere the socket
# is never connected and junk costs a recvfrom each, as before).
_UNSPEC_ADDR = struct.pack("@H14x", socket.AF_UNSPEC)


def _libc_connect():
    libc = load_libc()
    fn = getattr(libc, "connect", None) if libc is not None else None
    if fn is None:
        return None
    fn.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
    fn.restype = ctypes.c_int
    return fn


_LIBC_CONNECT = _libc_connect() if sys.platform.startswith("linux") else None


def disconnect_udp(sock: socket.socket) -> bool:
    """Dissolve a UDP socket's peer association (connect(2) to AF_UNSPEC); False where that is unavailable."""
    if _LIBC_CONNECT is None:
        return False
    return _LIBC_CONNECT(sock.fileno(), _UNSPEC_ADDR, len(_UNSPEC_ADDR)) == 0


def bind_udp(sock: socket.socket, host: str, port: int, what: str) -> None:
    """Bind ``sock`` to ``host:port`` without SO_REUSEADDR (with it, Linux lets a second listener share a port
    silently): a taken port is PortInUseError, any other failure one UsageError line."""
    try:
        sock.bind((host, port))
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise PortInUseError(f"{what}: UDP port {port} on {host} is already in use (another usv-autopilot, "
                                 f"sim-vehicle or ground station?); choose another port") from None
        raise UsageError(f"{what}: cannot bind UDP {host}:{port}: {exc.strerror or exc}") from None


def check_udp_free(host: str, port: int, what: str) -> None:
    """Raise PortInUseError when ``host:port`` cannot be bound (pymavlink binds with SO_REUSEADDR, which on
    Linux lets a second listener share a port silently; this probe binds without it)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        bind_udp(s, host, port, what)
    finally:
        s.close()


# Ports handed out for listening sit below Linux's default ephemeral range (32768-60999): a port that bind(0)
# returns is one the kernel also gives to any process's next outgoing socket, so between "free now" and the
# listener's bind another SITL, test or ground station could take it. Drawn at random (os.urandom), so that
# processes started together do not walk the same sequence.
LISTEN_PORTS = (20000, 32000)


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port that is free now, drawn from LISTEN_PORTS (outside the ephemeral range)."""
    rng = random.Random(os.urandom(8))
    for _ in range(200):
        port = rng.randrange(*LISTEN_PORTS)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind((host, port))
            return port
        except OSError:
            continue
        finally:
            s.close()
    raise OSError(f"no free UDP port on {host} in {LISTEN_PORTS[0]}-{LISTEN_PORTS[1] - 1} after 200 tries")


class UdpPeers:
    """A UDP socket with a bounded set of peers learned from valid frames (issue 12; the module docstring).

    ``udpin``: listens on HOST:PORT; an address becomes a peer with a datagram holding a well-formed known
    message from ``accept`` = (sysid, compid) (0 = any; None: any sender), at most ``max_peers`` of them; a peer
    silent for ``peer_timeout_s`` makes room for another. ``udpout``: sends to HOST:PORT from an ephemeral
    port; with ``accept`` only that address is heard, without it anyone (as pymavlink's ``udpout``).
    ``write`` (what pymavlink's encoder calls) sends to the destination or the peers, never to anyone else.
    With ``max_peers`` = 1 the socket is connected to its one peer while it has it (the module docstring)."""

    def __init__(self, kind: str, host: str, port: int, what: str, accept: tuple[int, int] | None = None,
                 max_peers: int = 16, peer_timeout_s: float = 3.0) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if kind == "udpin":
                bind_udp(sock, host, port, what)
                self.fixed = None
            else:
                try:
                    ip = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0]
                except (OSError, UnicodeError) as exc:
                    raise UsageError(f"{what}: cannot resolve {host!r}: {getattr(exc, 'strerror', None) or exc}"
                                     ) from None
                bind_udp(sock, "127.0.0.1" if ipaddress.ip_address(ip).is_loopback else "0.0.0.0", 0, what)
                self.fixed = (ip, port)
        except BaseException:
            sock.close()
            raise
        sock.setblocking(False)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
        except OSError:
            pass
        self._stamped = False
        if _SO_TIMESTAMPNS is not None:
            try:
                sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self._stamped = True
            except OSError:
                pass
        self._cmsg = socket.CMSG_SPACE(_TIMESPEC.size)
        self.sock = sock
        self.fd = sock.fileno()
        self.kind = kind
        self.accept = accept
        self.max_peers = max_peers
        self.peer_timeout_s = peer_timeout_s
        self.peers: dict[tuple[str, int], float] = {}  # address -> monotonic time of its last valid frame
        self.learned = 0     # addresses that became peers
        self.foreign = 0     # datagrams dropped unparsed: from a non-peer while no new peer could be taken
        self.unlearned = 0   # datagrams from a new address without a valid frame from ``accept``: dropped
        self.send_errors = 0
        self.arrival_ns: int | None = None  # the kernel's arrival time (time.time_ns() clock) of the last read
        # udpin only: connect to a sole peer, if the association can be dissolved again (probed on the fresh,
        # unconnected socket, where it is a no-op)
        self.can_connect = kind == "udpin" and disconnect_udp(sock)
        self.connected: tuple[str, int] | None = None  # the peer the kernel filters for, while connected
        self.connects = 0

    def set_accept(self, accept: tuple[int, int] | None, max_peers: int, peer_timeout_s: float) -> None:
        """New identity or bounds (live parameters): a changed identity forgets the peers."""
        if accept != self.accept:
            self.peers.clear()
        self.accept, self.max_peers, self.peer_timeout_s = accept, max_peers, peer_timeout_s
        if self.connected is not None and (self.connected not in self.peers or max_peers != 1):
            self._disconnect()

    def _disconnect(self) -> None:
        if disconnect_udp(self.sock):
            self.connected = None

    def is_peer(self, addr: tuple[str, int]) -> bool:
        return addr == self.fixed or addr in self.peers

    def room(self, now: float) -> bool:
        """Whether a new address may become a peer now (silent peers are forgotten first)."""
        if self.fixed is not None:
            return False
        if len(self.peers) >= self.max_peers:
            self.expire(now)
        return len(self.peers) < self.max_peers

    def expire(self, now: float) -> None:
        """Forget the peers silent for ``peer_timeout_s``; the kernel filter goes with its peer. The owner calls
        this periodically too: a connected socket stays quiet when its peer is gone, so no read would."""
        for a in [a for a, t in self.peers.items() if now - t > self.peer_timeout_s]:
            del self.peers[a]
        if self.connected is not None and self.connected not in self.peers:
            self._disconnect()

    def hears_anyone(self) -> bool:
        """udpout without an identity: messages from any address are handed over (pymavlink's udpout)."""
        return self.fixed is not None and self.accept is None

    def wants(self, msgs) -> bool:
        """Whether these decoded messages hold one from the accepted identity."""
        if self.accept is None:
            return bool(msgs)
        want_sys, want_comp = self.accept
        return any((not want_sys or m.get_srcSystem() == want_sys) and
                   (not want_comp or m.get_srcComponent() == want_comp) for m in msgs)

    def heard(self, addr: tuple[str, int], now: float) -> None:
        """A valid frame from ``addr``: a peer (new or refreshed)."""
        if addr == self.fixed:
            return
        if addr not in self.peers:
            self.learned += 1
        self.peers[addr] = now
        if self.can_connect and self.connected is None and self.max_peers == 1 and len(self.peers) == 1:
            try:
                self.sock.connect(addr)
                self.connected = addr
                self.connects += 1
            except OSError:
                pass

    def read(self):
        """One datagram: (data, address), or None when nothing is waiting; sets ``arrival_ns``."""
        try:
            if self._stamped:
                data, anc, _flags, addr = self.sock.recvmsg(UDP_MAX, self._cmsg)
                self.arrival_ns = None
                for level, typ, blob in anc:
                    if level == socket.SOL_SOCKET and typ == _SO_TIMESTAMPNS and len(blob) >= _TIMESPEC.size:
                        sec, nsec = _TIMESPEC.unpack_from(blob)
                        self.arrival_ns = sec * 1_000_000_000 + nsec
            else:
                data, addr = self.sock.recvfrom(UDP_MAX)
                self.arrival_ns = None
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            return None
        return data, (addr[0], addr[1])

    def write(self, buf) -> None:
        dests = [self.fixed] if self.fixed is not None else list(self.peers)
        for d in dests:
            try:
                self.sock.sendto(buf, d)
            except OSError:
                self.send_errors += 1

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass

    def stats(self) -> dict:
        return {"peers": [list(a) for a in ([self.fixed] if self.fixed else []) + list(self.peers)],
                "learned_peers": self.learned, "foreign_datagrams": self.foreign,
                "unlearned_datagrams": self.unlearned, "send_errors": self.send_errors,
                "arrival_timestamps": self._stamped,
                "kernel_filter": list(self.connected) if self.connected else None, "connects": self.connects}


class Tlog:
    """Append-only telemetry log: [uint64 big-endian usec since epoch][MAVLink packet] per message."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb", buffering=1 << 16)
        self._pack = struct.Struct(">Q").pack

    def write(self, packet: bytes) -> None:
        self._f.write(self._pack(int(time.time() * 1e6)) + packet)

    def close(self) -> None:
        try:
            self._f.flush()
            self._f.close()
        except OSError:
            pass


class Link:
    """A MAVLink 2 endpoint: ``poll(budget)`` returns decoded messages, ``send(msg)`` encodes and writes.

    On UDP (:class:`UdpPeers`), ``accept`` = (sysid, compid) is who may become a peer (0 = any; None: any
    sender), ``max_peers`` and ``peer_timeout_s`` bound the peers; each returned message carries
    ``_arrival_ns``, the kernel's arrival time of its datagram (None where the platform gives none)."""

    def __init__(self, url: str, sysid: int, compid: int, what: str = "endpoint", tlog: Tlog | None = None,
                 accept: tuple[int, int] | None = None, max_peers: int = 16, peer_timeout_s: float = 3.0) -> None:
        kind, host, port = parse_url(url, what)
        self.url = url
        self.kind = kind
        self.udp: UdpPeers | None = None
        try:
            if kind in ("udpin", "udpout"):
                self.udp = self.conn = UdpPeers(kind, host, port, f"{what} = {url!r}", accept, max_peers,
                                                peer_timeout_s)
            elif kind == "serial":
                self.conn = mavutil.mavlink_connection(host, baud=port, source_system=sysid, source_component=compid)
            else:
                self.conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=compid)
        except UsvError:
            raise
        except (OSError, ValueError) as exc:  # serial port missing, host not resolvable, TCP refused
            raise UsageError(f"{what} = {url!r}: cannot open: {getattr(exc, 'strerror', None) or exc}") from None
        except Exception as exc:  # pyserial's SerialException is not an OSError
            raise UsageError(f"{what} = {url!r}: cannot open: {exc}") from None
        # Our own MAVLink 2 codec, whatever dialect/protocol mavutil was imported with.
        self.mav = mavlink.MAVLink(self.conn, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.conn.mav = self.mav
        self.fd = self.conn.fd
        self.tlog = tlog
        self.sent: dict[str, int] = {}
        self.received: dict[str, int] = {}
        self.bad = 0
        self.unknown = 0
        self.rejected = 0  # datagrams (or reads) that held no known, well-formed message
        self._datagrams = kind in ("udpin", "udpout")
        self._out: list[bytes] = []
        self._out_len = 0
        self.last_rx_mono: float | None = None

    def _decode(self, data: bytes) -> list:
        """Every frame pymavlink finds in ``data`` (BAD_DATA and UNKNOWN_<id> included)."""
        mav = self.mav
        if self._datagrams:  # each UDP datagram on its own: a truncated one must not eat the next
            mav.buf, mav.buf_index, mav.have_prefix_error = bytearray(), 0, False
            mav.expected_length = mavlink.HEADER_LEN_V1 + 2
        try:
            msgs = mav.parse_buffer(data) or []
        except Exception:  # pymavlink raising on hostile bytes: count it, never stop the loop
            msgs = []
        return msgs

    def _account(self, msgs, out: list, arrival_ns: int | None) -> None:
        """Count ``msgs`` (one datagram or read) and append the known, well-formed ones to ``out``."""
        known = 0
        for m in msgs:
            t = m.get_type()
            if t == "BAD_DATA":
                self.bad += 1
                continue
            if t.startswith("UNKNOWN_"):
                self.unknown += 1  # valid framing, unknown id: pymavlink skips CRC/signature checks on these
                continue
            known += 1
            self.received[t] = self.received.get(t, 0) + 1
            if self.tlog is not None:
                self.tlog.write(bytes(m.get_msgbuf()))
            m._arrival_ns = arrival_ns
            out.append(m)
        if not known and (self._datagrams or msgs):
            self.rejected += 1

    def poll(self, budget: int) -> list:
        """Read what is available now and decode at most about ``budget`` messages (never blocks).

        On UDP, a datagram from a non-peer while no new peer can be taken costs no decoding and no budget
        (at most FOREIGN_PER_POLL of them per poll); one from a new address that holds no valid frame from
        the accepted identity is decoded, dropped and counted (``UdpPeers.unlearned``)."""
        if self.udp is not None:
            return self._poll_udp(budget)
        out: list = []
        recv = self.conn.recv
        for _ in range(budget):
            try:
                data = recv(512)
            except OSError:
                break
            if not data:
                break
            self._account(self._decode(data), out, None)
        if out:
            self.last_rx_mono = time.monotonic()
        return out

    def _poll_udp(self, budget: int) -> list:
        udp = self.udp
        out: list = []
        now = time.monotonic()
        room = udp.room(now)
        anyone = udp.hears_anyone()
        taken = foreign = 0
        while taken < budget:
            got = udp.read()
            if got is None:
                break
            data, addr = got
            peer = udp.is_peer(addr)
            if not (peer or room or anyone):
                udp.foreign += 1
                foreign += 1
                if foreign >= FOREIGN_PER_POLL:
                    break
                continue
            taken += 1
            msgs = self._decode(data)
            if not peer and not anyone:
                if not udp.wants([m for m in msgs if _is_known(m)]):
                    udp.unlearned += 1
                    continue
                udp.heard(addr, now)
                room = udp.room(now)
            elif peer and udp.fixed is None and udp.wants([m for m in msgs if _is_known(m)]):
                udp.heard(addr, now)
            self._account(msgs, out, udp.arrival_ns)
        if out:
            self.last_rx_mono = now
        return out

    def send(self, msg) -> None:
        self.mav.send(msg)
        t = msg.get_type()
        self.sent[t] = self.sent.get(t, 0) + 1
        if self.tlog is not None:
            self.tlog.write(bytes(msg.get_msgbuf()))

    def queue(self, msg) -> None:
        """Encode now, write with the next ``flush``: several MAVLink packets in one datagram, as ArduPilot and
        mavlink-router send them (each packet is still a complete MAVLink frame; any parser splits them)."""
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self._out.append(buf)
        self._out_len += len(buf)
        t = msg.get_type()
        self.sent[t] = self.sent.get(t, 0) + 1
        if self.tlog is not None:
            self.tlog.write(bytes(buf))
        if self._out_len >= 1200:  # stay under a typical network MTU
            self.flush()

    def flush(self) -> None:
        if self._out:
            data = b"".join(self._out)
            self._out.clear()
            self._out_len = 0
            self.conn.write(data)

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:
            pass


class CommandPacer:
    """At most ``rate_hz`` commands per second of the vehicle's time (ATTITUDE.time_boot_ms), whatever the
    ATTITUDE rate: a token bucket holding ``burst`` commands, so the jitter of a 50 Hz stream at a 50 Hz cap
    loses none (issue 12: ATTITUDE at 500 Hz made 500 DO_SET_SERVO a second). Time passed in."""

    def __init__(self, burst: float = 2.0) -> None:
        self.burst = burst
        self.tokens = burst
        self.last_s: float | None = None
        self.held = 0  # commands not sent because the cap was reached

    def allow(self, t_s: float, rate_hz: float) -> bool:
        last = self.last_s
        self.last_s = t_s
        if last is None or t_s < last:  # the first, or the vehicle's time restarted
            self.tokens = self.burst
        else:
            self.tokens = min(self.burst, self.tokens + (t_s - last) * rate_hz)
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        self.held += 1
        return False


def _is_known(m) -> bool:
    t = m.get_type()
    return t != "BAD_DATA" and not t.startswith("UNKNOWN_")


class Warner:
    """One line per kind of problem on stderr, at most every ``every_s`` seconds (bad MAVLink input must not
    flood the log, nor stop the loop)."""

    def __init__(self, prog: str, every_s: float = 5.0) -> None:
        self.prog = prog
        self.every_s = every_s
        self._last: dict[str, float] = {}
        self.counts: dict[str, int] = {}

    def __call__(self, key: str, line: str) -> None:
        self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self.every_s:
            self._last[key] = now
            n = self.counts[key]
            more = f" ({n} so far)" if n > 1 else ""
            print(f"{self.prog}: warning: {line}{more}", file=sys.stderr, flush=True)


STOP_SIGNALS = ("SIGTERM", "SIGINT", "SIGHUP", "SIGQUIT")  # a dropped SSH session is SIGHUP; Ctrl-\\ SIGQUIT


def install_stop_handlers(owner) -> int:
    """SIGTERM, SIGINT, SIGHUP and SIGQUIT set ``owner.stop_requested`` (the loop then ends and the shutdown
    releases the rudder and writes the stats, the tlog and the signing state); returns the read end of a
    wake-up pipe that a ``select`` loop watches, so the signal interrupts the wait at once (shared by the
    service and the boat)."""
    r, w = os.pipe()
    os.set_blocking(r, False)
    os.set_blocking(w, False)
    signal.set_wakeup_fd(w)

    def handler(signum, frame):
        owner.stop_requested = True

    for name in STOP_SIGNALS:
        if hasattr(signal, name):  # SIGHUP and SIGQUIT are POSIX only
            signal.signal(getattr(signal, name), handler)
    return r


def read_control_fds(ready, watch_fds, wake_r: int | None) -> bool:
    """Service the non-MAVLink descriptors a ``select`` returned: a watched pipe at EOF (the parent went away)
    means stop; the signal wake-up pipe is drained. Returns True when the loop must stop."""
    stop = False
    for fd in ready:
        if fd in watch_fds:
            try:
                if not os.read(fd, 4096):
                    stop = True
            except OSError:
                stop = True
        elif fd == wake_r:
            try:
                os.read(fd, 512)
            except OSError:
                pass
    return stop
