"""The commander's automatic flights beyond take-off and landing: return to launch (state RTL),
go to a point (DO_REPOSITION: state HOLD flying a leg, then holding its end, as PX4's Hold does)
and the speed a ground station sets for them (DO_CHANGE_SPEED). A mixin of
:class:`autopilot.vehicle.commander.Commander` (it uses the commander's state, home and
``_enter``); the plans and legs are :mod:`autopilot.vehicle.navigation`'s. Pure.

RTL: to home or the nearest rally point if nearer (``rtl_destination``), the navigator's legs
(climb, over it, descend), then the commander's landing path down from
home's horizontal position, and the landing's disarm (as NAV_LAND: landed for COM_DISARM_LAND).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.laws.types import VehicleState
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, LandedState, Level, Outcome

MAX_REPOSITION_M = 10_000.0  # horizontal distance from home a go-to may ask for
MIN_REPOSITION_ALT_M = 0.5  # above home: lower would fly into the ground
MAX_REPOSITION_ALT_M = 1000.0  # above home


class AutoModes:
    """RTL, DO_REPOSITION and DO_CHANGE_SPEED of the commander (module docstring)."""

    def _not_flying(self, what: str) -> Decision | None:
        if self.state is FlightState.DISARMED:
            return Decision(Outcome.DENIED, f"{what} denied: disarmed")
        if self.state is FlightState.ARMED:
            return Decision(Outcome.DENIED, f"{what} denied: on the ground, take off first")
        return None

    def rtl(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        """Return to launch (:mod:`autopilot.vehicle.navigation`), land there, disarm."""
        if self.state is FlightState.RTL:
            return ACCEPTED
        refused = self._not_flying("return to launch")
        if refused is not None:
            return refused
        v = self._vehicle_or(vehicle)
        if v is None or not self.home_set:
            return Decision(Outcome.TEMPORARILY_REJECTED, "return to launch denied: no vehicle state or home yet")
        dest = self.rtl_destination(v)  # home, or a nearer rally point (autopilot.vehicle.geofence)
        self._rtl_dest_ned_m = dest
        traj = self.navigator.rtl(now_s, v, dest)
        self._enter(FlightState.RTL, now_s, traj)
        dist = math.hypot(*(v.position_ned_m[:2] - dest[:2]))
        to = "home" if np.allclose(dest[:2], self.home_ned_m[:2]) else "rally point"
        self._event(Level.INFO, f"return to launch: {dist:.1f} m to {to}")
        return ACCEPTED

    def reposition(
        self,
        now_s: float,
        vehicle: VehicleState | None,
        target_ned_m,
        speed_m_s: float | None = None,
        yaw_rad: float | None = None,
    ) -> Decision:
        """Go to ``target_ned_m`` [m, NED; a NaN component keeps the vehicle's] at ``speed_m_s``
        [m/s] horizontally (None, -1, 0: the cruise speed), turning to ``yaw_rad`` (None: keep),
        then hold there (mode Hold)."""
        refused = self._not_flying("go to")
        if refused is not None:
            return refused
        v = self._vehicle_or(vehicle)
        if v is None:
            return Decision(Outcome.TEMPORARILY_REJECTED, "go to denied: no vehicle state")
        problem = self.navigator.speed_problem(speed_m_s)
        if problem is not None:
            return Decision(Outcome.DENIED, f"go to denied: {problem}")
        target = np.array(target_ned_m, dtype=float)
        if target.shape != (3,) or np.any(np.isinf(target)):
            return Decision(Outcome.DENIED, "go to denied: the target is not a point")
        keep = np.isnan(target)
        target[keep] = np.asarray(v.position_ned_m, dtype=float)[keep]
        home = self.home_ned_m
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
        traj = self.navigator.reposition(now_s, v, target, speed_m_s, yaw_rad)
        self._enter(FlightState.HOLD, now_s, traj)
        self._event(Level.INFO, f"go to N {target[0]:.1f} E {target[1]:.1f} D {target[2]:.1f} m, then hold")
        return ACCEPTED

    def change_speed(
        self, now_s: float, vehicle: VehicleState | None, speed_type: float | None, speed_m_s: float | None
    ) -> Decision:
        """DO_CHANGE_SPEED (:meth:`Navigator.change_speed`); a leg being flown is rebuilt from
        the vehicle's position and velocity with the new limits."""
        d = self.navigator.change_speed(speed_type, speed_m_s)
        v = self._vehicle_or(vehicle)
        if d.accepted and v is not None and self.navigator.active(self.trajectory):
            leg = self.navigator.replan(now_s, v)
            if leg is not None:
                self.trajectory = leg
        return d

    def _update_auto(self, now_s: float, v: VehicleState) -> None:
        """One control step of RTL and of a go-to (HOLD)."""
        nav = self.navigator
        if nav.active(self.trajectory):
            leg = nav.advance(now_s, v)
            if leg is not None:
                self.trajectory = leg
            elif nav.finished and self.state is FlightState.RTL:
                self.trajectory = self._land_path(now_s, v, self._rtl_dest_ned_m[:2])
                self._still_since_s = None
                self._event(Level.INFO, "return to launch: landing")
        elif self.state is FlightState.RTL:
            self._check_landed(now_s, v)

    @property
    def rtl_landing(self) -> bool:
        """RTL's last phase: the landing path (not a leg)."""
        return self.state is FlightState.RTL and not self.navigator.active(self.trajectory)

    def _auto_landed_state(self) -> LandedState:
        """The landed state in the states that are not simply in the air (RTL's and a mission's
        landing, a mission's climb from the ground)."""
        if self.rtl_landing or self.mission_landing:
            return LandedState.LANDING
        return LandedState.TAKEOFF if self.mission_climbing else LandedState.IN_AIR
