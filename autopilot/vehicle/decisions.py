"""What the vehicle logic answers and reports, in the project's own words.

The MAVLink side (``autopilot.mavlink.modes``) maps these onto MAV_RESULT, MAV_SEVERITY,
MAV_STATE and MAV_LANDED_STATE; nothing here knows MAVLink.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Outcome(Enum):
    """How a request was answered."""

    ACCEPTED = "accepted"
    TEMPORARILY_REJECTED = "temporarily rejected"  # try again later (no state yet, busy)
    DENIED = "denied"  # not in this state, or bad arguments
    UNSUPPORTED = "unsupported"  # nothing here implements it
    FAILED = "failed"  # tried and failed (a file could not be written)


class Level(Enum):
    """How much an event matters to the person watching."""

    CRITICAL = "critical"
    ERROR = "error"
    WARNING = "warning"
    NOTICE = "notice"
    INFO = "info"


@dataclass(frozen=True)
class Decision:
    """The answer to a request: an :class:`Outcome` and, when not accepted, the reason."""

    outcome: Outcome
    reason: str = ""

    @property
    def accepted(self) -> bool:
        return self.outcome is Outcome.ACCEPTED


ACCEPTED = Decision(Outcome.ACCEPTED)


class FlightState(str, Enum):
    """The commander's states (see ``autopilot.vehicle.commander``)."""

    DISARMED = "disarmed"
    ARMED = "armed"
    TAKEOFF = "takeoff"
    HOLD = "hold"
    OFFBOARD = "offboard"
    LAND = "land"
    RTL = "rtl"
    POSCTL = "position"
    MISSION = "mission"
    ORBIT = "orbit"


class Mode(Enum):
    """A mode a ground station can ask for."""

    HOLD = "hold"
    TAKEOFF = "takeoff"
    LAND = "land"
    OFFBOARD = "offboard"
    RTL = "rtl"
    POSCTL = "position"
    MISSION = "mission"


class LandedState(Enum):
    ON_GROUND = "on ground"
    IN_AIR = "in air"
    TAKEOFF = "taking off"
    LANDING = "landing"


class Health(Enum):
    """The vehicle's overall status: STANDBY on the ground, ACTIVE armed, CRITICAL without its
    simulator link, DEGRADED while the simulator's state is bad (flying on the last good one)."""

    STANDBY = "standby"
    ACTIVE = "active"
    CRITICAL = "critical"
    DEGRADED = "degraded"
