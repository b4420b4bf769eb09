"""The port the MAVLink services talk to on the node's side (:class:`NodePort`): identity, the
encoder, the sends, the wall clock, the telemetry builders. :class:`~autopilot.mavlink.node.AutopilotNode`
implements it; a test may hand a service any object with these members. What the services ask
of the autopilot is :mod:`autopilot.ports`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink import telemetry
from autopilot.mavlink.transport import Link
from sitl_common.geodesy import LocalTangentPlane


class HandlerLink(Protocol):
    """The link a message came on, as a handler sees it: the simulator's (or a plain)
    :class:`~autopilot.mavlink.transport.Link`, or a ground link's reply view
    (:class:`~autopilot.mavlink.ground_link.ReplyTo`); :meth:`send` answers the sender."""

    @property
    def name(self) -> str: ...

    @property
    def gcs_side(self) -> bool:
        """A ground link (not the simulator's)."""
        ...

    @property
    def is_peer(self) -> bool:
        """The sender is one of the ground link's ground-station peers."""
        ...

    @property
    def addr(self) -> tuple | None:
        """The sender's address (None: the link has one peer)."""
        ...

    @property
    def via(self) -> Any:
        """The link underneath (itself for a plain link): one per socket."""
        ...

    @property
    def streams(self) -> telemetry.Streams | None:
        """The ground link's telemetry schedule (None: the link has none)."""
        ...

    def send(self, buf: bytes) -> None: ...


class NodePort(Protocol):
    """The node as the services see it (members documented on
    :class:`~autopilot.mavlink.node.AutopilotNode`)."""

    system_id: int
    mav: mavlink2.MAVLink
    encoder: telemetry.Encoder
    ltp: LocalTangentPlane
    sim: Link
    wall_s: Callable[[], float]  # the monotonic wall clock [s], injected by the loop

    def send_msg(self, msg: Any, link: Any = None) -> None: ...

    def send_frame(self, buf: bytes, link: Any = None) -> None: ...

    def statustext(
        self, text: str, severity: int = mavlink2.MAV_SEVERITY_WARNING, link: Any = None, throttle: bool = True
    ) -> None: ...

    def handler_error(self, what: str, exc: BaseException) -> None: ...

    def request_heartbeat(self) -> None: ...

    def build(self, mid: int) -> tuple | None: ...

    @property
    def streams(self) -> telemetry.Streams: ...
