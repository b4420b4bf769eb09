"""Mission (PX4's AUTO.MISSION): the uploaded items (:mod:`autopilot.vehicle.mission`) flown one
after the other, each a leg of :func:`autopilot.vehicle.legs.straight_leg`. Pure.

Started on the ground (armed), the mission first climbs to MIS_TAKEOFF_ALT unless its current
item is a TAKEOFF. An item is reached when its leg's time is over and the vehicle is within its
acceptance radius (0: NAV_ACC_RAD), or :data:`~autopilot.vehicle.navigation.LEG_GRACE_S` later in
any case; then it stays ``hold_s``. A SPEED item changes the navigator's speeds and goes on at
once; an RTL item hands over to Return; a LAND item lands there and disarms. After the last item
the vehicle holds where it is (mode Hold). What the MAVLink side reports is queued in
:attr:`MissionMode.events`: ('current', seq) and ('reached', seq), the newest
:data:`MAX_EVENTS`.
"""

from __future__ import annotations

import numpy as np

from autopilot.laws.types import VehicleState
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, LandedState, Level, Outcome
from autopilot.vehicle.legs import straight_leg
from autopilot.vehicle.mission import MAX_ITEMS, ItemKind, MissionItem, item_problem
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch
from autopilot.vehicle.modes.land import LANDED_TEXT, LandingWatch, land_path
from autopilot.vehicle.modes.takeoff import MIS_TAKEOFF_ALT
from autopilot.vehicle.navigation import LEG_GRACE_S, Navigator
from sitl_common.rotation import yaw_of

MAX_EVENTS = 64


