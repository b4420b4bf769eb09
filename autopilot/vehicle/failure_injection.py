"""Failure injection at the autopilot: its parameter and the book of requests relayed to the
simulator (MAV_CMD_INJECT_FAILURE is answered by the simulator, where the parts are; the
MAVLink side is :mod:`autopilot.mavlink.failure_relay`). Pure: wall times are passed in.

``SYS_FAILURE_EN`` (PX4's name): 1 here, 0 in PX4. PX4 keeps injection off on real vehicles; a
simulator exists to break things, and the ground links' peers and signing already decide who may
command this vehicle, so in this SITL it is on by default. 0: every injection is DENIED with the
reason "SYS_FAILURE_EN is 0", nothing reaches the simulator.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from sitl_common.params import ParamSpec

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "SYS_FAILURE_EN",
        1,
        0,
        1,
        "",
        "Failure injection (MAV_CMD_INJECT_FAILURE, relayed to the simulator); 0 = denied.",
        type="int",
        values={0: "off", 1: "on"},
    ),
)
RELAY_TIMEOUT_S = 1.0  # wall time the simulator has to answer a relayed injection
MAX_PENDING = 4  # relayed injections waiting for the simulator at a time


@dataclass(frozen=True)
class Pending:
    """One relayed request: who asked (``requester``: opaque to this module), when it gives up."""

    requester: object
    what: str
    deadline_s: float


class RelayBook:
    """Relayed requests in the order they were sent: the simulator answers in that order (one
    UDP path on loopback, one handler), so its ACKs match the oldest pending request."""

    def __init__(self):
        self._pending: deque[Pending] = deque()

    def __len__(self) -> int:
        return len(self._pending)

    @property
    def full(self) -> bool:
        return len(self._pending) >= MAX_PENDING

    def add(self, requester, what: str, wall_s: float) -> None:
        self._pending.append(Pending(requester, what, wall_s + RELAY_TIMEOUT_S))

    def answered(self) -> Pending | None:
        """The request the simulator's ACK answers (None: an ACK nobody waits for)."""
        return self._pending.popleft() if self._pending else None

    def expired(self, wall_s: float) -> list[Pending]:
        """Requests whose deadline passed, removed."""
        out = []
        while self._pending and self._pending[0].deadline_s <= wall_s:
            out.append(self._pending.popleft())
        return out
