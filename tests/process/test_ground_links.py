"""Trust on the autopilot's ground links, in-process node over loopback UDP (the loop driven by
hand, the wall clock injected): pinned ground-station peers, replies to the asker only, the
per-poll frame budget, per-link SET_MESSAGE_INTERVAL, MAVLink 2 signing with SETUP_SIGNING, and
the GCS-loss failsafe counting only GCS peers.

Criteria are what each station receives (telemetry rates, replies, STATUSTEXTs) and what the
vehicle does (parameters, armed state, flight state), never timings."""

from __future__ import annotations

import os
import socket
import stat
import time

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.core import Autopilot  # noqa: E402
from autopilot.laws.types import VehicleState  # noqa: E402
from autopilot.mavlink.ground_link import (  # noqa: E402
    FRAMES_BURST,
    FRAMES_PER_DATAGRAM,
    FRAMES_PER_S,
    STRANGER_FRAMES_BURST,
)
from autopilot.mavlink.node import AutopilotNode  # noqa: E402
from autopilot.mavlink.position_target import FRAME_LOCAL_NED, SetpointFields, decode_setpoint  # noqa: E402
from autopilot.mavlink.signing import GroundSigning  # noqa: E402
from autopilot.mavlink.transport import Link  # noqa: E402
from autopilot.param_table import make_param_store  # noqa: E402
from autopilot.vehicle.commander import FlightState  # noqa: E402
from sitl_common import signing as sg  # noqa: E402
from sitl_common.token_bucket import TokenBucket  # noqa: E402
from sitl_common.vehicle_config import load_vehicle  # noqa: E402

VEHICLE = load_vehicle()
PERIOD_US = 4000  # 250 Hz
KEY = bytes(range(100, 132))
GCS, ONBOARD = mavlink2.MAV_TYPE_GCS, mavlink2.MAV_TYPE_ONBOARD_CONTROLLER
LPN = "LOCAL_POSITION_NED"


def _udp() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


class Station:
    """A ground station (or a stranger) on its own UDP socket, talking to one ground link."""

    def __init__(self, rig, link: str = "gcs", sock=None, key=None, system=255, component=190):
        self.rig = rig
        self.sock = sock or _udp()
        self.target = rig.link(link).address
        self.mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = sg.timestamp_of_unix_us(rig.unix_us())
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.inbox: list = []
        self.datagrams: list[bytes] = []
        rig.stations.append(self)

    @property
    def addr(self):
        return self.sock.getsockname()

    def send(self, msg) -> bytes:
        buf = bytes(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        self.sock.sendto(buf, self.target)
        return buf

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.target)

    def heartbeat(self, mav_type=GCS) -> bytes:
        return self.send(self.mav.heartbeat_encode(mav_type, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4))

    def drain(self) -> None:
        while True:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                return
            self.datagrams.append(data)
            self.inbox.extend(m for m in (self.parser.parse_buffer(data) or []) if m.get_msgId() >= 0)

    def take(self, kind=None) -> list:
        self.drain()
        out = [m for m in self.inbox if kind is None or m.get_type() == kind]
        self.inbox = [m for m in self.inbox if not (kind is None or m.get_type() == kind)]
        return out

    def texts(self) -> list[str]:
        return [m.text for m in self.take("STATUSTEXT")]