class MissionMode(FlightMode):
    """State MISSION (module docstring). The plan (:attr:`items`, :attr:`current`) outlives the
    mode's activations; :meth:`plan` says whether it starts on the ground."""

    name = "mission"
    state = FlightState.MISSION
    word = "mission"

    def __init__(self) -> None:
        super().__init__()
        self.items: list[MissionItem] = []
        self.current = 0
        self.events: list[tuple[str, int]] = []
        self.phase = ""  # 'climb' (implicit takeoff), 'leg', 'hold', 'land'
        self.target_ned_m: np.ndarray | None = None  # the current leg's end [m, NED]
        self._hold_until_s = 0.0
        self._from_ground = False
        self.watch = LandingWatch()

    def _event(self, kind: str, seq: int) -> None:
        self.events.append((kind, int(seq)))
        if len(self.events) > MAX_EVENTS:
            del self.events[:-MAX_EVENTS]

    # ------------------------------------------------------------------ the plan
    def load(self, items: list[MissionItem], home_ned_m, navigator: Navigator) -> Decision:
        """A whole uploaded mission (an empty one clears it); refused: nothing changes."""
        if len(items) > MAX_ITEMS:
            return Decision(Outcome.DENIED, f"mission upload denied: more than {MAX_ITEMS} items")
        for k, item in enumerate(items):
            problem = item_problem(item, home_ned_m)
            if problem is None and item.kind is ItemKind.SPEED:  # checked now, not when reached in flight
                problem = navigator.change_speed_problem(item.speed_type, item.speed_m_s)
            if problem is not None:
                return Decision(Outcome.DENIED, f"mission item {k} ({item.kind.value}) denied: {problem}")
        self.items = list(items)
        self.current = 0
        self._event("current", 0)
        return ACCEPTED

    def set_current(self, seq: int) -> Decision:
        n = len(self.items)
        if not 0 <= seq < n:
            return Decision(Outcome.DENIED, f"mission current denied: item {seq} not in 0..{n - 1}")
        self.current = int(seq)
        self._event("current", seq)
        return ACCEPTED

    def jump(self, ctx: ModeContext) -> Switch | None:
        """While active: fly the current item from where the vehicle is (after :meth:`set_current`)."""
        return self._start_item(ctx, ctx.vehicle.position_ned_m)

    def refusal(self, state: FlightState) -> Decision | None:
        if not self.items:
            return Decision(Outcome.DENIED, "mission denied: no mission uploaded")
        if state is FlightState.DISARMED:
            return Decision(Outcome.DENIED, "mission denied: disarmed, arm first")
        return None

    def plan(self, ctx: ModeContext, from_ground: bool = False) -> Decision:
        """The next activation starts on the ground (armed) or in the air."""
        if self.current >= len(self.items):
            self.current = 0
        self._from_ground = from_ground
        return ACCEPTED

    # ------------------------------------------------------------------ flying it
    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        self.trajectory = None
        self.watch.reset()
        v = ctx.vehicle
        ctx.emit(Level.INFO, f"mission: {len(self.items)} items from item {self.current}")
        self._event("current", self.current)
        if self._from_ground and self.items[self.current].kind is not ItemKind.TAKEOFF:
            p = np.array(v.position_ned_m, dtype=float)
            up = np.array([p[0], p[1], ctx.home_ned_m[2] - ctx.param(MIS_TAKEOFF_ALT)])
            self._leg(ctx, v, p, up, None)
            self.phase = "climb"
            return None
        return self._start_item(ctx, v.position_ned_m)

    def _leg(self, ctx: ModeContext, v: VehicleState, p0, target, yaw) -> None:
        self.target_ned_m = np.asarray(target, dtype=float)
        self.trajectory = straight_leg(
            p0, target, ctx.navigator.limits(), ctx.t_s, yaw_of(v.q_wxyz), yaw, v.velocity_ned_m_s
        )
        self.phase = "leg"

    def _start_item(self, ctx: ModeContext, p_from) -> Switch | None:
        """Begin the current item from ``p_from`` (the previous target, or the vehicle)."""
        while self.current < len(self.items):
            item = self.items[self.current]
            if item.kind is not ItemKind.SPEED:
                break
            d = ctx.navigator.change_speed(item.speed_type, item.speed_m_s)
            if not d.accepted:
                ctx.emit(Level.WARNING, f"mission item {self.current}: {d.reason}")
            self._next()
        else:
            return Switch(FlightState.HOLD, "mission finished: holding")
        if item.kind is ItemKind.RTL:
            self._next()
            return Switch(FlightState.RTL)
        p_from = np.asarray(p_from, dtype=float)
        target = np.array(item.position_ned_m, dtype=float)
        keep = np.isnan(target)
        target[keep] = p_from[keep]
        if item.kind is ItemKind.TAKEOFF:
            target[:2] = p_from[:2]
        if item.kind is ItemKind.LAND:
            target[2] = p_from[2]  # there at this altitude, then down
        self._leg(ctx, ctx.vehicle, p_from, target, item.yaw_rad)
        return None

    def _next(self) -> None:
        """The current item is reached: on to the next."""
        self._event("reached", self.current)
        self.current += 1
        self._event("current", self.current)

    def update(self, ctx: ModeContext) -> Switch | None:
        now_s, v = ctx.t_s, ctx.vehicle
        if self.phase == "land":
            return (
                Switch(FlightState.DISARMED, LANDED_TEXT)
                if self.watch.landed(ctx, self.trajectory, self.since_s)
                else None
            )
        if self.phase == "hold":
            if now_s >= self._hold_until_s:
                self.current += 1
                self._event("current", self.current)
                return self._start_item(ctx, self.target_ned_m)
            return None
        end = self.trajectory.t_end_s
        if now_s < end:
            return None
        item = self.items[self.current] if self.current < len(self.items) else None
        radius = item.acceptance_m if item is not None and item.acceptance_m > 0 else ctx.navigator.acceptance_m
        near = float(np.linalg.norm(v.position_ned_m - self.target_ned_m)) < radius
        if not (near or now_s > end + LEG_GRACE_S):
            return None
        if self.phase == "climb":
            return self._start_item(ctx, self.target_ned_m)
        if item.kind is ItemKind.LAND:
            self._event("reached", self.current)
            self.trajectory = land_path(ctx, self.target_ned_m[:2])
            self.watch.reset()
            self.phase = "land"
            ctx.emit(Level.INFO, f"mission item {self.current}: landing")
        elif item.hold_s > 0.0:
            self._event("reached", self.current)
            self.phase = "hold"
            self._hold_until_s = now_s + item.hold_s
        else:
            self._next()
            return self._start_item(ctx, self.target_ned_m)
        return None

    @property
    def landed_state(self) -> LandedState:
        return {"climb": LandedState.TAKEOFF, "land": LandedState.LANDING}.get(self.phase, LandedState.IN_AIR)
