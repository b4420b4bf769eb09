"""Return to launch (PX4's AUTO.RTL): to a destination (home, or the nearest rally point:
:func:`autopilot.vehicle.geofence.nearest_safe_point`) along the navigator's legs (climb, over it, descend:
:mod:`autopilot.vehicle.navigation`), then the landing path down from the destination's
horizontal position and the landing's disarm (as Land: landed for COM_DISARM_LAND). Pure."""

from __future__ import annotations

import math

import numpy as np

from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, LandedState, Level
from autopilot.vehicle.geofence import nearest_safe_point
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch
from autopilot.vehicle.modes.land import LANDED_TEXT, LandingWatch, land_path


class RtlMode(FlightMode):
    """State RTL (module docstring); :meth:`plan` chooses the destination [m, NED]."""

    name = "rtl"
    state = FlightState.RTL
    word = "return to launch"
    unready = "no vehicle state or home yet"

    def __init__(self) -> None:
        super().__init__()
        self.destination_ned_m = np.zeros(3)
        self.watch = LandingWatch()
        self.landing = False

    def plan(self, ctx: ModeContext, rally_ned_m=()) -> Decision:
        """Go to the nearest of home and ``rally_ned_m`` [m, NED], at home's height."""
        best = nearest_safe_point(ctx.vehicle.position_ned_m, ctx.home_ned_m, rally_ned_m)
        self.destination_ned_m = np.array([best[0], best[1], ctx.home_ned_m[2]])
        return ACCEPTED

    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        self.watch.reset()
        self.landing = False  # the last phase: the landing path (no more legs)
        v, dest = ctx.vehicle, self.destination_ned_m
        self.trajectory = ctx.navigator.rtl(ctx.t_s, v, dest)
        dist = math.hypot(*(v.position_ned_m[:2] - dest[:2]))
        to = "home" if np.allclose(dest[:2], ctx.home_ned_m[:2]) else "rally point"
        ctx.emit(Level.INFO, f"return to launch: {dist:.1f} m to {to}")
        return None

    def update(self, ctx: ModeContext) -> Switch | None:
        nav = ctx.navigator
        if nav.active(self.trajectory):
            leg = nav.advance(ctx.t_s, ctx.vehicle)
            if leg is not None:
                self.trajectory = leg
            elif nav.finished:
                self.trajectory = land_path(ctx, self.destination_ned_m[:2])
                self.watch.reset()
                self.landing = True
                ctx.emit(Level.INFO, "return to launch: landing")
        elif self.watch.landed(ctx, self.trajectory, self.since_s):
            return Switch(FlightState.DISARMED, LANDED_TEXT)
        return None

    @property
    def landed_state(self) -> LandedState:
        return LandedState.LANDING if self.landing else LandedState.IN_AIR