class Rig:
    """Autopilot + node; the GCS and API links' default destinations are ``gcs`` and ``api``."""

    def __init__(self, signing_key_file=None, key=None, gcs_dest=None):
        self.wall_s = 0.0
        self.epoch_us = time.time_ns() // 1000  # the injected wall clock starts at the real one
        self.stations: list[Station] = []
        self.ap = Autopilot(VEHICLE, make_param_store(), rate_hz=250.0, warm_up=False)
        self.ap.commander.set_sim_link(True)
        self.sim_peer = _udp()
        self.gcs_sock, self.api_sock = _udp(), _udp()
        sim = Link("sim", ("127.0.0.1", 0), self.sim_peer.getsockname(), gcs_side=False)
        gcs = Link("gcs", ("127.0.0.1", 0), gcs_dest or self.gcs_sock.getsockname(), gcs_side=True)
        api = Link("api", ("127.0.0.1", 0), self.api_sock.getsockname(), gcs_side=True)
        signing = None
        if signing_key_file is not None or key is not None:
            signing = GroundSigning(signing_key_file, self.unix_us, key=key)
        self.node = AutopilotNode(self.ap, sim, [gcs, api], self.unix_us, lambda: self.wall_s, signing=signing)
        self.t_us = 0

    def unix_us(self) -> int:
        return self.epoch_us + int(self.wall_s * 1e6)

    def link(self, name):
        return {lk.name: lk for lk in self.node.gcs_links}[name]

    def state(self, z=0.0):
        return VehicleState(
            self.t_us * 1e-6, np.array([0.0, 0.0, z]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3)
        )

    def run(self, seconds: float, heartbeats=(), z=0.0) -> None:
        """Lockstep exchanges at the control rate for ``seconds`` (wall clock advancing as fast),
        reading the ground links every step; ``heartbeats`` (stations, with their MAV type) send
        one per wall second."""
        steps = int(round(seconds * 1e6 / PERIOD_US))
        for k in range(steps):
            if k % 250 == 0:
                for st, mav_type in heartbeats:
                    st.heartbeat(mav_type)
            self.ap.hil_sensor(self.t_us, self.state(z), self.wall_s)
            self.node.send_telemetry(self.ap.now_s)
            self.poll()
            self.t_us += PERIOD_US
            self.wall_s += PERIOD_US * 1e-6
            if k % 5 == 4:
                for st in self.stations:
                    st.drain()

    def poll(self, rounds: int = 50) -> None:
        for _ in range(rounds):
            if not self.node.poll_gcs() and not self.node.ground_pending():
                break
        self.node.housekeeping()

    def close(self):
        self.node.close()
        for s in [self.sim_peer, self.gcs_sock, self.api_sock] + [st.sock for st in self.stations]:
            s.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def param_set(st: Station, name: str, value: float):
    return st.send(st.mav.param_set_encode(1, 1, name.encode(), value, mavlink2.MAV_PARAM_TYPE_REAL32))


def command(st: Station, cmd: int, *p):
    p = list(p) + [0.0] * (7 - len(p))
    return st.send(st.mav.command_long_encode(1, 1, cmd, 0, *p))


# ---------------------------------------------------------------------- peers (no key)
def test_a_strangers_heartbeats_and_requests_do_not_redirect_the_ground_stations_telemetry(rig):
    gcs = Station(rig, sock=rig.gcs_sock)  # listens where the GCS link sends by default
    rig.run(1.0, heartbeats=[(gcs, GCS)])
    before = len(gcs.take(LPN))
    stranger = Station(rig, system=42, component=1)
    n_steps = 250
    for k in range(n_steps):  # 10 Hz heartbeats and a request every 0.1 s, 1 s of wall time
        if k % 25 == 0:
            stranger.heartbeat()
            stranger.send(stranger.mav.param_request_read_encode(1, 1, b"PAP_KV", -1))
        rig.run(PERIOD_US * 1e-6, heartbeats=[(gcs, GCS)] if k == 0 else ())
    during = len(gcs.take(LPN))
    assert abs(before - 50) <= 1 and abs(during - 50) <= 1, (before, during)
    # the stranger heartbeats, so it is a peer too: it gets the telemetry and its own answers
    assert abs(len(stranger.take(LPN)) - 50) <= 2
    assert len(stranger.take("PARAM_VALUE")) == 10
    assert not gcs.take("PARAM_VALUE")  # answers go to the asker only
    assert any("new peer 42/1" in t for t in gcs.texts())


