"""Geofence and rally points (PX4's semantics), for the commander. Pure: no sockets, no clocks.

Fence (MISSION_TYPE_FENCE items, decoded by the MAVLink side into :class:`FenceItem`):

* polygons: runs of NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION items, each carrying the
  vertex count of its polygon (param1): a run is exactly that many consecutive vertices of one
  kind and count (at least 3); circles: NAV_FENCE_CIRCLE_INCLUSION / _EXCLUSION, radius
  (param1) >= 0 [m] (0: an empty area, as PX4 stores it: MAVSDK's geofence example sends one).
* the vehicle is inside the fence when it is outside every exclusion area and, if there are
  inclusion areas, inside at least one of them (PX4's Geofence::checkPolygons), horizontally;
  GF_MAX_HOR_DIST [m] from home and GF_MAX_VER_DIST [m] above home (0 = off) bound it too.
* a breach (the vehicle was inside, now it is not) is told once (a STATUSTEXT) and GF_ACTION is
  taken: 0 none, 1 warning only, 2 Hold (at the last position found inside: the vehicle comes
  back in), 3 Return, 4 flight termination (motors off), 5 Land. Inside again for
  :data:`REARM_S`, it is said, and a new breach acts again.

Arming outside the fence's areas is denied (PX4's pre-arm check), unless GF_ACTION is 0.

Rally points (MISSION_TYPE_RALLY, NAV_RALLY_POINT): RTL goes to the nearest of home and the rally
points (horizontally, PX4's RTL_TYPE 0 "closest safe point") and lands there.

:func:`build_fence` checks a whole upload: :class:`FenceError` with the item and the reason.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, Level, Outcome
from sitl_common.params import ParamSpec, read_param

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "GF_ACTION",
        2,
        0,
        5,
        "",
        "Geofence breach action.",
        type="int",
        values={0: "none", 1: "warning", 2: "hold", 3: "return", 4: "terminate", 5: "land"},
    ),
    ParamSpec("GF_MAX_HOR_DIST", 0.0, 0.0, 10_000.0, "m", "Geofence: largest horizontal distance from home; 0 = off."),
    ParamSpec("GF_MAX_VER_DIST", 0.0, 0.0, 10_000.0, "m", "Geofence: largest height above home; 0 = off."),
)
ACTION_NONE, ACTION_WARN, ACTION_HOLD, ACTION_RTL, ACTION_TERMINATE, ACTION_LAND = range(6)
MAX_FENCE_ITEMS = 256
MAX_RALLY_POINTS = 32
MAX_CIRCLE_RADIUS_M = 100_000.0
REARM_S = 1.0  # inside again this long ends a breach (the next one acts again): no chatter at the edge
_SPECS = {s.name: s for s in PARAMS}


class FenceItem(NamedTuple):
    """One fence item in local NED: kind 'polygon' or 'circle', inclusion or not, the point
    (north, east) [m], ``vertex_count`` the polygon's vertex count (polygons) or ``radius_m`` (circles)."""

    kind: str
    inclusion: bool
    north_m: float
    east_m: float
    vertex_count: int = 0  # not ``count``: that is tuple.count
    radius_m: float = 0.0


class FenceError(ValueError):
    """A fence upload that is not one (the message names the item)."""


class Area(NamedTuple):
    inclusion: bool
    vertices: np.ndarray | None  # (n, 2) north, east [m] (polygons)
    centre: tuple | None  # (north, east) [m] (circles)
    radius_m: float = 0.0

    def contains(self, north_m: float, east_m: float) -> bool:
        if self.vertices is None:
            c = self.centre
            return c is not None and math.hypot(north_m - c[0], east_m - c[1]) < self.radius_m
        v = self.vertices
        inside = False
        j = len(v) - 1
        for i in range(len(v)):  # even-odd rule
            (ni, ei), (nj, ej) = v[i], v[j]
            if (ei > east_m) != (ej > east_m) and north_m < (nj - ni) * (east_m - ei) / (ej - ei) + ni:
                inside = not inside
            j = i
        return inside


