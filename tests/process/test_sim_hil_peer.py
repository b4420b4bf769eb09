"""The ``sitl-sim`` process's HIL peer is pinned and its work is bounded: a scripted autopilot, a
stranger and a flood over loopback UDP (docs/architecture.md, "HIL trust").

Criteria:
- a stranger that sends HEARTBEATs as (system 1, component 1) and answers every HIL_SENSOR gets
  nothing at all while the real autopilot answers; the real one's lockstep is not disturbed
  (every reply advances time by exactly one exchange, no wall gap near the autopilot's 0.5 s
  link-loss time); only after the real one has been silent >= 1 s does a heartbeat take over
  (a restarted autopilot is followed), and the old one's replies then change nothing;
- 64 KB datagrams of ~3000 tiny frames at 100 per second (about 300 000 frames a second) do not
  stall lockstep: simulated time keeps advancing and the simulator's heartbeat keeps coming at
  >= 1 Hz of wall time, and the frames beyond the per-poll budget are dropped unparsed (counted);
- MAV_CMD_USER_1 beyond the cap of pending changes is DENIED with a STATUSTEXT reason.
"""

from __future__ import annotations

import math
import socket
import time

from integration.harness import EXIT_BOUND_S
from pymavlink.dialects.v20 import common as mavlink2
from test_sim_process import STATE_IDS, FakeAutopilot, Peer, peers, sim  # noqa: F401 (fixtures)

from simulator.mavlink.link import MAX_MESSAGES_PER_POLL
from simulator.session import MAX_PENDING_CHANGES
from sitl_common.sim_commands import MAV_CMD_SCHEDULE_SIM_CHANGE

HOST = "127.0.0.1"


class Stranger(FakeAutopilot):
    """Claims to be the autopilot: heartbeats as (1, 1), answers any state with zero controls."""

    def __init__(self, port):
        super().__init__(port)
        self.got: list = []
        self._next_hb = 0.0

    def tick(self, now: float) -> None:
        if now >= self._next_hb:
            self._next_hb = now + 0.1  # 10 Hz
            self.heartbeat()
        while True:
            try:
                data = self.sock.recv(65536)
            except (TimeoutError, BlockingIOError):
                return
            for m in self.mav.parse_buffer(data) or []:
                if m.get_msgId() < 0:
                    continue
                self.got.append((now, m))
                if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_HIL_SENSOR:
                    self.reply(m.time_usec, u=0.0)

    def hil_sensors(self) -> list:
        return [(t, m) for t, m in self.got if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_HIL_SENSOR]


def exchange_for(ap: FakeAutopilot, odom, duration_s: float, each=None):
    """Answer every state for ``duration_s`` of wall time, calling ``each(now)`` between exchanges;
    returns (the last ODOMETRY, wall times of the states, simulator heartbeat wall times)."""
    arrivals, heartbeats = [time.monotonic()], []
    end = time.monotonic() + duration_s
    while time.monotonic() < end:
        ap.reply(odom.time_usec)
        while True:
            now = time.monotonic()
            if each is not None:
                each(now)
            m = ap.next(0.005)
            if m is None:
                assert time.monotonic() - arrivals[-1] < 5.0, "the simulator stopped sending"
                continue
            if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
                heartbeats.append(now)
            if m.get_msgId() == STATE_IDS[0] and m.time_usec != odom.time_usec:
                assert m.time_usec == odom.time_usec + 4000  # exactly one exchange per reply
                odom = m
                arrivals.append(now)
                break
    return odom, arrivals, heartbeats


