"""Hold (PX4's AUTO.LOITER): stay at a point facing a heading. Entered by an operator's Hold, at
the end of a takeoff, an upload or a mission, on arming in the air, and by failsafes (a geofence
breach holds at the last point found inside). Pure."""

from __future__ import annotations

import numpy as np

from autopilot.vehicle.decisions import FlightState
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch, hold_path


class HoldMode(FlightMode):
    """State HOLD at :attr:`position_ned_m` [m, NED] facing :attr:`yaw_rad` [rad], given by
    :meth:`at` (None: where the vehicle is, as it faces)."""

    name = "hold"
    state = FlightState.HOLD

    def __init__(self) -> None:
        super().__init__()
        self.position_ned_m: np.ndarray | None = None
        self.yaw_rad: float | None = None

    def at(self, position_ned_m=None, yaw_rad: float | None = None) -> None:
        self.position_ned_m = None if position_ned_m is None else np.array(position_ned_m, dtype=float)
        self.yaw_rad = yaw_rad

    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        self.trajectory = hold_path(ctx, self.position_ned_m, self.yaw_rad)
        return None
