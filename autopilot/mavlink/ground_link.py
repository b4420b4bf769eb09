"""A ground link of the autopilot (GCS or API): one UDP socket (:class:`Link`) plus who may use
it and how much work a poll may cost.

Destinations: every frame sent on the link goes to its configured default destination (so that
QGroundControl on 14550 and MAVSDK on 14540 get telemetry without sending first) and to each
peer (:mod:`autopilot.mavlink.peers`: an address that heartbeats to the link's local port;
with a signing key only signed heartbeats count), signed when a key is set
(:mod:`autopilot.mavlink.signing`). A stranger's message never redirects that telemetry:
today's answer-the-last-sender is gone. Replies to a request (COMMAND_ACK, PARAM_VALUE,
PING, the reasons' STATUSTEXT) go to the address that asked, through a :class:`ReplyTo`
handed to the handlers in place of the link, when the sender may ask at all (with a key: its
frame was signed).

Work per poll is counted in MAVLink frames, not datagrams (one 64 KB datagram can hold ~4000
frames): :meth:`GroundLink.receive` parses at most ``budget`` frames (or bad-frame segments) and
keeps the rest of a datagram for the next poll (:attr:`GroundLink.pending`), reading the next
datagram only when the current one is used up, so the socket buffer is the only queue. A
datagram's frames beyond :data:`FRAMES_PER_DATAGRAM` are dropped unparsed (counted in
``stats['over_budget']``), and a link reads at most :data:`FRAMES_PER_S` frames per wall second
(burst :data:`FRAMES_BURST`; reading a datagram costs one frame more per :data:`MTU_BYTES`, so
64 KB datagrams are read at ~45 per second): out of allowance it reads nothing
(:meth:`GroundLink.ready` is False and the loop leaves its socket out of ``select``), so the
kernel, not Python, drops a flood when the socket's buffer is full. Of that allowance, senders
that are neither a peer nor the default destination share :data:`STRANGER_FRAMES_PER_S`: beyond
it their datagrams are read and dropped unparsed (``stats['shed']``; the read still counts
against the link's allowance), so a stranger's requests cost little and get few answers. A
ground station's genuine traffic is far below either (heartbeats, commands, a mission or
parameter transfer one request per answer; a tool heartbeats first, and is a peer from then on).
"""

from __future__ import annotations

import collections
import math
import sys
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink import peers as peers_mod
from autopilot.mavlink.signing import UNSIGNED_ACCEPTED, GroundSigning
from autopilot.mavlink.telemetry import Streams
from autopilot.mavlink.transport import Link
from sitl_common import signing as sg
from sitl_common.datagram import new_parser, reset_parser
from sitl_common.token_bucket import TokenBucket

FRAMES_PER_DATAGRAM = 64  # frames parsed of one datagram (our own telemetry packs <= ~50)
FRAMES_PER_S = 10_000.0  # frames read per ground link per wall second (on average)
# at once: a genuine station's burst (2000 setpoints back to back) must be read as it comes, or
# the socket buffer (~200 KB by default) overflows; the strangers' share below bounds a flood
FRAMES_BURST = 5000.0
MTU_BYTES = 1500  # reading a datagram costs one more frame of allowance per this many bytes
STRANGER_FRAMES_PER_S = 200.0  # of those, from senders neither a peer nor the default destination
STRANGER_FRAMES_BURST = 200.0
MAX_REPLY_VIEWS = 32  # addresses with a ReplyTo kept (the parameter queue holds them)
_SEVERITY_INFO = mavlink2.MAV_SEVERITY_INFO
_SEVERITY_WARNING = mavlink2.MAV_SEVERITY_WARNING


