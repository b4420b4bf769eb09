"""Takeoff (PX4's AUTO.TAKEOFF): a climb straight up at NAV_TKO_SPEED to an altitude above home
(MIS_TAKEOFF_ALT unless the command gives one), then Hold at the target: once the climb's time is
over and the altitude is within NAV_ACC_RAD of the target, or :data:`TAKEOFF_GRACE_S` after it
in any case. Pure."""

from __future__ import annotations

import math

import numpy as np

from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, LandedState, Level, Outcome
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch
from autopilot.vehicle.paths import ramp_path
from sitl_common.params import ParamSpec
from sitl_common.rotation import yaw_of

MIS_TAKEOFF_ALT = ParamSpec(
    "MIS_TAKEOFF_ALT",
    2.5,
    0.5,
    100.0,
    "m",
    "Takeoff altitude above home when NAV_TAKEOFF gives none (PX4's name, used by MAVSDK).",
)
NAV_TKO_SPEED = ParamSpec("NAV_TKO_SPEED", 1.5, 0.2, 5.0, "m/s", "Climb speed of the takeoff path.")
NAV_ACC_RAD = ParamSpec(
    "NAV_ACC_RAD", 0.3, 0.05, 5.0, "m", "Takeoff: altitude within this of the target ends the takeoff (then hold)."
)

MAX_TAKEOFF_REL_M = 100.0
TAKEOFF_GRACE_S = 5.0  # after the climb's end, hold even if NAV_ACC_RAD was not reached


class TakeoffMode(FlightMode):
    """State TAKEOFF (module docstring); :meth:`plan` checks the altitude first."""

    name = "takeoff"
    state = FlightState.TAKEOFF
    PARAMS = (MIS_TAKEOFF_ALT, NAV_TKO_SPEED, NAV_ACC_RAD)
    word = "takeoff"

    def __init__(self) -> None:
        super().__init__()
        self.target_ned_m: np.ndarray | None = None
        self._alt_m = 0.0

    def refusal(self, state: FlightState) -> Decision | None:
        if state is FlightState.DISARMED:
            return Decision(Outcome.DENIED, "takeoff denied: disarmed, arm first")
        if state is not FlightState.ARMED:
            return Decision(Outcome.DENIED, f"takeoff denied: already flying ({state.value})")
        return None

    def plan(self, ctx: ModeContext, altitude_m: float | None, home_alt_amsl_m: float) -> Decision:
        """``altitude_m``: above home [m]; None/NaN = MIS_TAKEOFF_ALT. A value above 100 m that is
        within 100 m above the origin's AMSL altitude ``home_alt_amsl_m`` is read as AMSL
        (QGroundControl/PX4). Refused: nothing changes."""
        home = ctx.home_ned_m
        alt = ctx.param(MIS_TAKEOFF_ALT) if altitude_m is None or math.isnan(altitude_m) else float(altitude_m)
        if alt > MAX_TAKEOFF_REL_M and home_alt_amsl_m < alt <= home_alt_amsl_m + MAX_TAKEOFF_REL_M:
            alt -= home_alt_amsl_m - home[2]
        if not (0.0 < alt <= MAX_TAKEOFF_REL_M) or not math.isfinite(alt):
            return Decision(
                Outcome.DENIED, f"takeoff denied: altitude {altitude_m} m not in (0, {MAX_TAKEOFF_REL_M:g}] above home"
            )
        p0 = ctx.vehicle.position_ned_m
        target = np.array([p0[0], p0[1], home[2] - alt])
        if target[2] >= p0[2]:
            return Decision(Outcome.DENIED, f"takeoff denied: already above {alt:g} m")
        self.target_ned_m, self._alt_m = target, alt
        return ACCEPTED

    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        v = ctx.vehicle
        p0 = np.array(v.position_ned_m, dtype=float)
        self.trajectory = ramp_path(p0, self.target_ned_m, ctx.param(NAV_TKO_SPEED), ctx.t_s, yaw_of(v.q_wxyz))
        ctx.emit(Level.INFO, f"takeoff to {self._alt_m:.1f} m")
        return None

    def update(self, ctx: ModeContext) -> Switch | None:
        end, now_s = self.trajectory.t_end_s, ctx.t_s
        reached = abs(ctx.vehicle.position_ned_m[2] - self.target_ned_m[2]) < ctx.param(NAV_ACC_RAD)
        if now_s >= end and (reached or now_s > end + TAKEOFF_GRACE_S):
            return Switch(FlightState.HOLD, "takeoff complete: holding", position_ned_m=self.target_ned_m)
        return None

    @property
    def landed_state(self) -> LandedState:
        return LandedState.TAKEOFF
