"""One UDP socket of the autopilot and its MAVLink parser."""

from __future__ import annotations

import socket

from sitl_common.datagram import DatagramParser


class Link:
    """One UDP socket: ``peer`` is whoever last sent a valid message (the caller confirms it
    with :meth:`adopt`), else ``default_peer``. ``gcs_side``: a ground link (logged, forwarded
    to), not the simulator's. ``connect``: a link with one peer (the simulator's): the socket is
    connected to ``default_peer``, so the kernel drops every other sender's datagrams.

    A handler is given the link a message came on (:class:`autopilot.mavlink.service_port.HandlerLink`):
    this link, or a ground link's reply view (:class:`~autopilot.mavlink.ground_link.ReplyTo`).
    The view's words, as this link says them: no one sender (``addr`` None), not a ground-station
    peer, itself underneath (``via``), no telemetry schedule of its own (``streams`` None)."""

    is_peer = False
    addr: tuple | None = None
    streams = None

    def __init__(
        self,
        name: str,
        bind_addr: tuple,
        default_peer: tuple,
        gcs_side: bool,
        system_id: int = 1,
        connect: bool = False,
    ):
        self.name = name
        self.gcs_side = gcs_side
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(bind_addr)
            if connect:
                self.sock.connect(default_peer)
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)
        self.default_peer = default_peer
        self.peer = default_peer
        self._parser = DatagramParser(system_id, 1)
        self.stats = {"rx": 0, "tx": 0, "send_errors": 0}

    @property
    def via(self) -> Link:
        return self

    @property
    def address(self) -> tuple:
        return self.sock.getsockname()

    @property
    def dropped(self) -> int:
        """Malformed datagrams and frames dropped by the parser."""
        return self._parser.dropped

    def fileno(self) -> int:
        return self.sock.fileno()

    def send(self, buf: bytes) -> None:
        try:
            self.sock.sendto(buf, self.peer)
            self.stats["tx"] += 1
        except OSError:  # nobody listening, buffer full: drop, never stall
            self.stats["send_errors"] += 1

    def recv(self, max_n: int) -> list:
        """At most ``max_n`` pending datagrams as [(data, sender address)]."""
        out = []
        for _ in range(max_n):
            try:
                data, addr = self.sock.recvfrom(65536)
            except BlockingIOError:
                break
            except OSError:  # ICMP port unreachable from an earlier send
                continue
            self.stats["rx"] += 1
            out.append((data, addr))
        return out

    def adopt(self, addr) -> None:
        """``addr`` sent a valid message: answer it from now on."""
        self.peer = addr

    def parse(self, data: bytes) -> list:
        """All valid messages of one datagram (malformed bytes are counted in :attr:`dropped`)."""
        return self._parser.parse(data)

    def close(self) -> None:
        self.sock.close()
