"""Missions (PX4's AUTO.MISSION): a list of items flown one after the other by the selected
controller, each a leg of :func:`autopilot.vehicle.legs.straight_leg` (the trajectory built from
the items). A mixin of :class:`autopilot.vehicle.commander.Commander`. Pure.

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

What the MAVLink side reports (MISSION_CURRENT, MISSION_ITEM_REACHED) is queued in
:attr:`mission_events` as ('current', seq) and ('reached', seq).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from autopilot.laws.types import VehicleState
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, Level, Outcome
from autopilot.vehicle.legs import straight_leg
from autopilot.vehicle.navigation import LEG_GRACE_S
from sitl_common.rotation import yaw_of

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


class MissionMode:
    """The mission of the commander (module docstring)."""

    def _mission_init(self) -> None:
        self.mission_items: list[MissionItem] = []
        self.mission_current = 0
        self.mission_events: list[tuple[str, int]] = []
        self._mis_phase = ""  # 'climb' (implicit takeoff), 'leg', 'hold', 'land'
        self._mis_target = None
        self._mis_hold_until = 0.0

    def _mis_event(self, kind: str, seq: int) -> None:
        self.mission_events.append((kind, int(seq)))
        if len(self.mission_events) > 64:
            del self.mission_events[:-64]

    # ------------------------------------------------------------------ the plan
    def set_mission(self, items: list[MissionItem]) -> Decision:
        """A whole uploaded mission (an empty one clears it)."""
        if self.state is FlightState.MISSION:
            return Decision(Outcome.DENIED, "mission upload denied: flying the mission, switch to Hold first")
        if len(items) > MAX_ITEMS:
            return Decision(Outcome.DENIED, f"mission upload denied: more than {MAX_ITEMS} items")
        for k, item in enumerate(items):
            problem = item_problem(item, self.home_ned_m)
            if problem is None and item.kind is ItemKind.SPEED:  # checked now, not when reached in flight
                problem = self.navigator.change_speed_problem(item.speed_type, item.speed_m_s)
            if problem is not None:
                return Decision(Outcome.DENIED, f"mission item {k} ({item.kind.value}) denied: {problem}")
        self.mission_items = list(items)
        self.mission_current = 0
        self._mis_event("current", 0)
        return ACCEPTED

    def clear_mission(self, now_s: float) -> Decision:
        if self.state is FlightState.MISSION:
            self._hold_here(now_s, None)
            self._event(Level.INFO, "mission cleared: holding")
        self.mission_items = []
        self.mission_current = 0
        self._mis_event("current", 0)
        return ACCEPTED

    def set_mission_current(self, now_s: float, vehicle: VehicleState | None, seq: int) -> Decision:
        n = len(self.mission_items)
        if not 0 <= seq < n:
            return Decision(Outcome.DENIED, f"mission current denied: item {seq} not in 0..{n - 1}")
        self.mission_current = int(seq)
        self._mis_event("current", seq)
        v = self._vehicle_or(vehicle)
        if self.state is FlightState.MISSION and v is not None:
            self._mis_start_item(now_s, v, v.position_ned_m)
        return ACCEPTED

    # ------------------------------------------------------------------ flying it
    def start_mission(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        if self.state is FlightState.MISSION:
            return ACCEPTED
        if not self.mission_items:
            return Decision(Outcome.DENIED, "mission denied: no mission uploaded")
        if self.state is FlightState.DISARMED:
            return Decision(Outcome.DENIED, "mission denied: disarmed, arm first")
        v = self._vehicle_or(vehicle)
        if v is None:
            return Decision(Outcome.TEMPORARILY_REJECTED, "mission denied: no vehicle state")
        if self.mission_current >= len(self.mission_items):
            self.mission_current = 0
        on_ground = self.state is FlightState.ARMED
        self._enter(FlightState.MISSION, now_s, None)
        self._event(Level.INFO, f"mission: {len(self.mission_items)} items from item {self.mission_current}")
        self._mis_event("current", self.mission_current)
        if on_ground and self.mission_items[self.mission_current].kind is not ItemKind.TAKEOFF:
            p = np.array(v.position_ned_m, dtype=float)
            up = np.array([p[0], p[1], self.home_ned_m[2] - float(self._p("MIS_TAKEOFF_ALT"))])
            self._mis_leg(now_s, v, p, up, None)
            self._mis_phase = "climb"
        else:
            self._mis_start_item(now_s, v, v.position_ned_m)
        return ACCEPTED

    def _mis_leg(self, now_s: float, v: VehicleState, p0, target, yaw) -> None:
        self._mis_target = np.asarray(target, dtype=float)
        self.trajectory = straight_leg(
            p0, target, self.navigator.limits(), now_s, yaw_of(v.q_wxyz), yaw, v.velocity_ned_m_s
        )
        self._mis_phase = "leg"

    def _mis_start_item(self, now_s: float, v: VehicleState, p_from) -> None:
        """Begin the current item from ``p_from`` (the previous target, or the vehicle)."""
        while self.mission_current < len(self.mission_items):
            item = self.mission_items[self.mission_current]
            if item.kind is ItemKind.SPEED:
                d = self.navigator.change_speed(item.speed_type, item.speed_m_s)
                if not d.accepted:
                    self._event(Level.WARNING, f"mission item {self.mission_current}: {d.reason}")
                self._mis_event("reached", self.mission_current)
                self.mission_current += 1
                self._mis_event("current", self.mission_current)
                continue
            break
        else:
            self._event(Level.INFO, "mission finished: holding")
            self._hold_here(now_s, v)
            return
        if item.kind is ItemKind.RTL:
            self._mis_event("reached", self.mission_current)
            self.mission_current += 1
            self._mis_event("current", self.mission_current)
            self.rtl(now_s, v)
            return
        p_from = np.asarray(p_from, dtype=float)
        target = np.array(item.position_ned_m, dtype=float)
        keep = np.isnan(target)
        target[keep] = p_from[keep]
        if item.kind is ItemKind.TAKEOFF:
            target[:2] = p_from[:2]
        if item.kind is ItemKind.LAND:
            target[2] = p_from[2]  # there at this altitude, then down
        self._mis_leg(now_s, v, p_from, target, item.yaw_rad)

    def _update_mission(self, now_s: float, v: VehicleState) -> None:
        """One control step of the mission."""
        phase = self._mis_phase
        if phase == "land":
            self._check_landed(now_s, v)
            return
        if phase == "hold":
            if now_s >= self._mis_hold_until:
                self._mis_next(now_s, v)
            return
        traj = self.trajectory
        end = traj.t_end_s
        if now_s < end:
            return
        item = self.mission_items[self.mission_current] if self.mission_current < len(self.mission_items) else None
        radius = item.acceptance_m if item is not None and item.acceptance_m > 0 else self.navigator.acceptance_m
        near = float(np.linalg.norm(v.position_ned_m - self._mis_target)) < radius
        if not (near or now_s > end + LEG_GRACE_S):
            return
        if phase == "climb":
            self._mis_start_item(now_s, v, self._mis_target)
            return
        self._mis_event("reached", self.mission_current)
        if item.kind is ItemKind.LAND:
            self.trajectory = self._land_path(now_s, v, self._mis_target[:2])
            self._still_since_s = None
            self._mis_phase = "land"
            self._event(Level.INFO, f"mission item {self.mission_current}: landing")
        elif item.hold_s > 0.0:
            self._mis_phase = "hold"
            self._mis_hold_until = now_s + item.hold_s
        else:
            self._mis_next(now_s, v)

    def _mis_next(self, now_s: float, v: VehicleState) -> None:
        self.mission_current += 1
        self._mis_event("current", self.mission_current)
        self._mis_start_item(now_s, v, self._mis_target)

    @property
    def mission_climbing(self) -> bool:
        """The climb from the ground a mission without a TAKEOFF item starts with."""
        return self.state is FlightState.MISSION and self._mis_phase == "climb"

    @property
    def mission_landing(self) -> bool:
        return self.state is FlightState.MISSION and self._mis_phase == "land"
