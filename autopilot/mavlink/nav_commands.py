"""The navigation commands (PX4's semantics), as entries of the command table of
:mod:`autopilot.mavlink.commands`: MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_DO_REPOSITION,
MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_MISSION_START, MAV_CMD_DO_SET_MISSION_CURRENT, MAV_CMD_DO_ORBIT
(param1 radius, param2 velocity, param3 yaw behaviour, then the centre as DO_REPOSITION's point,
except that its altitude is AMSL in every frame, as PX4's FlightTaskOrbit reads param7: MAVSDK's
``do_orbit`` sends its ``absolute_altitude_m`` in COMMAND_INT's default GLOBAL_RELATIVE_ALT frame;
:mod:`autopilot.vehicle.orbit`). Each handler
takes the checked parameters (None = unset) and returns (decision, None); the commander
decides.

DO_REPOSITION (MAVSDK's ``action.goto_location``, QGroundControl's "Go to location"):
param1 ground speed [m/s] (-1 / unset: the cruise speed), param2 flags (ignored: the vehicle
always switches to Hold, as PX4 does with bit 0 set), param4 yaw [rad] (unset: keep), then the
point. COMMAND_LONG: param5/6 latitude/longitude [deg], param7 altitude AMSL [m].
COMMAND_INT by its frame: GLOBAL / GLOBAL_INT x/y latitude/longitude [deg * 1e7] and z AMSL [m];
GLOBAL_RELATIVE_ALT(_INT) the same with z above home [m]; LOCAL_NED x/y north/east [m * 1e4]
and z down [m]. An unset latitude or longitude (NaN, INT32_MAX in COMMAND_INT) keeps the
vehicle's horizontal position, an unset altitude its altitude. The geodetic point is converted
with the local tangent plane at the NED origin (:mod:`sitl_common.geodesy`, the frame of
HOME_POSITION).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.vehicle.decisions import Decision, Outcome

INT32_UNSET = 2**31 - 1  # COMMAND_INT x / y: "not given"
_AMSL_FRAMES = (mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_FRAME_GLOBAL_INT)
_RELATIVE_FRAMES = (mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


def table(commands) -> dict:
    """The handlers, bound to ``commands`` (:class:`autopilot.mavlink.commands.Commands`: ``host``
    (its :class:`~autopilot.ports.CommandPort` and :class:`~autopilot.ports.MissionPort`),
    ``node.ltp``, ``msg``, the command being handled)."""
    return {
        mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda p: _rtl(commands),
        mavlink2.MAV_CMD_DO_REPOSITION: lambda p: _reposition(commands, p),
        mavlink2.MAV_CMD_DO_CHANGE_SPEED: lambda p: _change_speed(commands, p),
        mavlink2.MAV_CMD_MISSION_START: lambda p: _mission_start(commands, p),
        mavlink2.MAV_CMD_DO_SET_MISSION_CURRENT: lambda p: _mission_current(commands, p),
        mavlink2.MAV_CMD_DO_ORBIT: lambda p: _orbit(commands, p),
    }


def _rtl(commands):
    return commands.host.rtl(), None


def _mission_start(commands, p):
    """MAV_CMD_MISSION_START: param1 the first item (unset: the current one), then mode Mission."""
    h = commands.host
    if p[0] is not None:
        d = h.set_mission_current(int(p[0]))
        if not d.accepted:
            return d, None
    return h.start_mission(), None


def _mission_current(commands, p):
    if p[0] is None:
        return Decision(Outcome.DENIED, "set mission current denied: param1 (item) missing"), None
    return commands.host.set_mission_current(int(p[0])), None


def _change_speed(commands, p):
    return commands.host.change_speed(p[0], p[1]), None


def reposition_target(msg, params, ltp, home_down_m: float, what: str = "go to"):
    """(north, east, down) [m, NED, NaN = keep the vehicle's] of a DO_REPOSITION, or the reason
    it cannot be read (module docstring)."""
    is_int = msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_COMMAND_INT
    frame = int(msg.frame) if is_int else mavlink2.MAV_FRAME_GLOBAL
    x, y, z = params[4], params[5], params[6]
    if is_int and (x == INT32_UNSET or y == INT32_UNSET):
        x = y = None
    point = point_ned(frame, is_int, x, y, z, ltp, home_down_m)
    return f"{what} denied: {point}" if isinstance(point, str) else point


def point_ned(frame: int, scaled: bool, x, y, z, ltp, home_down_m: float):
    """(north, east, down) [m, NED; NaN where x/y or z is None] of a point given in ``frame``
    (x/y scaled integers when ``scaled``: latitude/longitude x 1e7, local metres x 1e4), or the
    reason it cannot be read. Also the mission items' points."""
    nan = math.nan
    if frame == mavlink2.MAV_FRAME_LOCAL_NED and scaled:
        return (nan if x is None else x * 1e-4, nan if y is None else y * 1e-4, nan if z is None else z)
    if frame not in _AMSL_FRAMES + _RELATIVE_FRAMES:
        return f"frame {frame} unsupported (GLOBAL, GLOBAL_RELATIVE_ALT, their _INT, LOCAL_NED)"
    north = east = down = nan
    if x is not None and y is not None:
        lat, lon = (x * 1e-7, y * 1e-7) if scaled else (x, y)
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return f"latitude {lat:g} / longitude {lon:g} out of range"
        north, east, _ = ltp.to_ned(lat, lon, ltp.alt0_m)
    if z is not None:
        down = home_down_m - z if frame in _RELATIVE_FRAMES else ltp.alt0_m - z
    return north, east, down


def _reposition(commands, p):
    h = commands.host
    target = reposition_target(commands.msg, p, commands.node.ltp, float(h.home_ned_m[2]))
    if isinstance(target, str):
        return Decision(Outcome.DENIED, target), None
    return h.reposition(target, p[0], p[3]), None


def _orbit(commands, p):
    h = commands.host
    centre = reposition_target(commands.msg, p, commands.node.ltp, float(h.home_ned_m[2]), "orbit")
    if isinstance(centre, str):
        return Decision(Outcome.DENIED, centre), None
    if p[6] is not None:  # AMSL whatever the frame (module docstring)
        centre = (centre[0], centre[1], commands.node.ltp.alt0_m - p[6])
    return h.orbit(centre, p[0], p[1], p[2]), None
