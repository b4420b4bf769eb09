"""The simulator's work for senders other than its pinned HIL peer is bounded in wall time
(simulator.mavlink.link: CLIENT_FRAMES_PER_S, PARAM_LISTS_PER_S): a flood is read and shed, not
parsed, so it cannot slow the exchange with the attacker's rate; the peer is never shed."""

from __future__ import annotations

import socket

from pymavlink.dialects.v20 import common as mavlink2

from simulator.mavlink.link import CLIENT_FRAMES_BURST, CLIENT_FRAMES_PER_S, PARAM_LISTS_BURST, SimLink
from simulator.session import create_session
from sitl_common.token_bucket import TokenBucket
from sitl_common.vehicle_config import load_vehicle


class _Sender:
    def __init__(self, system: int, component: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.5)
        self.mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)

    def send(self, msg, addr) -> None:
        self.sock.sendto(msg.pack(self.mav), addr)

    def received(self) -> int:
        self.sock.setblocking(False)
        n = 0
        while True:
            try:
                self.sock.recv(65536)
            except BlockingIOError:
                return n
            n += 1


def test_a_flood_is_shed_beyond_the_allowance_and_the_peer_never_is():
    session = create_session(load_vehicle())
    link = SimLink.bind("127.0.0.1", 0, session)
    burst = 20  # the mechanism at a burst that fits in the kernel's receive buffer many times
    link._client_frames = TokenBucket(CLIENT_FRAMES_PER_S, burst)
    autopilot, stranger = _Sender(1, 1), _Sender(42, 190)
    try:
        autopilot.send(mavlink2.MAVLink_heartbeat_message(2, 12, 0, 0, 0, 3), link.address)
        link.receive(1.0, 0.0)
        assert link.hil_peer == autopilot.sock.getsockname()
        n = burst + 50
        for _ in range(n):
            stranger.send(mavlink2.MAVLink_param_request_read_message(1, 25, b"SIM_MASS", -1), link.address)
        for _ in range(10):
            autopilot.send(mavlink2.MAVLink_heartbeat_message(2, 12, 0, 0, 0, 3), link.address)
        seen = link.stats["datagrams"] + n + 10
        for _ in range(4 * seen):  # bounded: a receive() handles at least one queued datagram
            if link.stats["datagrams"] >= seen:
                break
            link.receive(0.2, 0.0)  # one instant: no refill
        assert link.stats["datagrams"] == seen
        allowance = burst - 1  # the first heartbeat came before its sender was pinned
        assert stranger.received() == allowance  # every parsed read is answered, nothing more
        assert link.stats["shed"] == n - allowance
        assert link.stats["messages"] == 1 + allowance + 10  # the peer's all handled
        # a second later the allowance is back, at its rate
        stranger.send(mavlink2.MAVLink_param_request_read_message(1, 25, b"SIM_MASS", -1), link.address)
        link.receive(1.0, 1.0)
        assert link.stats["shed"] == n - allowance and stranger.sock.recv(65536)
        assert CLIENT_FRAMES_PER_S * 1.0 >= CLIENT_FRAMES_BURST  # a tool is never starved without a flood
    finally:
        link.close()


def test_parameter_lists_are_rate_limited():
    session = create_session(load_vehicle())
    link = SimLink.bind("127.0.0.1", 0, session)
    tool = _Sender(255, 190)
    try:
        k = int(PARAM_LISTS_BURST) + 3
        for _ in range(k):
            tool.send(mavlink2.MAVLink_param_request_list_message(1, 25), link.address)
        for _ in range(4 * k):  # bounded; one instant: no refill
            if link.stats["datagrams"] >= k:
                break
            link.receive(0.5, 0.0)
        assert tool.received() == PARAM_LISTS_BURST * len(session.params)
        assert link.stats["lists_refused"] == 3
    finally:
        link.close()