def build_fence(items: list[FenceItem]) -> list[Area]:
    """The areas of a whole fence upload; :class:`FenceError` names the first bad item."""
    if len(items) > MAX_FENCE_ITEMS:
        raise FenceError(f"fence of {len(items)} items: at most {MAX_FENCE_ITEMS}")
    areas, i = [], 0
    while i < len(items):
        it = items[i]
        if it.kind == "circle":
            if not (math.isfinite(it.radius_m) and 0.0 <= it.radius_m <= MAX_CIRCLE_RADIUS_M):
                raise FenceError(f"fence item {i}: circle radius {it.radius_m:g} m not in [0, {MAX_CIRCLE_RADIUS_M:g}]")
            areas.append(Area(it.inclusion, None, (it.north_m, it.east_m), it.radius_m))
            i += 1
            continue
        n = it.vertex_count
        if n < 3:
            raise FenceError(f"fence item {i}: a polygon needs at least 3 vertices, param1 says {n}")
        run = items[i : i + n]
        if len(run) < n or any(r.kind != "polygon" or r.vertex_count != n or r.inclusion != it.inclusion for r in run):
            raise FenceError(f"fence item {i}: polygon of {n} vertices: the next {n} items are not all its vertices")
        areas.append(Area(it.inclusion, np.array([(r.north_m, r.east_m) for r in run]), None))
        i += n
    return areas


def breach(areas: Sequence[Area], position_ned_m, home_ned_m, max_hor_m: float, max_ver_m: float) -> str | None:
    """Why ``position_ned_m`` is outside the fence (module docstring), or None."""
    n, e, d = (float(c) for c in position_ned_m)
    if max_hor_m > 0 and math.hypot(n - home_ned_m[0], e - home_ned_m[1]) > max_hor_m:
        return f"more than GF_MAX_HOR_DIST = {max_hor_m:g} m from home"
    if max_ver_m > 0 and home_ned_m[2] - d > max_ver_m:
        return f"more than GF_MAX_VER_DIST = {max_ver_m:g} m above home"
    for a in areas:
        if not a.inclusion and a.contains(n, e):
            return "inside an exclusion area"
    inclusions = [a for a in areas if a.inclusion]
    if inclusions and not any(a.contains(n, e) for a in inclusions):
        return "outside the inclusion areas"
    return None


def nearest_safe_point(position_ned_m, home_ned_m, rally_ned_m) -> np.ndarray:
    """Home or the rally point [m, NED] horizontally nearest the vehicle (RTL's destination)."""
    best = np.asarray(home_ned_m, dtype=float)
    p = np.asarray(position_ned_m, dtype=float)
    dist = math.hypot(*(p[:2] - best[:2]))
    for r in rally_ned_m:
        r = np.asarray(r, dtype=float)
        dr = math.hypot(*(p[:2] - r[:2]))
        if dr < dist:
            best, dist = r, dr
    return best


