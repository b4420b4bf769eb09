"""Mission files for ``sitl-gcs mission upload``: the items as MISSION_ITEM_INT fields.

Two formats:

- YAML, waypoints in the vehicle's local NED frame [m] (sent as MAV_FRAME_LOCAL_NED: x, y
  in m x 1e4, z = down), take-off altitudes above home:

  .. code-block:: yaml

     - takeoff: 5                  # climb where it is to 5 m above home
     - speed: 3                    # cruise speed from here on [m/s]
     - waypoint: [10, 0, -5]       # north, east, down [m]
     - waypoint: {ned: [10, 10, -5], hold_s: 2, radius_m: 0.5}
     - loiter: 3                   # hold where it is [s]
     - rtl                         # return to launch (climb, fly home, land)
     - land                        # land where it is

- QGroundControl / MAVProxy waypoint text (first line ``QGC WPL 110``), as pymavlink's
  ``mavwp`` reads it; the home row (index 0, as MAVProxy writes it) is dropped, frames and
  commands pass through unchanged (the autopilot says which it does not fly).

:func:`load` returns a list of :class:`Item`; every error is :class:`MissionFileError`
naming the file and the item (``FILE: item N: reason``). Limits at load, before any message is
built: the file's size (``sitl_common.file_limits``), the item count, distances, altitudes, hold
times and speeds (the autopilot's own limits, ``autopilot.vehicle.mission``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.vehicle.mission import MAX_ALT_M, MAX_DISTANCE_M, MAX_HOLD_S, MAX_ITEMS
from sitl_common import file_limits

LOCAL_SCALE = 1e4  # MISSION_ITEM_INT x/y in MAV_FRAME_LOCAL_NED: metres x 1e4
GLOBAL_SCALE = 1e7  # latitude/longitude degrees x 1e7
UNSET = 2**31 - 1  # MISSION_ITEM_INT x/y INT32_MAX: "where the vehicle is" (with z NaN: its altitude)
_RELATIVE = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT  # z: metres above home


class MissionFileError(ValueError):
    """A mission file that cannot be read (the message names the file and the item)."""


@dataclass(frozen=True)
class Item:
    """The fields of one MISSION_ITEM_INT (``seq`` is its place in the list)."""

    frame: int
    command: int
    params: tuple[float, float, float, float]
    x: int
    y: int
    z: float


_NAN4 = (0.0, 0.0, 0.0, math.nan)  # param4 yaw NaN: keep the heading


def _finite(v, what: str) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, not {v!r}") from None
    if not math.isfinite(f):
        raise ValueError(f"{what} must be finite, not {v!r}")
    return f


def _bounded(v, what: str, bound: float, unit: str) -> float:
    """A finite number of magnitude at most ``bound`` (the autopilot's limits, checked here at load
    so that a file is refused naming its item before any message is built)."""
    f = _finite(v, what)
    if abs(f) > bound:
        raise ValueError(f"{what} must be within +-{bound:g} {unit}, not {f:g}")
    return f


def _ned(v) -> tuple[float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ValueError(f"a point is [north, east, down] in m, not {v!r}")
    return tuple(_bounded(c, "north/east/down", MAX_DISTANCE_M, "m") for c in v)


def _local(command: int, ned, params=_NAN4) -> Item:
    n, e, d = ned
    return Item(mavlink2.MAV_FRAME_LOCAL_NED, command, params, round(n * LOCAL_SCALE), round(e * LOCAL_SCALE), d)


def _yaml_item(entry) -> Item:
    if isinstance(entry, str):
        key, value = entry, None
    elif isinstance(entry, dict) and len(entry) == 1:
        ((key, value),) = entry.items()
    else:
        raise ValueError(f"an item is one key (takeoff, waypoint, loiter, speed, rtl, land), not {entry!r}")
    if key == "takeoff":
        alt = _bounded(value, "takeoff altitude [m]", MAX_ALT_M, "m")
        return Item(_RELATIVE, mavlink2.MAV_CMD_NAV_TAKEOFF, _NAN4, UNSET, UNSET, alt)
    if key == "waypoint":
        if isinstance(value, dict):
            unknown = set(value) - {"ned", "hold_s", "radius_m"}
            if unknown:
                raise ValueError(f"waypoint: unknown keys {sorted(unknown)} (ned, hold_s, radius_m)")
            hold = _bounded(value.get("hold_s", 0.0), "hold_s", MAX_HOLD_S, "s")
            radius = _bounded(value.get("radius_m", 0.0), "radius_m", MAX_DISTANCE_M, "m")
            return _local(mavlink2.MAV_CMD_NAV_WAYPOINT, _ned(value.get("ned")), (hold, radius, 0.0, math.nan))
        return _local(mavlink2.MAV_CMD_NAV_WAYPOINT, _ned(value))
    if key == "loiter":
        t = _bounded(value, "loiter time [s]", MAX_HOLD_S, "s")
        return Item(_RELATIVE, mavlink2.MAV_CMD_NAV_LOITER_TIME, (t, 0.0, 0.0, math.nan), UNSET, UNSET, math.nan)
    if key == "speed":
        v = _bounded(value, "speed [m/s]", file_limits.MAX_SPEED_M_S, "m/s")
        return Item(mavlink2.MAV_FRAME_MISSION, mavlink2.MAV_CMD_DO_CHANGE_SPEED, (1.0, v, -1.0, 0.0), 0, 0, 0.0)
    if key == "rtl" and value is None:
        return Item(mavlink2.MAV_FRAME_MISSION, mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0.0,) * 4, 0, 0, 0.0)
    if key == "land" and value is None:
        return Item(_RELATIVE, mavlink2.MAV_CMD_NAV_LAND, _NAN4, UNSET, UNSET, 0.0)
    raise ValueError(f"unknown item {key!r} (takeoff, waypoint, loiter, speed, rtl, land)")


def _load_yaml(path: Path) -> list[Item]:
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise MissionFileError(f"{path}: not YAML: {exc}") from None
    if not isinstance(doc, list) or not doc:
        raise MissionFileError(f"{path}: a mission is a non-empty list of items")
    if len(doc) > MAX_ITEMS:
        raise MissionFileError(f"{path}: {len(doc)} items, at most {MAX_ITEMS} (the autopilot's mission size)")
    items = []
    for i, entry in enumerate(doc):
        try:
            items.append(_yaml_item(entry))
        except ValueError as exc:
            raise MissionFileError(f"{path}: item {i}: {exc}") from None
    return items


def _load_wpl(path: Path) -> list[Item]:
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    try:
        loader.load(str(path))
    except Exception as exc:  # mavwp raises bare Exceptions and parse errors of its own
        raise MissionFileError(f"{path}: not a QGC WPL 110 file: {exc}") from None
    if loader.count() > MAX_ITEMS + 1:  # + MAVProxy's home row
        raise MissionFileError(f"{path}: {loader.count()} items, at most {MAX_ITEMS} (the autopilot's mission size)")
    items = []
    for i in range(loader.count()):
        w = loader.wp(i)
        if i == 0 and w.seq == 0 and w.command == mavlink2.MAV_CMD_NAV_WAYPOINT and w.current:
            continue  # MAVProxy's home row
        local = w.frame == mavlink2.MAV_FRAME_LOCAL_NED
        scale = LOCAL_SCALE if local else GLOBAL_SCALE
        bound = MAX_DISTANCE_M if local else 180.0  # metres, or degrees of latitude/longitude
        try:
            x, y = (round(_bounded(c, "x/y", bound, "m" if local else "deg") * scale) for c in (w.x, w.y))
            items.append(Item(w.frame, w.command, (w.param1, w.param2, w.param3, w.param4), x, y, float(w.z)))
        except ValueError as exc:
            raise MissionFileError(f"{path}: item {i}: {exc}") from None
    if not items:
        raise MissionFileError(f"{path}: no mission items")
    return items


def load(path: str | Path) -> list[Item]:
    """The items of a mission file (format by content: ``QGC WPL`` first line, else YAML)."""
    path = Path(path)
    try:
        file_limits.check_size(path)
        head = path.read_text().lstrip()[:16]
    except OSError as exc:
        raise MissionFileError(f"{path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise MissionFileError(f"{path}: not a text file") from None
    except file_limits.FileTooLarge as exc:
        raise MissionFileError(str(exc)) from None
    return _load_wpl(path) if head.startswith("QGC WPL") else _load_yaml(path)


__all__ = ["Item", "MissionFileError", "load", "LOCAL_SCALE", "UNSET"]
