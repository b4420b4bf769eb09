"""The ground stations of one ground link: a bounded set of peers, each an address that sends
HEARTBEATs to the link's local port. Pure: wall times are arguments.

A peer is adopted only by a HEARTBEAT (the link decides which ones count: with a signing key,
only signed ones) and forgotten after :data:`PEER_TIMEOUT_S` of wall time without one. At most
:data:`MAX_PEERS` at once. A heartbeat from a new address while the set is full:
- with a key (``evict=False``: every peer holds the key) is refused (counted), so nobody pushes
  out a ground station that keeps heartbeating;
- without a key (``evict=True``: anyone may heartbeat, so refusing would let a few strangers
  lock every new tool out) takes the place of the peer heard least recently, never of the one
  at the link's default destination (``keep``: the configured ground station keeps its slot).
Keyed by the
UDP address, not by the (system, component) a message claims: anyone can claim any id, while
an address is where the telemetry goes.
"""

from __future__ import annotations

from dataclasses import dataclass

MAX_PEERS = 8
PEER_TIMEOUT_S = 10.0  # ten missed 1 Hz heartbeats (ground stations drop a vehicle after ~3-5 s)

NEW, KNOWN, FULL = "new", "known", "full"


@dataclass
class Peer:
    """A ground station: its address, what its latest heartbeat said, wall times [s]."""

    addr: tuple
    system: int
    component: int
    mav_type: int
    first_s: float
    last_s: float

    def describe(self) -> str:
        return f"{self.system}/{self.component} {self.addr[0]}:{self.addr[1]}"


class PeerTable:
    """The peers of one link (module docstring). :attr:`version` changes with the set."""

    def __init__(self, max_peers: int = MAX_PEERS, timeout_s: float = PEER_TIMEOUT_S):
        self.max_peers = int(max_peers)
        self.timeout_s = float(timeout_s)
        self.peers: dict[tuple, Peer] = {}
        self.version = 0
        self.stats = {"peers_joined": 0, "peers_expired": 0, "peers_refused": 0, "peers_evicted": 0}
        self.evicted: Peer | None = None

    def __contains__(self, addr) -> bool:
        return addr in self.peers

    def __len__(self) -> int:
        return len(self.peers)

    def addresses(self) -> tuple:
        return tuple(self.peers)

    def heartbeat(
        self, addr: tuple, system: int, component: int, mav_type: int, wall_s: float, evict: bool = False, keep=None
    ) -> str:
        """A heartbeat that may adopt ``addr``: :data:`NEW` (adopted now), :data:`KNOWN`
        (refreshed) or :data:`FULL` (refused: the set is full). ``evict``, ``keep``: the module
        docstring; the peer pushed out is in :attr:`evicted` until the next call."""
        self.evicted = None
        peer = self.peers.get(addr)
        if peer is not None:
            peer.system, peer.component, peer.mav_type, peer.last_s = system, component, mav_type, wall_s
            return KNOWN
        if len(self.peers) >= self.max_peers:
            victims = [p for p in self.peers.values() if p.addr != keep]
            if not evict or not victims:
                self.stats["peers_refused"] += 1
                return FULL
            oldest = min(victims, key=lambda p: p.last_s)
            del self.peers[oldest.addr]
            self.evicted = oldest
            self.stats["peers_evicted"] += 1
        self.peers[addr] = Peer(addr, system, component, mav_type, wall_s, wall_s)
        self.version += 1
        self.stats["peers_joined"] += 1
        return NEW

    def expire(self, wall_s: float) -> list[Peer]:
        """Forget the peers silent for more than the timeout; returns them."""
        gone = [p for p in self.peers.values() if wall_s - p.last_s > self.timeout_s]
        for p in gone:
            del self.peers[p.addr]
        if gone:
            self.version += 1
            self.stats["peers_expired"] += len(gone)
        return gone