class FenceGuard:
    """The commander's fence and rally points (module docstring): :meth:`set_fence`,
    :meth:`set_rally`, :meth:`_check_fence` (each control step in flight); RTL's destination is
    :func:`nearest_safe_point` of the rally points.
    ``fence_breaches``: (time [s], reason) of every breach, for the report."""

    fence_areas: tuple = ()
    rally_ned_m: tuple = ()
    fence_breaches: tuple = ()
    _fence_out = False  # breached, not yet back inside for REARM_S
    _fence_inside_since: float | None = None  # inside again since [s]
    _fence_last_inside = None  # the last position found inside [m, NED]: where Hold stops

    if TYPE_CHECKING:  # the Commander's members this mixin uses (autopilot.vehicle.commander)
        params: Mapping[str, float]
        home_ned_m: np.ndarray
        state: FlightState

        def _event(self, level: Level, text: str) -> None: ...

        def _hold_here(self, now_s: float, vehicle, position=None) -> None: ...

        def rtl(self, now_s: float, vehicle) -> Decision: ...

        def _start_land(self, now_s: float, v, why: str) -> None: ...

        def _disarm(self, now_s: float, why: str, level: Level = Level.INFO) -> None: ...

    def set_fence(self, items: list[FenceItem]):
        """A whole fence upload (empty: no fence); DENIED with the reason, nothing changed."""
        try:
            areas = build_fence(items)
        except FenceError as exc:
            return Decision(Outcome.DENIED, str(exc))
        self.fence_areas = tuple(areas)
        self._fence_out = False
        return ACCEPTED

    def set_rally(self, points_ned_m: list):
        """The rally points [m, NED] (empty: none)."""
        if len(points_ned_m) > MAX_RALLY_POINTS:
            return Decision(Outcome.DENIED, f"{len(points_ned_m)} rally points: at most {MAX_RALLY_POINTS}")
        self.rally_ned_m = tuple(np.array(p, dtype=float) for p in points_ned_m)
        return ACCEPTED

    @property
    def fence_status(self) -> tuple[bool, bool]:
        """(a fence is set: areas or GF_MAX_*_DIST, breached now) for SYS_STATUS."""
        on = bool(self.fence_areas) or any(
            float(read_param(_SPECS[n], self.params)) > 0 for n in ("GF_MAX_HOR_DIST", "GF_MAX_VER_DIST")
        )
        return on, on and self._fence_out

    def fence_arm_problem(self, v) -> str | None:
        """PX4's pre-arm check: outside the fence (with GF_ACTION not 0) the vehicle may not arm.
        Home is where it would arm, so only the areas count (not the distances from home)."""
        if not self.fence_areas or int(read_param(_SPECS["GF_ACTION"], self.params)) == ACTION_NONE:
            return None
        why = breach(self.fence_areas, v.position_ned_m, v.position_ned_m, 0.0, 0.0)
        return None if why is None else f"vehicle {why} of the geofence"

    def _check_fence(self, now_s: float, v) -> None:
        max_h = float(read_param(_SPECS["GF_MAX_HOR_DIST"], self.params))
        max_v = float(read_param(_SPECS["GF_MAX_VER_DIST"], self.params))
        if not (self.fence_areas or max_h > 0 or max_v > 0):
            self._fence_out = False
            return
        why = breach(self.fence_areas, v.position_ned_m, self.home_ned_m, max_h, max_v)
        if why is None:
            self._fence_last_inside = np.array(v.position_ned_m, dtype=float)
            if self._fence_out:
                if self._fence_inside_since is None:
                    self._fence_inside_since = now_s
                elif now_s - self._fence_inside_since >= REARM_S:
                    self._fence_out = False
                    self._event(Level.INFO, "geofence: back inside")
            return
        self._fence_inside_since = None
        if self._fence_out:
            return
        self._fence_out = True
        self.fence_breaches = (*self.fence_breaches, (now_s, why))
        action = int(read_param(_SPECS["GF_ACTION"], self.params))
        words = {ACTION_HOLD: ": holding", ACTION_RTL: ": returning", ACTION_TERMINATE: ": flight terminated",
                 ACTION_LAND: ": landing"}.get(action, "")  # fmt: skip
        self._event(Level.CRITICAL, f"geofence breached: {why}{words}")
        if action == ACTION_HOLD:  # also in HOLD (a go-to's leg is flown in HOLD): stop at the last inside point
            self._hold_here(now_s, v, self._fence_last_inside)
        elif action == ACTION_RTL and self.state is not FlightState.RTL:
            self.rtl(now_s, v)
        elif action == ACTION_LAND and self.state is not FlightState.LAND:
            self._start_land(now_s, v, "geofence: landing")
        elif action == ACTION_TERMINATE:
            self._disarm(now_s, "geofence: motors off")
