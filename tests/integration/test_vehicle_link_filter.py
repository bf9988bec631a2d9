"""The vehicle link's kernel filter (issue 12, defect 1): with one peer (``LNK_MAX_PEERS`` = 1) the daemon's
vehicle socket is connected to the flight controller it learned, so datagrams from anyone else never reach the
daemon (they are refused by the kernel, counted in /proc/net/snmp's Udp NoPorts), writes go to the flight
controller only, and the filter goes when the flight controller has been silent for the peer timeout or the
identity changes, so that a rebooted flight controller on a new port is learned again. Real sockets on
127.0.0.1; time is passed in, not waited for."""

from __future__ import annotations

import select
import socket
import sys
import time

import pytest

from usv_mav.mavlink.link import Link, UdpPeers, free_udp_port, mavlink as M

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="connect(AF_UNSPEC) via libc: Linux")


def heartbeat(sysid: int, compid: int, seq: int = 0) -> bytes:
    mav = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq % 256
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4, 3).pack(mav)


def sender(ip: str = "127.0.0.1") -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind((ip, 0))
    s.setblocking(False)
    return s


def no_ports() -> int:
    with open("/proc/net/snmp") as f:
        rows = [line.split() for line in f if line.startswith("Udp:")]
    return int(rows[1][rows[0].index("NoPorts")])


def poll_until(link: Link, n: int) -> list:
    """Poll until ``n`` messages came (each datagram here is on loopback, delivered within sendto)."""
    out: list = []
    deadline = time.monotonic() + 5.0
    while len(out) < n and time.monotonic() < deadline:
        select.select([link.fd], [], [], 0.05)
        out += link.poll(100)
    return out


def test_a_sole_peer_connects_the_socket_so_the_kernel_refuses_everyone_else():
    port = free_udp_port()
    link = Link(f"udpin:127.0.0.1:{port}", 191, 191, "vehicle", accept=(1, 1), max_peers=1, peer_timeout_s=3.0)
    fc, junk, fc2 = sender(), sender("127.0.0.2"), sender("127.0.0.3")
    try:
        udp: UdpPeers = link.udp
        assert udp.can_connect and udp.connected is None
        # Before the flight controller is known, a stranger's valid frame from another system is decoded and dropped.
        junk.sendto(heartbeat(7, 1), ("127.0.0.1", port))
        fc.sendto(heartbeat(1, 1), ("127.0.0.1", port))
        got = poll_until(link, 1)
        assert [m.get_srcSystem() for m in got] == [1]
        assert udp.unlearned == 1 and udp.connected == fc.getsockname() and udp.connects == 1
        # Learned: 200 frames from a stranger, even with the flight controller's identity, are refused by the
        # kernel. The flight controller's next frame is the first thing in the socket: nothing was queued ahead.
        before = no_ports()
        for i in range(200):
            junk.sendto(heartbeat(1, 1, i), ("127.0.0.1", port))
        fc.sendto(heartbeat(1, 1, 1), ("127.0.0.1", port))
        got = poll_until(link, 1)
        assert len(got) == 1 and got[0].get_seq() == 1
        assert udp.foreign == 0 and udp.unlearned == 1  # the daemon never read a junk datagram
        assert no_ports() - before >= 200  # the kernel refused them (a machine-wide counter: at least ours)
        assert not select.select([link.fd], [], [], 0.0)[0]
        # Writes go to the flight controller alone.
        link.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3))
        assert select.select([fc], [], [], 2.0)[0] and len(fc.recv(512)) > 0
        assert not select.select([junk], [], [], 0.0)[0]
        # Still heard within the peer timeout: the filter stays.
        udp.expire(time.monotonic() + 1.0)
        assert udp.connected == fc.getsockname()
        # The flight controller silent past the timeout (it rebooted onto a new port): the filter goes and the
        # new port is learned, and filtered for, with the first valid frame.
        udp.expire(time.monotonic() + 3.5)
        assert udp.connected is None and udp.peers == {}
        fc2.sendto(heartbeat(1, 1, 2), ("127.0.0.1", port))
        got = poll_until(link, 1)
        assert len(got) == 1 and udp.connected == fc2.getsockname() and udp.connects == 2
        # A new identity (SYSID of the flight controller changed live) forgets the peer and its filter.
        udp.set_accept((2, 1), 1, 3.0)
        assert udp.connected is None and udp.peers == {}
        junk.sendto(heartbeat(2, 1), ("127.0.0.1", port))
        got = poll_until(link, 1)
        assert len(got) == 1 and udp.connected == junk.getsockname()
    finally:
        for s in (fc, junk, fc2):
            s.close()
        link.close()


def test_several_peers_are_never_filtered_by_the_kernel():
    """A link that keeps more than one peer (a ground-station port) cannot connect: every peer is heard."""
    port = free_udp_port()
    link = Link(f"udpin:127.0.0.1:{port}", 191, 191, "gcs", accept=None, max_peers=2, peer_timeout_s=3.0)
    a, b = sender(), sender("127.0.0.2")
    try:
        a.sendto(heartbeat(255, 190), ("127.0.0.1", port))
        b.sendto(heartbeat(254, 190), ("127.0.0.1", port))
        got = poll_until(link, 2)
        assert sorted(m.get_srcSystem() for m in got) == [254, 255]
        assert link.udp.connected is None and len(link.udp.peers) == 2
    finally:
        a.close()
        b.close()
        link.close()