class FrameReader:
    """pymavlink's parser, one datagram at a time, one frame per :meth:`next` (robust mode:
    malformed bytes become one counted bad segment each; a truncated frame dies with its
    datagram, never joining the next one)."""

    def __init__(self, system_id: int):
        self.mav = new_parser(system_id, 1)
        self.addr = None
        self.dropped = 0
        self.left = 0  # frames still allowed of the current datagram
        self.cut = 0  # datagrams whose frames beyond FRAMES_PER_DATAGRAM were dropped

    @property
    def pending(self) -> bool:
        return self.mav.buf_len() > 0

    def _reset(self) -> None:
        reset_parser(self.mav)

    def feed(self, data: bytes, addr) -> None:
        self._reset()
        self.mav.buf = bytearray(data)
        self.addr = addr
        self.left = FRAMES_PER_DATAGRAM

    def next(self):
        """The next valid message of the datagram, or None (a bad segment, or the end); after
        FRAMES_PER_DATAGRAM of them the rest of the datagram is dropped unparsed."""
        if self.left <= 0:
            if self.pending:
                self.cut += 1
                self._reset()
            return None
        self.left -= 1
        m = self._next()
        if self.left <= 0 and self.pending:
            self.cut += 1
            self._reset()
        return m

    def _next(self):
        p = self.mav
        try:
            m = p.parse_char(b"")
        except Exception:  # malformed bytes must never reach the loop: drop the rest
            self.dropped += 1
            self._reset()
            return None
        if m is None:
            if p.buf_len() > 0:  # a truncated frame
                self.dropped += 1
                self._reset()
            return None
        if m.get_msgId() < 0:  # BAD_DATA (bad CRC, prefix, length) or UNKNOWN
            self.dropped += 1
            return None
        return m


class ReplyTo:
    """The link as a handler sees it for one sender: :meth:`send` goes to ``addr`` only.
    ``is_peer``: the sender is one of the link's ground-station peers."""

    gcs_side = True

    def __init__(self, via: GroundLink, addr: tuple):
        self.via = via
        self.addr = addr
        self.is_peer = False

    @property
    def name(self) -> str:
        return self.via.name

    @property
    def streams(self) -> Streams:
        return self.via.streams

    def send(self, buf: bytes) -> None:
        self.via.send_to(buf, self.addr)


