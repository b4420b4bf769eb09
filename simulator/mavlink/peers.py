"""Who the simulator talks to: the pinned HIL peer (the autopilot) and the clients (ground tools).
Pure: wall times [s] are arguments, the caller says what is to be said.

The HIL peer is one source address, adopted only by a HEARTBEAT from (our system, component 1)
when there is no peer yet, the current one has been silent (no valid message from its address)
for at least :data:`PEER_SILENCE_S`, or the sender is the peer a silence switch displaced (it
reclaims its role at once). With a pair secret the adopting heartbeat must be signed with it
and fresh (:class:`sitl_common.hil_auth.HilAuth`), whatever the silence.

Clients are every other sender, at most :data:`MAX_CLIENTS`, forgotten after
:data:`CLIENT_TIMEOUT_S` of silence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simulator.mavlink.ports import Address
from sitl_common.hil_auth import HilAuth

PEER_SILENCE_S = 1.0  # wall time without a message from the HIL peer before another may take over
REFUSED_SAY_EVERY_S = 10.0  # a refused would-be HIL peer is said on stderr at most this often
CLIENT_TIMEOUT_S = 5.0
MAX_CLIENTS = 16


@dataclass(frozen=True)
class Adoption:
    """The answer to a would-be peer's heartbeat: ``adopted``; ``switch``: the text saying who
    replaced whom (None for the first peer or a refusal); ``refusal``: why an authenticated pair
    refused it, when that is due to be said (at most every REFUSED_SAY_EVERY_S)."""

    adopted: bool
    switch: str | None = None
    refusal: str | None = None


_REFUSED = Adoption(False)


class HilPeer:
    """The pinned HIL peer (module docstring). ``stats`` (shared with the link) counts
    ``peer_switches`` and ``peer_refused``."""

    def __init__(self, auth: HilAuth | None, stats: dict[str, int]):
        self.auth = auth
        self.stats = stats
        self.addr: Address | None = None
        self.seen_s = -math.inf  # wall time of the peer's latest valid message
        self._displaced: Address | None = None  # the peer a silence switch replaced: it may reclaim
        self._refused_said_s = -math.inf

    def heartbeat(self, addr: Address, now_s: float, frame: bytes | None) -> Adoption:
        """A HEARTBEAT of (our system, component 1) from ``addr`` (not the peer); ``frame``: its
        bytes as received (checked against the pair secret when there is one)."""
        reclaim = addr == self._displaced
        if self.addr is not None and now_s - self.seen_s < PEER_SILENCE_S and not reclaim:
            return _REFUSED
        if self.auth is not None:
            verdict = "unsigned" if frame is None else self.auth.check(frame)
            if verdict != "ok":
                self.stats["peer_refused"] += 1
                if now_s - self._refused_said_s < REFUSED_SAY_EVERY_S:
                    return _REFUSED
                self._refused_said_s = now_s  # a stranger or a key mismatch
                return Adoption(False, refusal=f"heartbeat from {addr[0]}:{addr[1]} {verdict}")
        old = self.addr
        self._displaced = None if reclaim or old is None else old
        self.addr = addr
        self.seen_s = now_s
        if old is None:
            return Adoption(True)
        self.stats["peer_switches"] += 1
        why = "back" if reclaim else f"{old[0]}:{old[1]} silent"
        return Adoption(True, switch=f"sim: HIL peer now {addr[0]}:{addr[1]} ({why})")


class ClientTable(dict[Address, float]):
    """Address -> wall time [s] of its latest message; at most ``MAX_CLIENTS`` (a plain dict, so
    that the per-exchange sends iterate it at no cost)."""

    def seen(self, addr: Address, now_s: float) -> None:
        """A message from ``addr``: remembered (refreshed) while there is room."""
        if addr in self or len(self) < MAX_CLIENTS:
            self[addr] = now_s

    def expire(self, now_s: float) -> None:
        """Forget the clients silent for more than CLIENT_TIMEOUT_S."""
        for addr in [a for a, seen in self.items() if now_s - seen > CLIENT_TIMEOUT_S]:
            del self[addr]
