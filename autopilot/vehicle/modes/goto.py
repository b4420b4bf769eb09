"""Go to a point (DO_REPOSITION, PX4's Hold with a reposition): one straight leg of the navigator
(:mod:`autopilot.vehicle.navigation`) to the target, then a hold at its end. Reported as HOLD, as
PX4 reports it. Pure."""

from __future__ import annotations

import math

import numpy as np

from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, Level, Outcome
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch

MAX_REPOSITION_M = 10_000.0  # horizontal distance from home a go-to may ask for
MIN_REPOSITION_ALT_M = 0.5  # above home: lower would fly into the ground
MAX_REPOSITION_ALT_M = 1000.0  # above home


class GotoMode(FlightMode):
    """State HOLD flying a go-to's leg (module docstring); :meth:`plan` checks the request."""

    name = "goto"
    state = FlightState.HOLD
    word = "go to"
    retry_accepted = False  # a new target: a new leg

    def __init__(self) -> None:
        super().__init__()
        self._request = (np.zeros(3), None, None)

    def plan(
        self, ctx: ModeContext, target_ned_m, speed_m_s: float | None = None, yaw_rad: float | None = None
    ) -> Decision:
        """Go to ``target_ned_m`` [m, NED; a NaN component keeps the vehicle's] at ``speed_m_s``
        [m/s] horizontally (None, -1, 0: the cruise speed), turning to ``yaw_rad`` (None: keep).
        Refused: nothing changes."""
        problem = ctx.navigator.speed_problem(speed_m_s)
        if problem is not None:
            return Decision(Outcome.DENIED, f"go to denied: {problem}")
        target = np.array(target_ned_m, dtype=float)
        if target.shape != (3,) or np.any(np.isinf(target)):
            return Decision(Outcome.DENIED, "go to denied: the target is not a point")
        keep = np.isnan(target)
        target[keep] = np.asarray(ctx.vehicle.position_ned_m, dtype=float)[keep]
        home = ctx.home_ned_m
        if math.hypot(*(target[:2] - home[:2])) > MAX_REPOSITION_M:
            return Decision(Outcome.DENIED, f"go to denied: more than {MAX_REPOSITION_M:g} m from home")
        if not MIN_REPOSITION_ALT_M <= home[2] - target[2] <= MAX_REPOSITION_ALT_M:
            return Decision(
                Outcome.DENIED,
                f"go to denied: {home[2] - target[2]:.1f} m above home, not in "
                f"[{MIN_REPOSITION_ALT_M:g}, {MAX_REPOSITION_ALT_M:g}] m",
            )
        if yaw_rad is not None and not math.isfinite(yaw_rad):
            return Decision(Outcome.DENIED, "go to denied: yaw not finite")
        self._request = (target, speed_m_s, yaw_rad)
        return ACCEPTED

    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        target, speed_m_s, yaw_rad = self._request
        self.trajectory = ctx.navigator.reposition(ctx.t_s, ctx.vehicle, target, speed_m_s, yaw_rad)
        ctx.emit(Level.INFO, f"go to N {target[0]:.1f} E {target[1]:.1f} D {target[2]:.1f} m, then hold")
        return None

    def going(self, ctx: ModeContext) -> bool:
        """The leg is still being flown (a Hold now stops where the vehicle is)."""
        return ctx.navigator.active(self.trajectory) and ctx.t_s < self.trajectory.t_end_s

    def update(self, ctx: ModeContext) -> Switch | None:
        nav = ctx.navigator
        if nav.active(self.trajectory):
            leg = nav.advance(ctx.t_s, ctx.vehicle)
            if leg is not None:
                self.trajectory = leg
        return None