class GroundLink:
    """A ground link (module docstring).

    Args:
        transport: the socket (``gcs_side``); its ``default_peer`` is the default destination.
        link_id: the signing link id of frames sent here (0 GCS, 1 API).
        signing: the node's :class:`GroundSigning` (shared by the ground links).
        system_id: ours; announce: ``(text, severity, link)`` -> a STATUSTEXT (``link`` None:
            every ground link); armed: whether the vehicle is armed (SETUP_SIGNING).
        streams: this link's telemetry schedule (SET_MESSAGE_INTERVAL is per link).
    """

    gcs_side = True

    def __init__(
        self,
        transport: Link,
        link_id: int,
        signing: GroundSigning,
        system_id: int,
        announce: Callable,
        armed: Callable[[], bool],
        streams: Streams,
        max_peers: int = peers_mod.MAX_PEERS,
        peer_timeout_s: float = peers_mod.PEER_TIMEOUT_S,
    ):
        self.transport = transport
        self.name = transport.name
        self.sock = transport.sock
        self.default_peer = transport.default_peer
        self.link_id = int(link_id) & 0xFF
        self.signing = signing
        self.system_id = int(system_id)
        self.announce = announce
        self.armed = armed
        self.streams = streams
        self.peers = peers_mod.PeerTable(max_peers, peer_timeout_s)
        self._reader = FrameReader(system_id)
        self._views: collections.OrderedDict[tuple, ReplyTo] = collections.OrderedDict()
        self._destinations: tuple = (self.default_peer,)
        self._dest_version = 0
        self._allowance = TokenBucket(FRAMES_PER_S, FRAMES_BURST)
        self._strangers = TokenBucket(STRANGER_FRAMES_PER_S, STRANGER_FRAMES_BURST)
        self._stranger_datagram = False  # the datagram being parsed is a stranger's
        transport.stats.setdefault("shed", 0)

    # ------------------------------------------------------------------ the socket
    @property
    def stats(self) -> dict:
        return self.transport.stats

    @property
    def address(self) -> tuple:
        return self.transport.address

    @property
    def dropped(self) -> int:
        return self._reader.dropped + self.transport.dropped

    @property
    def pending(self) -> bool:
        """Frames of a datagram read earlier wait for the next poll."""
        return self._reader.pending

    @property
    def over_budget(self) -> int:
        """Datagrams whose frames beyond FRAMES_PER_DATAGRAM were dropped, and strangers'
        datagrams dropped unparsed beyond STRANGER_FRAMES_PER_S."""
        return self._reader.cut + self.transport.stats["shed"]

    def ready(self, wall_s: float) -> bool:
        """The link may read a frame now (its allowance of FRAMES_PER_S)."""
        return self._allowance.allows(wall_s)

    def wait_s(self, wall_s: float) -> float:
        """Wall seconds until the link may read again (0: now)."""
        return self._allowance.wait_s(wall_s)

    def fileno(self) -> int:
        return self.transport.fileno()

    def close(self) -> None:
        self.transport.close()

    # ------------------------------------------------------------------ sending
    def destinations(self) -> tuple:
        """The default destination and every peer, each once."""
        if self._dest_version != self.peers.version:
            self._dest_version = self.peers.version
            self._destinations = tuple(dict.fromkeys((self.default_peer, *self.peers.addresses())))
        return self._destinations

    def _sendto(self, data: bytes, addr) -> None:
        stats = self.transport.stats
        try:
            self.sock.sendto(data, addr)
            stats["tx"] += 1
        except OSError:  # nobody listening, buffer full: drop, never stall
            stats["send_errors"] += 1

    def send(self, buf: bytes) -> None:
        """Frames to every destination (signed once, when a key is set)."""
        data = self.signing.sign(buf, self.link_id)
        for addr in self.destinations():
            self._sendto(data, addr)

    def send_to(self, buf: bytes, addr) -> None:
        """Frames to one address (a reply)."""
        self._sendto(self.signing.sign(buf, self.link_id), addr)

    # ------------------------------------------------------------------ receiving
    def receive(self, budget: int, wall_s: float | None = None) -> list:
        """At most ``budget`` frames (bad segments count too) as [(message, sender address)];
        with ``wall_s`` also within the link's allowance (:meth:`ready`)."""
        out = []
        reader = self._reader
        allowance = self._allowance
        strangers = self._strangers
        for _ in range(max(0, int(budget))):
            if wall_s is not None and not allowance.allows(wall_s):
                break
            if not reader.pending:
                got = self.transport.recv(1)
                if not got:
                    break
                data, addr = got[0]
                if wall_s is not None:
                    allowance.spend(len(data) // MTU_BYTES)  # a big datagram's read is work too
                self._stranger_datagram = addr not in self.peers and addr != self.default_peer
                if wall_s is not None and self._stranger_datagram and not strangers.allows(wall_s):
                    self.transport.stats["shed"] += 1  # read, dropped unparsed
                    allowance.spend()
                    continue
                reader.feed(data, addr)
            msg = reader.next()
            if wall_s is not None:
                allowance.spend()
                if self._stranger_datagram:
                    strangers.spend()
            if msg is not None:
                out.append((msg, reader.addr))
        return out

    def expire(self, wall_s: float) -> None:
        for peer in self.peers.expire(wall_s):
            self.announce(f"{self.name} link: peer {peer.describe()} gone", _SEVERITY_INFO, None)

    def admit(self, msg, addr: tuple, wall_s: float) -> ReplyTo | None:
        """What one received message may do: the :class:`ReplyTo` to hand to the handlers, or
        None when it goes no further (rejected by signing, an unsigned HEARTBEAT or RADIO_STATUS
        accepted with a key, SETUP_SIGNING, which is handled here)."""
        mid = msg.get_msgId()
        signing = self.signing
        signed = False
        if signing.active:
            verdict = signing.check(msg.get_msgbuf(), mid)
            if verdict == UNSIGNED_ACCEPTED:
                return None
            if verdict != sg.OK:
                self._rejected(msg, addr, verdict, wall_s)
                if mid != mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING:
                    return None
            signed = verdict == sg.OK
        if mid == mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING:
            self._setup_signing(msg, addr, signed, signing.active, wall_s)
            return None
        if mid == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
            self._heartbeat(msg, addr, wall_s)
        view = self._view(addr)
        view.is_peer = addr in self.peers
        return view

    def _view(self, addr) -> ReplyTo:
        view = self._views.get(addr)
        if view is None:
            view = self._views[addr] = ReplyTo(self, addr)
            while len(self._views) > MAX_REPLY_VIEWS:
                self._views.popitem(last=False)
        else:
            self._views.move_to_end(addr)
        return view

    def _heartbeat(self, msg, addr, wall_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if src[0] == self.system_id and src[1] == 1:
            return  # our own heartbeat looped back: not a ground station
        self.expire(wall_s)
        keyless = not self.signing.active
        result = self.peers.heartbeat(addr, src[0], src[1], int(msg.type), wall_s, keyless, self.default_peer)
        if result == peers_mod.NEW:
            # (texts of at most 50 characters: one STATUSTEXT, shown whole by every client)
            self.announce(f"{self.name} link: new peer {src[0]}/{src[1]} {addr[0]}:{addr[1]}", _SEVERITY_INFO, None)
            gone = self.peers.evicted
            if gone is not None:
                self.announce(f"{self.name} link: peer {gone.describe()} displaced", _SEVERITY_INFO, None)
        elif result == peers_mod.FULL and self.signing.report(addr, wall_s) is not None:
            self.announce(f"{self.name} link full: refused {addr[0]}:{addr[1]}", _SEVERITY_WARNING, None)
            # the refused tool hears why, not only the operator (it gets no telemetry to say so)
            n = len(self.peers)
            self.announce(f"{self.name} link full ({n} peers): you are refused", _SEVERITY_WARNING, self._view(addr))

    def _rejected(self, msg, addr, verdict: str, wall_s: float) -> None:
        n = self.signing.report(addr, wall_s)
        if n is not None:
            self.announce(
                f"signing: rejected {addr[0]}:{addr[1]} ({verdict}, {n} so far): {msg.get_type()} "
                f"from {msg.get_srcSystem()}/{msg.get_srcComponent()} on the {self.name} link",
                _SEVERITY_WARNING,
                None,
            )

    def _setup_signing(self, msg, addr, signed: bool, was_active: bool, wall_s: float = -math.inf) -> None:
        if msg.target_system not in (0, self.system_id):
            return  # not for us (and never forwarded)
        self.expire(wall_s)
        accepted, text = self.signing.setup(msg, signed, self.armed(), from_peer=addr in self.peers, wall_s=wall_s)
        if accepted:
            self.announce(text, mavlink2.MAV_SEVERITY_NOTICE, None)
            if not was_active:  # trust on first use: who it was, for the operator and the log
                sender = f"signing: first key from {addr[0]}:{addr[1]}"
                self.announce(sender, mavlink2.MAV_SEVERITY_NOTICE, None)
                print(f"sitl-autopilot: {sender} on the {self.name} link", file=sys.stderr, flush=True)
        elif signed or not was_active:
            # a sender that may ask hears why (SETUP_SIGNING has no ACK); with a key, an
            # unsigned one was already reported as a rejection, to the operator only
            self.announce(text, _SEVERITY_WARNING, self._view(addr))
            if not was_active and self.signing.report(addr, wall_s) is not None:  # rate-limited
                self.announce(text, _SEVERITY_WARNING, None)  # a refused first key: the operator too
                print(
                    f"sitl-autopilot: {text} (from {addr[0]}:{addr[1]}, {self.name} link)", file=sys.stderr, flush=True
                )


def ground_links(links, signing: GroundSigning, system_id: int, announce, armed, streams, floor_s: float) -> list:
    """The node's ground links: each of ``links`` (sockets) as a :class:`GroundLink` with signing
    link id = its position, its own ``streams(floor_s)`` telemetry schedule."""
    return [
        lk if isinstance(lk, GroundLink) else GroundLink(lk, i, signing, system_id, announce, armed, streams(floor_s))
        for i, lk in enumerate(links)
    ]


def security_stats(signing: GroundSigning, links, router) -> dict:
    """Counters of the ground links' trust: the signing verdicts and SETUP_SIGNING outcomes
    (:class:`GroundSigning`), peers joined / expired / refused (full), the current number of
    peers, and the routing table's evictions."""
    out = dict(signing.stats)
    for name in ("peers_joined", "peers_expired", "peers_refused", "peers_evicted"):
        out[name] = sum(link.peers.stats[name] for link in links)
    out["peers"] = sum(len(link.peers) for link in links)
    out["router_evicted"] = router.evicted
    return out
