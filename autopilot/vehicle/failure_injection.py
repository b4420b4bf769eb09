"""Failure injection at the autopilot: its parameter and the book of requests relayed to the
simulator (MAV_CMD_INJECT_FAILURE is answered by the simulator, where the parts are; the
MAVLink side is :mod:`autopilot.mavlink.failure_relay`). Pure: wall times are passed in.

``SYS_FAILURE_EN`` (PX4's name): 1 here, 0 in PX4. PX4 keeps injection off on real vehicles; a
simulator exists to break things, and the ground links' peers and signing already decide who may
command this vehicle, so in this SITL it is on by default. 0: every injection is DENIED with the
reason "SYS_FAILURE_EN is 0", nothing reaches the simulator.

A sensor failure (gyro, accel, mag, baro, gps) while ``EST_TYPE`` is 0 (the default: the
controllers fly on the simulator's true state) is still relayed and applied: the sensors' outputs
(HIL_SENSOR, HIL_GPS, the log) do break, which is what a test of the logging or of a ground
station wants. But it cannot act on the flight, so the final ACCEPTED comes with a WARNING
STATUSTEXT saying so (:func:`no_effect_reason`); never ACCEPTED and silence. (A drone engineer
expects the failure to be on the sensor and to be told that this vehicle does not read it, as
PX4's SITL would say of a sensor its estimator does not fuse; DENIED would hide the broken
sensor data a test may want.)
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
SENSOR_UNITS = (0, 1, 2, 3, 4)  # FAILURE_UNIT_SENSOR_GYRO .. _GPS (sitl_common.failures.UNITS)
RELAY_TIMEOUT_S = 1.0  # wall time the simulator has to answer a relayed injection
MAX_PENDING = 4  # relayed injections waiting for the simulator at a time


@dataclass(frozen=True)
class Pending:
    """One relayed request: who asked (``requester``: opaque to this module), when it gives up."""

    requester: object
    what: str
    deadline_s: float
    unit: int = -1  # FAILURE_UNIT (-1: unknown, or a clearing 'ok')


def no_effect_reason(unit: int, est_type: int, what: str) -> str | None:
    """The text that goes with an accepted failure that cannot act on the flight (module
    docstring), or None: a sensor failure while EST_TYPE is 0 (``unit`` -1 for a clearing 'ok')."""
    if unit in SENSOR_UNITS and int(est_type) == 0:
        return (
            f"failure {what}: no effect on the flight, EST_TYPE 0 flies on the simulator's truth "
            "(EST_TYPE 1, set disarmed, flies on the sensors)"
        )
    return None


class RelayBook:
    """Relayed requests in the order they were sent: the simulator answers in that order (one
    UDP path on loopback, one handler), so its ACKs match the oldest pending request."""

    def __init__(self) -> None:
        self._pending: deque[Pending] = deque()

    def __len__(self) -> int:
        return len(self._pending)

    @property
    def full(self) -> bool:
        return len(self._pending) >= MAX_PENDING

    def add(self, requester, what: str, wall_s: float, unit: int = -1) -> None:
        self._pending.append(Pending(requester, what, wall_s + RELAY_TIMEOUT_S, unit))

    def answered(self) -> Pending | None:
        """The request the simulator's ACK answers (None: an ACK nobody waits for)."""
        return self._pending.popleft() if self._pending else None

    def expired(self, wall_s: float) -> list[Pending]:
        """Requests whose deadline passed, removed."""
        out = []
        while self._pending and self._pending[0].deadline_s <= wall_s:
            out.append(self._pending.popleft())
        return out