def test_a_stranger_claiming_to_be_the_autopilot_gets_nothing_while_it_is_alive(sim, peers):  # noqa: F811 (the fixtures)
    port, _ = sim("--speed", "max")
    ap = peers(FakeAutopilot, port)
    odom, _ = ap.connect()
    stranger = peers(Stranger, port)
    stranger.sock.setblocking(False)
    t0 = odom.time_usec
    odom, arrivals, _ = exchange_for(ap, odom, 3.0, stranger.tick)
    assert odom.time_usec - t0 >= 100 * 4000  # lockstep went on (>= 100 exchanges)
    assert max(b - a for a, b in zip(arrivals, arrivals[1:])) < 0.25  # no stall, no lost link
    assert stranger.got == [], [m.get_type() for _, m in stranger.got[:5]]  # no HIL stream, nothing at all

    # The real autopilot falls silent (killed): the stranger's heartbeat is followed, but only after 1 s.
    silent_from = time.monotonic()
    while not stranger.hil_sensors() and time.monotonic() < silent_from + 10.0:
        stranger.tick(time.monotonic())
        time.sleep(0.005)
    first = stranger.hil_sensors()[0]
    assert first[0] - silent_from >= 1.0 and first[1].time_usec == odom.time_usec
    # Now the old autopilot is the stranger: it gets nothing more, and its replies are dropped.
    ap.collect(0.2)  # what was sent to it before the switch (re-sends while it was silent)
    for _ in range(20):
        ap.reply(odom.time_usec)
        stranger.tick(time.monotonic())
        time.sleep(0.01)
    assert not [m for m in ap.collect(0.2) if m.get_msgId() in STATE_IDS]


def _flood_datagram(component: int, n_frames: int) -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=component)
    frames = []
    for _ in range(n_frames):
        frames.append(mav.heartbeat_encode(6, 8, 0, 0, 0).pack(mav))
        mav.seq = (mav.seq + 1) & 0xFF
    return b"".join(frames)


def test_64kb_multi_frame_floods_do_not_stall_lockstep(sim, peers):  # noqa: F811 (the fixtures)
    port, proc = sim("--speed", "max")
    ap = peers(FakeAutopilot, port)
    odom, _ = ap.connect()
    # ~3000 frames of 21 bytes per 64 KB datagram: hijack attempts (component 1) and a tool's (191)
    floods = [_flood_datagram(1, 3100), _flood_datagram(191, 3100)]
    assert all(60_000 < len(d) <= 65_507 for d in floods)
    flooder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    flooder.bind((HOST, 0))
    flooder.setblocking(False)
    sent = [0]
    next_send = [time.monotonic()]

    def flood(now):
        while now >= next_send[0]:  # 100 datagrams per wall second
            next_send[0] += 0.01
            try:
                flooder.sendto(floods[sent[0] % 2], (HOST, port))
                sent[0] += 1
            except OSError:  # a full buffer: best effort
                pass

    try:
        t0 = odom.time_usec
        odom, arrivals, heartbeats = exchange_for(ap, odom, 4.0, flood)
    finally:
        flooder.close()
    assert sent[0] >= 300
    assert odom.time_usec - t0 >= 100 * 4000, "lockstep stalled under the flood"
    assert max(b - a for a, b in zip(arrivals, arrivals[1:])) < 1.0
    assert len(heartbeats) >= 3 and max(b - a for a, b in zip(heartbeats, heartbeats[1:])) < 1.5
    # The tool's frames beyond the budget were dropped unparsed; the simulator says so at exit.
    proc.send_signal(2)
    proc.wait(EXIT_BOUND_S)
    err = proc.stderr.read().decode()
    strangers = int(err.split(" strangers' frames")[0].rsplit(" ", 1)[-1])
    assert strangers > 0, err  # the component-1 frames that were looked at
    assert strangers <= MAX_MESSAGES_PER_POLL * (sent[0] // 2 + 1), err  # a budget's worth of each datagram


def test_schedule_beyond_the_cap_is_denied_with_a_reason(sim, peers):  # noqa: F811 (the fixtures)
    port, _ = sim("--speed", "max", "--paused")
    tool = peers(Peer, port, 190)
    tool.wait_up()

    texts = []

    def schedule(k):
        tool.send(
            mavlink2.MAVLink_command_long_message(
                1, 25, MAV_CMD_SCHEDULE_SIM_CHANGE, 0, 0.0, 4.0 + 0.001 * k, 100.0 + k, math.nan, 0, 0, 0
            )
        )

        def ack(m):
            if m.get_msgId() == mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
                texts.append(m.text)
            return m.get_msgId() == mavlink2.MAVLINK_MSG_ID_COMMAND_ACK

        return tool.wait_for(ack).result

    assert all(schedule(k) == mavlink2.MAV_RESULT_ACCEPTED for k in range(MAX_PENDING_CHANGES)), texts
    assert schedule(MAX_PENDING_CHANGES) == mavlink2.MAV_RESULT_DENIED
    assert f"{MAX_PENDING_CHANGES} changes already pending" in "".join(texts), texts
