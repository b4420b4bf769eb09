"""Land (PX4's AUTO.LAND): a descent at NAV_LAND_SPEED from where the vehicle is into the ground,
then, landed (:class:`LandingWatch`) for COM_DISARM_LAND, disarm. The landing path and the
landing watch are also RTL's and a mission's last phase. Pure.

The descent goes to :data:`LAND_BELOW_HOME_M` below home (the reference keeps pressing the
vehicle onto the ground), or, when home was set in the air (the ground unknown),
:data:`LAND_FROM_AIR_M` below the vehicle.
"""

from __future__ import annotations

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.vehicle.decisions import FlightState, LandedState
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch
from autopilot.vehicle.paths import ramp_path
from sitl_common.params import ParamSpec
from sitl_common.rotation import yaw_of

COM_DISARM_LAND = ParamSpec(
    "COM_DISARM_LAND", 1.0, 0.1, 20.0, "s", "Landing: still on the ground this long counts as landed, then disarm."
)
NAV_LAND_SPEED = ParamSpec("NAV_LAND_SPEED", 0.7, 0.1, 3.0, "m/s", "Descent speed of the landing path.")

LAND_BELOW_HOME_M = 1.0
LAND_FROM_AIR_M = 100.0  # descent depth when home was set in the air (ground unknown)
LAND_SETTLE_S = 0.5  # a landing younger than this (since the mode's activation) is never judged landed
LANDED_TEXT = "landed: disarmed"


def land_path(ctx: ModeContext, xy_ned_m=None) -> Trajectory:
    """Down at NAV_LAND_SPEED from the vehicle (above ``xy_ned_m`` when given) into the ground."""
    v = ctx.vehicle
    p0 = np.array(v.position_ned_m, dtype=float)
    if xy_ned_m is not None:
        p0[:2] = xy_ned_m
    z_end = (ctx.home_ned_m[2] + LAND_BELOW_HOME_M) if ctx.home_on_ground else p0[2] + LAND_FROM_AIR_M
    z_end = max(z_end, p0[2] + LAND_BELOW_HOME_M)
    return ramp_path(p0, np.array([p0[0], p0[1], z_end]), ctx.param(NAV_LAND_SPEED), ctx.t_s, yaw_of(v.q_wxyz))


class LandingWatch:
    """Still and held by the ground (the land detector's) for COM_DISARM_LAND: landed."""

    def __init__(self) -> None:
        self.still_since_s: float | None = None

    def reset(self) -> None:
        self.still_since_s = None

    def landed(self, ctx: ModeContext, trajectory: Trajectory, since_s: float) -> bool:
        """One step of a landing along ``trajectory`` in a mode active since ``since_s`` [s]."""
        if not ctx.state_ok:  # a frozen last good state looks still: never disarm on it
            self.still_since_s = None
            return False
        v, now_s, ld = ctx.vehicle, ctx.t_s, ctx.land_detector
        speed = float(np.linalg.norm(v.velocity_ned_m_s))
        ref_z = trajectory.sample(now_s).position_ned_m[2]
        held = ld.held_by_ground(ref_z, v.position_ned_m[2])
        if ld.still(speed) and held and now_s - since_s > LAND_SETTLE_S:
            if self.still_since_s is None:
                self.still_since_s = now_s
            elif now_s - self.still_since_s >= ctx.param(COM_DISARM_LAND):
                return True
        else:
            self.still_since_s = None
        return False


class LandMode(FlightMode):
    """State LAND (module docstring). Its activation tells nothing: who asked says why."""

    name = "land"
    state = FlightState.LAND
    PARAMS = (COM_DISARM_LAND, NAV_LAND_SPEED)

    def __init__(self) -> None:
        super().__init__()
        self.watch = LandingWatch()

    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        self.watch.reset()
        self.trajectory = land_path(ctx)
        return None

    def update(self, ctx: ModeContext) -> Switch | None:
        if self.watch.landed(ctx, self.trajectory, self.since_s):
            return Switch(FlightState.DISARMED, LANDED_TEXT)
        return None

    @property
    def landed_state(self) -> LandedState:
        return LandedState.LANDING
