"""Missions (PX4's AUTO.MISSION): a list of items flown one after the other by the selected
controller, each a leg of :func:`autopilot.vehicle.legs.straight_leg`: the items and their checks
here, the mode that flies them in :mod:`autopilot.vehicle.modes.mission`. Pure.

Items (:class:`MissionItem`; the MAVLink side converts MISSION_ITEM_INT into them):

=============  ====================================================================
WAYPOINT       fly to the point, stay ``hold_s`` (NAV_WAYPOINT param1), go on
LOITER_TIME    the same (NAV_LOITER_TIME: param1 is the time there)
TAKEOFF        climb straight up to the item's altitude (its horizontal position is ignored)
LAND           fly to the point at the current altitude, land there, disarm (the mission ends)
RTL            return to launch (the commander's RTL: mode Return from there on)
SPEED          DO_CHANGE_SPEED as an item: ``speed_type``, ``speed_m_s``; goes on at once
=============  ====================================================================

A NaN coordinate keeps the previous item's (the vehicle's, for the first). An item is reached
when its leg's time is over and the vehicle is within its acceptance radius (NAV_WAYPOINT
param2; 0 = NAV_ACC_RAD), or :data:`~autopilot.vehicle.navigation.LEG_GRACE_S` later in any
case. Started on the ground (armed), the mission first climbs to MIS_TAKEOFF_ALT unless its
current item is a TAKEOFF. After the last item the vehicle holds where it is (mode Hold).

What the MAVLink side reports (MISSION_CURRENT, MISSION_ITEM_REACHED) is queued in the
commander's ``mission_events`` as ('current', seq) and ('reached', seq).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

MAX_ITEMS = 1000
MAX_HOLD_S = 3600.0
MAX_DISTANCE_M = 10_000.0  # from home, horizontally
MAX_ALT_M = 1000.0  # above home


class ItemKind(Enum):
    WAYPOINT = "waypoint"
    LOITER_TIME = "loiter time"
    TAKEOFF = "takeoff"
    LAND = "land"
    RTL = "return to launch"
    SPEED = "change speed"


_POSITIONED = (ItemKind.WAYPOINT, ItemKind.LOITER_TIME, ItemKind.LAND, ItemKind.TAKEOFF)


@dataclass(frozen=True)
class MissionItem:
    """One item (module docstring): ``position_ned_m`` [m, NED, NaN = keep], ``hold_s`` [s],
    ``yaw_rad`` (None: keep), ``acceptance_m`` [m] (0: NAV_ACC_RAD); SPEED items:
    ``speed_type`` (DO_CHANGE_SPEED param1) and ``speed_m_s``."""

    kind: ItemKind
    position_ned_m: tuple = (math.nan, math.nan, math.nan)
    hold_s: float = 0.0
    yaw_rad: float | None = None
    acceptance_m: float = 0.0
    speed_type: float | None = None
    speed_m_s: float | None = None


def item_problem(item: MissionItem, home_ned_m) -> str | None:
    """Why ``item`` cannot be flown from ``home_ned_m``, or None."""
    p = np.asarray(item.position_ned_m, dtype=float)
    if p.shape != (3,) or np.any(np.isinf(p)):
        return "position not a point"
    if item.kind in _POSITIONED:
        if not (0.0 <= item.hold_s <= MAX_HOLD_S):
            return f"hold time {item.hold_s:g} s not in [0, {MAX_HOLD_S:g}]"
        if not (0.0 <= item.acceptance_m <= 100.0):
            return f"acceptance radius {item.acceptance_m:g} m not in [0, 100]"
        if item.yaw_rad is not None and not math.isfinite(item.yaw_rad):
            return "yaw not finite"
        home = np.asarray(home_ned_m, dtype=float)
        if not np.any(np.isnan(p[:2])) and math.hypot(*(p[:2] - home[:2])) > MAX_DISTANCE_M:
            return f"more than {MAX_DISTANCE_M:g} m from home"
        if item.kind is not ItemKind.LAND and not math.isnan(p[2]) and not 0.5 <= home[2] - p[2] <= MAX_ALT_M:
            return f"{home[2] - p[2]:.1f} m above home, not in [0.5, {MAX_ALT_M:g}]"
    return None
