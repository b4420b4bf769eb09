"""Fence and rally items of the mission protocol (MISSION_TYPE_FENCE 1, MISSION_TYPE_RALLY 2):
one MISSION_ITEM(_INT) -> the vehicle logic's :class:`~autopilot.vehicle.geofence.FenceItem` or a
rally point [m, NED], or (MAV_MISSION_RESULT, reason). The whole-upload checks (polygon runs,
counts) are :func:`autopilot.vehicle.geofence.build_fence`'s.

Fence: NAV_FENCE_POLYGON_VERTEX_INCLUSION (5001) / _EXCLUSION (5002): param1 the polygon's vertex
count; NAV_FENCE_CIRCLE_INCLUSION (5003) / _EXCLUSION (5004): param1 the radius [m]; x/y the point
in a global frame (GLOBAL, GLOBAL_RELATIVE_ALT or their _INT; z is not used), or LOCAL_NED.
Rally: NAV_RALLY_POINT (5100) with a point in the same frames (its altitude is where RTL flies
over it; the landing is on the ground below). A non-finite or out-of-range parameter, an
unknown command, an unsupported frame: refused with the item's number and the reason.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.nav_commands import INT32_UNSET, point_ned
from autopilot.vehicle.geofence import FenceItem

_FENCE = {
    mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: ("polygon", True),
    mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: ("polygon", False),
    mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: ("circle", True),
    mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: ("circle", False),
}
MAX_POLYGON_VERTICES = 64


def is_refusal(value) -> bool:
    """A decoder's (MAV_MISSION_RESULT, reason) rather than a decoded item."""
    return isinstance(value, tuple) and len(value) == 2 and isinstance(value[1], str)


def _point(msg, scaled: bool, ltp, home_down_m: float, what: str):
    """(north, east, down) of the item's point, or (result, reason)."""
    x, y = msg.x, msg.y
    unset = (x == INT32_UNSET or y == INT32_UNSET) if scaled else not (math.isfinite(x) and math.isfinite(y))
    if unset:
        return mavlink2.MAV_MISSION_INVALID_PARAM5_X, f"{what}: no latitude/longitude"
    z = msg.z if math.isfinite(msg.z) else None
    p = point_ned(msg.frame, scaled, x, y, z, ltp, home_down_m)
    if isinstance(p, str):
        code = (
            mavlink2.MAV_MISSION_UNSUPPORTED_FRAME if p.startswith("frame") else mavlink2.MAV_MISSION_INVALID_PARAM5_X
        )
        return code, f"{what}: {p}"
    return p


def decode_fence_item(msg, scaled: bool, ltp, home_down_m: float):
    """The :class:`FenceItem` of one fence item, or (MAV_MISSION_RESULT, reason)."""
    what = f"fence item {msg.seq}"
    kind = _FENCE.get(msg.command)
    if kind is None:
        return mavlink2.MAV_MISSION_UNSUPPORTED, f"{what}: command {msg.command} is not a fence item"
    p1 = msg.param1
    if not math.isfinite(p1):
        return mavlink2.MAV_MISSION_INVALID_PARAM1, f"{what}: param1 {p1} is not finite"
    point = _point(msg, scaled, ltp, home_down_m, what)
    if is_refusal(point):
        return point
    n, e, _ = point
    if kind[0] == "polygon":
        if p1 != int(p1) or not 3 <= p1 <= MAX_POLYGON_VERTICES:
            return mavlink2.MAV_MISSION_INVALID_PARAM1, f"{what}: vertex count {p1:g} not in 3..{MAX_POLYGON_VERTICES}"
        return FenceItem("polygon", kind[1], float(n), float(e), vertex_count=int(p1))
    if p1 < 0:
        return mavlink2.MAV_MISSION_INVALID_PARAM1, f"{what}: circle radius {p1:g} m is negative"
    return FenceItem("circle", kind[1], float(n), float(e), radius_m=float(p1))


def decode_rally_point(msg, scaled: bool, ltp, home_down_m: float):
    """The rally point (north, east, down) [m] of one rally item, or (MAV_MISSION_RESULT, reason)."""
    what = f"rally point {msg.seq}"
    if msg.command != mavlink2.MAV_CMD_NAV_RALLY_POINT:
        return mavlink2.MAV_MISSION_UNSUPPORTED, f"{what}: command {msg.command} is not NAV_RALLY_POINT (5100)"
    point = _point(msg, scaled, ltp, home_down_m, what)
    if is_refusal(point):
        return point
    n, e, d = point
    return (float(n), float(e), float(home_down_m if math.isnan(d) else d))
