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

- QGroundControl plan (JSON, ``"fileType": "Plan"``, :func:`load_plan`): its mission's
  SimpleItems (command, frame, the seven params, null = NaN; ComplexItems such as surveys are
  refused), its geofence (``polygons``: inclusion flag and [lat, lon] vertices; ``circles``:
  centre, radius, inclusion flag) and its rally points ([lat, lon, alt above home]); each part
  becomes the MISSION_ITEM_INTs of its mission type (fence vertices carry their polygon's vertex
  count in param1, rally points are NAV_RALLY_POINT in GLOBAL_RELATIVE_ALT_INT).

:func:`load` returns a list of :class:`Item`; every error is :class:`MissionFileError`
naming the file and the item (``FILE: item N: reason``). Limits at load, before any message is
built: the file's size (``sitl_common.file_limits``), the item count, distances, altitudes, hold
times and speeds (the autopilot's own limits, ``autopilot.vehicle.mission``).
"""

from __future__ import annotations

import json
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


@dataclass(frozen=True)
class Plan:
    """The three parts of a QGroundControl plan as MISSION_ITEM_INT fields."""

    mission: list[Item]
    fence: list[Item]
    rally: list[Item]


_INT_FRAMES = {  # QGC writes the float frames; MISSION_ITEM_INT has the _INT ones
    mavlink2.MAV_FRAME_GLOBAL: mavlink2.MAV_FRAME_GLOBAL_INT,
    mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT: mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT: mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}


def _latlon(v, what: str) -> tuple[int, int]:
    if not isinstance(v, (list, tuple)) or len(v) < 2:
        raise ValueError(f"{what} is [latitude, longitude], not {v!r}")
    lat, lon = _finite(v[0], "latitude"), _finite(v[1], "longitude")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ValueError(f"latitude {lat:g} / longitude {lon:g} out of range")
    return round(lat * GLOBAL_SCALE), round(lon * GLOBAL_SCALE)


def _plan_item(it) -> Item:
    if not isinstance(it, dict) or it.get("type") != "SimpleItem":
        kind = it.get("type") if isinstance(it, dict) else type(it).__name__
        raise ValueError(f"{kind} unsupported (only SimpleItem; QGroundControl can split surveys into waypoints)")
    params = it.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise ValueError("params must be a list of 7 values")
    p = [math.nan if v is None else _finite(v, "a param") for v in params]
    frame = int(_finite(it.get("frame"), "frame"))
    command = int(_finite(it.get("command"), "command"))
    scaled = frame in _INT_FRAMES or frame in _INT_FRAMES.values()
    if scaled and math.isfinite(p[4]) and math.isfinite(p[5]):
        x, y = _latlon(p[4:6], "the point")
    elif scaled:
        x = y = UNSET
    else:
        x = y = 0
    return Item(_INT_FRAMES.get(frame, frame), command, tuple(p[:4]), x, y, p[6])


def _fence_items(doc) -> list[Item]:
    if not isinstance(doc, dict):
        raise ValueError("geoFence must be an object")
    items = []
    for k, poly in enumerate(doc.get("polygons") or []):
        vertices = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(vertices, list) or len(vertices) < 3:
            raise ValueError(f"polygon {k}: needs at least 3 [lat, lon] vertices")
        inclusion = bool(poly.get("inclusion", True))
        cmd = (mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion
               else mavlink2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)  # fmt: skip
        for v in vertices:
            x, y = _latlon(v, f"polygon {k} vertex")
            items.append(Item(mavlink2.MAV_FRAME_GLOBAL_INT, cmd, (float(len(vertices)), 0.0, 0.0, 0.0), x, y, 0.0))
    for k, c in enumerate(doc.get("circles") or []):
        circle = c.get("circle") if isinstance(c, dict) else None
        if not isinstance(circle, dict):
            raise ValueError(f"circle {k}: needs {{'circle': {{'center': [lat, lon], 'radius': m}}}}")
        x, y = _latlon(circle.get("center"), f"circle {k} center")
        r = _finite(circle.get("radius"), f"circle {k} radius")
        cmd = (mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if c.get("inclusion", True)
               else mavlink2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)  # fmt: skip
        items.append(Item(mavlink2.MAV_FRAME_GLOBAL_INT, cmd, (r, 0.0, 0.0, 0.0), x, y, 0.0))
    return items


def _rally_items(doc) -> list[Item]:
    if not isinstance(doc, dict):
        raise ValueError("rallyPoints must be an object")
    items = []
    for k, pt in enumerate(doc.get("points") or []):
        x, y = _latlon(pt, f"rally point {k}")
        alt = _finite(pt[2], f"rally point {k} altitude") if len(pt) > 2 else 0.0
        items.append(Item(_RELATIVE, mavlink2.MAV_CMD_NAV_RALLY_POINT, (0.0, 0.0, 0.0, 0.0), x, y, alt))
    return items


def load_plan(path: str | Path) -> Plan:
    """The mission, geofence and rally points of a QGroundControl ``.plan`` (module docstring)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except OSError as exc:
        raise MissionFileError(f"{path}: {exc.strerror}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MissionFileError(f"{path}: not a JSON plan: {exc}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise MissionFileError(f'{path}: not a QGroundControl plan (no "fileType": "Plan")')
    parts = []
    for key, read in (("mission", None), ("geoFence", _fence_items), ("rallyPoints", _rally_items)):
        try:
            if read is None:
                mission = doc.get("mission") or {}
                raw = mission.get("items") if isinstance(mission, dict) else None
                if not isinstance(raw, list):
                    raise ValueError("mission.items must be a list")
                items = []
                for i, it in enumerate(raw):
                    try:
                        items.append(_plan_item(it))
                    except ValueError as exc:
                        raise ValueError(f"item {i}: {exc}") from None
                parts.append(items)
            else:
                parts.append(read(doc.get(key) or {}))
        except (ValueError, TypeError, AttributeError) as exc:
            raise MissionFileError(f"{path}: {key}: {exc}") from None
    return Plan(*parts)


def is_plan(path: str | Path) -> bool:
    """The file is JSON (a QGroundControl plan, :func:`load_plan`) rather than YAML or WPL."""
    try:
        return Path(path).read_text().lstrip().startswith("{")
    except (OSError, UnicodeDecodeError):
        return False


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


__all__ = ["Item", "MissionFileError", "Plan", "is_plan", "load", "load_plan", "LOCAL_SCALE", "UNSET"]
