"""The simulator's one UDP socket, its MAVLink parser and encoder, and the pair signing.

One bound, non-blocking socket with no configured destination (every peer is an address the
caller names). The encoder is the parser's (:class:`sitl_common.datagram.DatagramParser`): one
sequence counter for everything the simulator sends. A send never raises: a vanished peer or a
full buffer is counted in ``stats['send_errors']`` and the frame dropped, so the loop never
stalls or crashes on the network.
"""

from __future__ import annotations

import select
import socket
from typing import Any

from simulator.mavlink.ports import Address
from sitl_common.datagram import DatagramParser
from sitl_common.hil_auth import HilAuth

MAX_DATAGRAM = 65536
MAX_ERRORS_SKIPPED = 16  # socket errors skipped by one recv()


class Transport:
    """``sock`` (made non-blocking here), the encoder of (``system_id``, ``component_id``), and
    ``auth``: with a pair secret every frame sent is signed with it. ``stats`` (shared with the
    link) counts ``sent``, ``send_errors``."""

    def __init__(
        self, sock: socket.socket, system_id: int, component_id: int, auth: HilAuth | None, stats: dict[str, int]
    ):
        sock.setblocking(False)
        self.sock = sock
        self.auth = auth
        self.stats = stats
        self.parser = DatagramParser(system_id, component_id)
        self.mav: Any = self.parser.mav  # pymavlink's encoder (untyped)

    @property
    def address(self) -> Address:
        return self.sock.getsockname()

    def close(self) -> None:
        self.sock.close()

    def pack(self, msg: Any) -> bytes:
        """One pymavlink message as a frame with the next sequence number."""
        mav = self.mav
        buf: bytes = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        return buf

    def signed(self, buf: bytes) -> bytes:
        return buf if self.auth is None else self.auth.sign(buf)

    def sendto(self, buf: bytes, addr: Address) -> None:
        """``buf`` as it is (already signed when it must be) to ``addr``."""
        try:
            self.sock.sendto(buf, addr)
            self.stats["sent"] += 1
        except OSError:  # a vanished peer, a full buffer: drop, never stall or crash
            self.stats["send_errors"] += 1

    def reply(self, buf: bytes, addr: Address) -> None:
        """``buf`` to one address, signed with the pair secret when there is one."""
        self.sendto(self.signed(buf), addr)

    def wait(self, timeout_s: float) -> bool:
        """True when a datagram is ready within ``timeout_s`` (False after a signal, so the loop
        looks at its stop flag)."""
        try:
            ready, _, _ = select.select((self.sock,), (), (), timeout_s)
        except InterruptedError:
            return False
        return bool(ready)

    def recv(self) -> tuple[bytes, Address] | None:
        """The next queued datagram and its sender, None when there is none. An error the kernel
        reports (ICMP port unreachable from an earlier send, one per error) is skipped: not ours
        to fix; at most ``MAX_ERRORS_SKIPPED`` of them per call, so the call is bounded."""
        for _ in range(MAX_ERRORS_SKIPPED):
            try:
                return self.sock.recvfrom(MAX_DATAGRAM)
            except BlockingIOError:
                return None
            except OSError:
                continue
        return None