def test_a_requester_that_never_heartbeats_gets_its_answers_and_no_telemetry(rig):
    gcs = Station(rig, sock=rig.gcs_sock)
    tool = Station(rig)
    rig.run(0.2, heartbeats=[(gcs, GCS)])
    tool.send(tool.mav.param_request_read_encode(1, 1, b"PAP_KV", -1))
    command(tool, mavlink2.MAV_CMD_REQUEST_MESSAGE, mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    rig.run(0.5)
    assert [m.param_id for m in tool.take("PARAM_VALUE")] == ["PAP_KV"]
    assert [m.result for m in tool.take("COMMAND_ACK")] == [mavlink2.MAV_RESULT_ACCEPTED]
    assert len(tool.take("AUTOPILOT_VERSION")) == 1 and not tool.take(LPN)
    assert not gcs.take("PARAM_VALUE") and not gcs.take("COMMAND_ACK") and gcs.take(LPN)


def test_without_a_key_a_ninth_peer_displaces_the_least_recently_heard_and_silent_peers_expire(rig):
    first = Station(rig, sock=rig.gcs_sock)  # at the link's default destination: keeps its slot
    others = [Station(rig) for _ in range(7)]  # 7 more fill the table
    rig.run(0.5, heartbeats=[(first, GCS)] + [(st, GCS) for st in others])
    for st in others:
        assert st.take(LPN), "a peer gets the telemetry"
    assert len(rig.link("gcs").peers) == 8
    rig.run(0.1, heartbeats=[(st, GCS) for st in others[1:]])  # others[0] is now heard least recently
    newcomer = Station(rig)
    rig.run(0.5, heartbeats=[(newcomer, GCS)])
    assert newcomer.take(LPN) and len(rig.link("gcs").peers) == 8
    for st in others:
        st.take()
    rig.run(0.2)
    assert not others[0].take(LPN) and all(st.take(LPN) for st in others[1:]) and first.take(LPN)
    texts = first.texts()
    assert sum("new peer" in t for t in texts) == 9 and any("displaced" in t for t in texts), texts
    # only `first` keeps heartbeating: after 10 s of silence the others are forgotten
    rig.run(11.0, heartbeats=[(first, GCS)])
    gone = first.texts()
    assert sum(" gone" in t for t in gone) == 7, gone
    for st in others + [newcomer]:
        st.take()
    rig.run(0.5, heartbeats=[(first, GCS)])
    assert all(not st.take(LPN) for st in others + [newcomer]) and first.take(LPN)


def test_with_a_key_a_ninth_peer_is_refused_and_told_why(keyed):
    first = Station(keyed, sock=keyed.gcs_sock, key=KEY)
    others = [Station(keyed, key=KEY, system=200 + i) for i in range(8)]  # 7 fill the table, the 9th is refused
    keyed.run(0.5, heartbeats=[(first, GCS)] + [(st, GCS) for st in others])
    for st in others[:7]:
        assert st.take(LPN), "a peer gets the telemetry"
    assert not others[7].take(LPN) and len(keyed.link("gcs").peers) == 8
    assert any("link full" in t and "refused" in t for t in others[7].texts())
    texts = first.texts()
    assert sum("new peer" in t for t in texts) == 8 and any("link full" in t for t in texts), texts
    keyed.run(11.0, heartbeats=[(first, GCS)])  # the others fall silent and expire
    keyed.run(0.5, heartbeats=[(first, GCS), (others[7], GCS)])
    assert others[7].take(LPN)  # and a new one may join again


def test_the_frame_budget_spreads_a_datagram_over_polls_and_drops_frames_beyond_the_cap(rig):
    gcs = Station(rig, sock=rig.gcs_sock)
    rig.run(0.1)
    ping = gcs.mav.ping_encode(123, 0, 0, 0)
    one = bytes(ping.pack(gcs.mav))
    big = one * (65000 // len(one))  # thousands of frames in one datagram
    gcs.send_raw(big)
    assert rig.node.poll_gcs() == 16 and rig.node.ground_pending()
    polls = 1
    while rig.node.ground_pending():
        assert rig.node.poll_gcs() <= 16
        polls += 1
    assert polls == FRAMES_PER_DATAGRAM // 16
    assert len(gcs.take("PING")) == FRAMES_PER_DATAGRAM  # the rest of the datagram: dropped unparsed
    assert rig.link("gcs").over_budget == 1
    garbage = bytes([0xFD, 3]) * 20000  # 40 kB of false starts: bad segments count as frames
    rig.wall_s += 1.0  # the allowance refills
    dropped0 = rig.node.dropped
    gcs.send_raw(garbage)
    assert rig.node.poll_gcs() == 0 and rig.node.ground_pending()
    assert rig.node.dropped - dropped0 == 16


def test_a_link_reads_at_most_its_allowance_per_wall_second(rig):
    gcs = Station(rig, sock=rig.gcs_sock)
    rig.run(0.1)
    rate, burst = FRAMES_PER_S / 20, FRAMES_BURST / 20  # smaller: the socket buffer holds the test's burst
    rig.link("gcs")._allowance = TokenBucket(rate, burst)
    rig.wall_s += 1.0
    ping = gcs.mav.ping_encode(123, 0, 0, 0)
    ten = bytes(ping.pack(gcs.mav)) * 10
    n = int(burst) + 40
    for _ in range(n // 10):  # ten frames per datagram, at one wall instant
        gcs.send_raw(ten)

    def poll_all() -> int:
        total = 0
        for _ in range(1000):  # bounded
            got = rig.node.poll_gcs()
            total += got
            if not got and not rig.node.ground_pending():
                return total
        return total

    assert poll_all() == int(burst) and not rig.link("gcs").ready(rig.wall_s)
    assert rig.link("gcs").wait_s(rig.wall_s) > 0.0
    rig.wall_s += 40 / rate  # refilled by 40 frames' worth
    assert poll_all() == 40


def test_strangers_share_a_small_allowance_peers_do_not(rig):
    stranger = Station(rig)  # neither a peer nor the default destination
    rig.run(0.1)
    rig.wall_s += 1.0
    ping = stranger.mav.ping_encode(123, 0, 0, 0)
    ten = bytes(ping.pack(stranger.mav)) * 10
    n_datagrams = int(STRANGER_FRAMES_BURST) // 10 + 10
    for _ in range(n_datagrams):
        stranger.send_raw(ten)
    read = sum(rig.node.poll_gcs() for _ in range(200))
    assert read == int(STRANGER_FRAMES_BURST) and rig.link("gcs").stats["shed"] == 10
    assert len(stranger.take("PING")) == read
    # a heartbeat makes it a peer: the link's own allowance from then on
    rig.wall_s += 1.0
    stranger.heartbeat(GCS)
    rig.poll()
    for _ in range(n_datagrams):
        stranger.send_raw(ten)
    assert sum(rig.node.poll_gcs() for _ in range(200)) == 10 * n_datagrams


def test_set_message_interval_is_per_link_with_a_floor(rig):
    gcs = Station(rig, sock=rig.gcs_sock)
    api = Station(rig, link="api", sock=rig.api_sock)
    command(api, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink2.MAVLINK_MSG_ID_ATTITUDE, -1)  # off on the API link
    command(gcs, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink2.MAVLINK_MSG_ID_ATTITUDE, 1.0)  # 1 MHz asked
    rig.run(0.1)
    api.take()
    gcs.take()
    rig.run(1.0)
    assert not api.take("ATTITUDE") and abs(len(api.take(LPN)) - 50) <= 1
    assert abs(len(gcs.take("ATTITUDE")) - 250) <= 1  # clamped to one per control step
    rig.run(0.01)
    command(gcs, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink2.MAVLINK_MSG_ID_ATTITUDE, 1.0)
    rig.run(0.02)
    assert [m.result for m in gcs.take("COMMAND_ACK")] == [mavlink2.MAV_RESULT_ACCEPTED]
    assert any("limited" in t for t in gcs.texts())


# ---------------------------------------------------------------------- signing
@pytest.fixture
def keyed():
    r = Rig(key=KEY)
    yield r
    r.close()


def test_with_a_key_only_signed_frames_act_and_strangers_are_reported_at_most_every_10_s(keyed):
    rig = keyed
    gcs = Station(rig, sock=rig.gcs_sock, key=KEY)
    stranger = Station(rig, system=255, component=190)  # unsigned, claiming the GCS's identity
    forger = Station(rig, key=bytes(32), system=255, component=190)  # a wrong key
    rig.run(0.5, heartbeats=[(gcs, GCS), (stranger, GCS)])
    param_set(gcs, "PAP_KV", 1.6)
    rig.run(0.1)
    assert rig.ap.params["PAP_KV"] == pytest.approx(1.6)
    gcs.take()
    for k in range(100):  # 2 s of attempts at 50 Hz
        param_set(stranger if k % 2 else forger, "PAP_KV", 0.5)
        rig.run(0.02)
    assert rig.ap.params["PAP_KV"] == pytest.approx(1.6)
    stats = rig.node.security_stats()
    assert stats["rejected_unsigned"] == 50 and stats["rejected_bad_signature"] == 50
    assert stats["unsigned_accepted"] >= 1 and stats["peers"] == 1  # the unsigned heartbeat: no peer
    reports = [t for t in gcs.texts() if t.startswith("signing: rejected")]
    assert len(reports) == 2, reports  # one per sender address in the 2 s
    assert not stranger.datagrams and not forger.datagrams  # strangers get nothing at all
    rig.run(10.0, heartbeats=[(gcs, GCS)])
    gcs.take()
    param_set(stranger, "PAP_KV", 0.5)
    rig.run(0.02)
    assert len([t for t in gcs.texts() if t.startswith("signing: rejected")]) == 1  # 10 s later: again


def test_with_a_key_everything_sent_is_signed_and_a_replay_or_forged_timestamp_changes_nothing(keyed):
    rig = keyed
    gcs = Station(rig, sock=rig.gcs_sock, key=KEY)
    rig.run(0.3, heartbeats=[(gcs, GCS)])
    gcs.drain()
    check = sg.StreamVerifier(KEY)
    gcs.datagrams.clear()
    rig.run(0.3)
    gcs.drain()
    frames = [m.get_msgbuf() for d in gcs.datagrams for m in (mavlink2.MAVLink(None).parse_buffer(d) or [])]
    assert len(frames) > 20 and all(check.verify(f, sg.timestamp_of_unix_us(rig.unix_us())) == sg.OK for f in frames)
    genuine = param_set(gcs, "PAP_KV", 1.7)
    rig.run(0.05)
    param_set(gcs, "PAP_KV", 1.5)
    rig.run(0.05)
    stranger = Station(rig)
    stranger.send_raw(genuine)  # a replay of a genuine frame: old timestamp
    forged = genuine[:-12] + (sg.frame_timestamp(genuine) + 10**6).to_bytes(6, "little") + genuine[-6:]
    stranger.send_raw(forged)  # a fresher timestamp: the signature no longer matches
    huge = genuine[:-12] + sg.MAX_TIMESTAMP.to_bytes(6, "little") + genuine[-6:]
    stranger.send_raw(huge)  # ... and one that would block the stream if it were committed
    rig.run(0.05)
    assert rig.ap.params["PAP_KV"] == pytest.approx(1.5)
    stats = rig.node.security_stats()
    assert stats["rejected_replay"] == 1 and stats["rejected_bad_signature"] == 2
    param_set(gcs, "PAP_KV", 1.55)  # the genuine stream goes on
    rig.run(0.05)
    assert rig.ap.params["PAP_KV"] == pytest.approx(1.55)


def test_setup_signing_trust_on_first_use_then_only_signed_and_never_armed(tmp_path):
    path = tmp_path / "autopilot.key"
    rig = Rig(signing_key_file=path)
    try:
        gcs = Station(rig, sock=rig.gcs_sock)
        rig.run(0.2, heartbeats=[(gcs, GCS)])
        gcs.send(gcs.mav.setup_signing_encode(1, 1, list(KEY), sg.timestamp_of_unix_us(rig.unix_us())))
        rig.run(0.05)
        assert sg.load_key(path) == KEY and stat.S_IMODE(os.stat(path).st_mode) == 0o600
        assert any("trust on first use" in t for t in gcs.texts())
        param_set(gcs, "PAP_KV", 0.9)  # still unsigned: rejected now
        rig.run(0.05)
        assert rig.ap.params["PAP_KV"] == pytest.approx(1.5)
        signed = Station(rig, key=KEY)
        rig.run(0.2, heartbeats=[(signed, GCS)])
        param_set(signed, "PAP_KV", 0.9)
        rig.run(0.05)
        assert rig.ap.params["PAP_KV"] == pytest.approx(0.9)
        # a change: signed, and not while armed
        assert rig.ap.commander.arm(rig.ap.now_s, rig.wall_s, rig.state()).accepted
        new_key = bytes(range(32))
        signed.take()
        signed.send(signed.mav.setup_signing_encode(1, 1, list(new_key), sg.timestamp_of_unix_us(rig.unix_us())))
        rig.run(0.05)
        assert sg.load_key(path) == KEY and any("while armed" in t for t in signed.texts())
        gcs.send(gcs.mav.setup_signing_encode(1, 1, list(new_key), 0))  # unsigned: rejected, not answered
        rig.run(0.05)
        assert sg.load_key(path) == KEY and rig.node.security_stats()["setup_signing_refused"] == 2
        assert rig.ap.commander.disarm(rig.ap.now_s, rig.state(), force=True).accepted
        signed.send(signed.mav.setup_signing_encode(1, 1, list(new_key), sg.timestamp_of_unix_us(rig.unix_us())))
        rig.run(0.05)
        assert sg.load_key(path) == new_key and rig.node.signing.key == new_key
    finally:
        rig.close()


def test_setup_signing_without_a_key_file_is_refused_with_the_reason(rig):
    gcs = Station(rig, sock=rig.gcs_sock)
    rig.run(0.1, heartbeats=[(gcs, GCS)])
    gcs.send(gcs.mav.setup_signing_encode(1, 1, list(KEY), 0))
    rig.run(0.05)
    assert "SETUP_SIGNING refused: no --signing-key FILE" in gcs.texts()
    assert not rig.node.signing.active


# ---------------------------------------------------------------------- GCS-loss failsafe
def test_gcs_loss_failsafe_counts_only_signed_gcs_heartbeats_of_peers(keyed):
    rig = keyed
    rig.ap.params.set("COM_DL_LOSS_T", 2.0)
    gcs = Station(rig, sock=rig.gcs_sock, key=KEY)
    companion = Station(rig, link="api", key=KEY, system=1, component=191)  # signed, not a GCS
    stranger = Station(rig, system=255, component=190)  # a GCS, unsigned
    c = rig.ap.commander
    rig.run(0.5, heartbeats=[(gcs, GCS)])
    # fly: armed, hovering at 2.5 m, in OFFBOARD on a live setpoint stream
    assert c.arm(rig.ap.now_s, rig.wall_s, rig.state()).accepted
    assert c.takeoff(rig.ap.now_s, rig.state(), 2.5).accepted
    rig.run(6.0, heartbeats=[(gcs, GCS)], z=-2.5)  # the climb's path ends, then HOLD
    assert c.state is FlightState.HOLD

    def setpoint():
        sp = decode_setpoint(SetpointFields(0, FRAME_LOCAL_NED, 2552, 0.0, 0.0, -2.5))  # LOCAL_NED: no pose needed
        c.on_setpoint(sp, rig.ap.now_s, rig.wall_s, rig.state(-2.5))

    setpoint()
    rig.run(0.1, z=-2.5)
    setpoint()
    assert c.start_offboard(rig.ap.now_s, rig.wall_s, rig.state(-2.5)).accepted
    beats = [(gcs, GCS), (companion, ONBOARD), (stranger, GCS)]
    for _ in range(30):  # 3 s, everyone heartbeating
        setpoint()
        rig.run(0.1, heartbeats=beats, z=-2.5)
        c.check_links(rig.ap.now_s, rig.wall_s)
    assert c.state is FlightState.OFFBOARD
    for _ in range(30):  # 3 s: the GCS silent, the others heartbeating
        setpoint()
        rig.run(0.1, heartbeats=beats[1:], z=-2.5)
        c.check_links(rig.ap.now_s, rig.wall_s)
    assert c.state is FlightState.HOLD
    assert any("GCS link lost" in text for _, text in c.pop_events()) or any("GCS link lost" in t for t in gcs.texts())


# ---------------------------------------------------------------------- the ground tools' side
def test_sitl_gcs_link_with_a_key_hears_logs_and_answers_only_signed_senders(tmp_path):
    from gcs_tools.link import GcsLink, TlogSink

    link = GcsLink.open("udpin:127.0.0.1:0", signing_key=KEY)
    rig = Rig(key=KEY, gcs_dest=link.conn.port.getsockname())
    stranger = _udp()
    try:
        link.tlog = TlogSink(tmp_path / "gcs.tlog")
        fake = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)  # claims to be the vehicle, unsigned
        for _ in range(100):  # (fewer than a socket buffer holds)
            stranger.sendto(bytes(fake.heartbeat_encode(2, 12, 0, 0, 4).pack(fake)), link.conn.port.getsockname())
        link.pump(0.2)
        assert link.get("HEARTBEAT") is None and not link.conn.clients
        assert link.signing_rejected[sg.UNSIGNED] == 100 and link.received == 0
        rig.run(0.5)  # the vehicle's signed telemetry
        assert link.wait_heartbeat(2.0).get_srcComponent() == 1
        assert link.conn.clients == {rig.link("gcs").address}  # only the vehicle is sent to
        link._send(link.mav.param_set_encode(1, 1, b"PAP_KV", 1.25, mavlink2.MAV_PARAM_TYPE_REAL32))
        rig.run(0.05)
        assert rig.ap.params["PAP_KV"] == pytest.approx(1.25)  # signed by the link, accepted
        with pytest.raises(BlockingIOError):
            stranger.recv(65536)  # the stranger got nothing
        link.close()
        raw = (tmp_path / "gcs.tlog").read_bytes()
        parser = mavlink2.MAVLink(None)
        frames = []
        i = 0
        while i < len(raw):  # 8-byte timestamp + frame, every frame signed by the vehicle
            frame_len = 12 + raw[i + 9] + (13 if raw[i + 10] & 1 else 0)
            frames.append(raw[i + 8 : i + 8 + frame_len])
            i += 8 + frame_len
        # every frame signed: the vehicle's, and ours (system 255); none of the stranger's
        systems = {parser.decode(bytearray(f)).get_srcSystem() for f in frames if f[2] & 1}
        assert frames and all(f[2] & 1 for f in frames) and systems == {1, 255}
        assert sum(parser.decode(bytearray(f)).get_srcSystem() == 1 for f in frames) == link.received
    finally:
        link.close()
        stranger.close()
        rig.close()


def test_sitl_gcs_link_tables_are_bounded_against_an_identity_spray():
    from gcs_tools.link import GcsLink
    from gcs_tools.link.tables import MAX_SOURCES
    from gcs_tools.link.transport import MAX_CLIENTS

    link = GcsLink.open("udpin:127.0.0.1:0")
    senders = [_udp() for _ in range(MAX_CLIENTS + 4)]
    try:
        target = link.conn.port.getsockname()
        for k in range(5000):
            mav = mavlink2.MAVLink(None, srcSystem=1 + k % 255, srcComponent=1 + k // 255)
            senders[k % len(senders)].sendto(bytes(mav.heartbeat_encode(2, 12, 0, 0, 4).pack(mav)), target)
            if k % 200 == 199:
                link.pump(0.0)
        link.pump(0.2)
        senders_kept = {key[1:] for key in link.latest}
        assert len(senders_kept) <= MAX_SOURCES + 2 and len(link.conn.clients) == MAX_CLIENTS
        garbage = _udp()
        garbage.sendto(b"\xfd" + bytes(40), target)
        link.pump(0.1)
        assert garbage.getsockname() not in link.conn.clients  # no valid frame: not a destination
        garbage.close()
    finally:
        link.close()
        for s_ in senders:
            s_.close()
