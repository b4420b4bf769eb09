"""What the simulator's MAVLink services need from the session and from the link: ``Protocol``s,
so that :mod:`.params_protocol` and :mod:`.commands` name their dependencies instead of reaching
into :class:`simulator.session.Session` or :class:`~simulator.mavlink.link.SimLink`."""

from __future__ import annotations

from typing import Any, Protocol

from simulator.disturbances import FailureResult
from sitl_common.params import ParamStore

Address = tuple[str, int]  # a UDP (host, port)


class SessionPort(Protocol):
    """The part of :class:`simulator.session.Session` the MAVLink side uses."""

    params: ParamStore
    messages: list[str]  # texts for the operator, drained into STATUSTEXTs
    paused: bool

    def set_param(self, name: str, value: Any) -> float: ...

    def schedule(self, name: str, value: Any, t_s: float) -> int: ...

    def set_paused(self, paused: bool) -> None: ...

    def inject_failure(self, unit: int, ftype: int, instance: int) -> FailureResult: ...


class LinkPort(Protocol):
    """The part of the link the services answer through."""

    component_id: int
    mav: Any  # pymavlink's MAVLink encoder (untyped)

    def targets_us(self, target_system: int, target_component: int) -> bool: ...

    def reply_msg(self, msg: Any, addr: Address) -> None: ...

    def send_statustext(self, text: str, severity: int = ..., to: Address | None = None) -> None: ...

    def refuse_change(self, what: str, addr: Address) -> bool: ...
