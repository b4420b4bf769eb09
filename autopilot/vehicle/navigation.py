"""The navigator: plans of straight legs the commander flies by itself (return to launch, go to
a point), their speed limits and the speed a ground station sets (DO_CHANGE_SPEED). Pure: every
call takes the autopilot's clock ``now_s`` and the vehicle's state.

A plan is a list of waypoints flown one leg at a time (:func:`autopilot.vehicle.legs.straight_leg`):
the first leg starts where the vehicle is, each later one where the previous one ended (so the
reference stays continuous). A leg is done when its time is over and the vehicle is within
NAV_ACC_RAD of its end, or :data:`LEG_GRACE_S` after its time in any case (a law that lags, or a
wind it cannot beat, must not stop the plan). After the last leg the trajectory holds its end;
what follows (landing, for RTL) is the commander's.

Return to launch (PX4's RTL, the parameters keep PX4's names): climb straight up to
RTL_RETURN_ALT above home (a vehicle already higher keeps its altitude), fly home horizontally,
descend to RTL_DESCEND_ALT above home (a vehicle already lower stays there), then land. Close to
home (within NAV_ACC_RAD horizontally) it skips the climb and the return.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from autopilot.vehicle.decisions import ACCEPTED, Decision, Outcome
from autopilot.vehicle.legs import LegLimits, straight_leg
from sitl_common.params import ParamSpec, read_param
from sitl_common.rotation import yaw_of

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("MPC_XY_CRUISE", 5.0, 0.5, 20.0, "m/s", "Horizontal speed of RTL, go-to and mission legs (default)."),
    ParamSpec(
        "MPC_XY_VEL_MAX",
        12.0,
        0.5,
        20.0,
        "m/s",
        "Largest horizontal speed a ground station may ask for (DO_CHANGE_SPEED, DO_REPOSITION).",
    ),
    ParamSpec("MPC_Z_V_AUTO_UP", 3.0, 0.2, 8.0, "m/s", "Climb speed of RTL, go-to and mission legs."),
    ParamSpec("MPC_Z_V_AUTO_DN", 1.5, 0.2, 4.0, "m/s", "Descent speed of RTL, go-to and mission legs."),
    ParamSpec("MPC_ACC_HOR", 3.0, 0.5, 15.0, "m/s^2", "Horizontal acceleration of the legs."),
    ParamSpec("MPC_ACC_UP_MAX", 4.0, 0.5, 15.0, "m/s^2", "Upward acceleration of the legs."),
    ParamSpec("MPC_ACC_DOWN_MAX", 3.0, 0.5, 15.0, "m/s^2", "Downward acceleration of the legs."),
    ParamSpec(
        "RTL_RETURN_ALT",
        10.0,
        0.5,
        150.0,
        "m",
        "RTL: climb to this altitude above home before flying home (a vehicle already higher keeps its altitude).",
    ),
    ParamSpec(
        "RTL_DESCEND_ALT",
        3.0,
        0.5,
        100.0,
        "m",
        "RTL: above home, descend at MPC_Z_V_AUTO_DN to this altitude, then land at NAV_LAND_SPEED.",
    ),
)
_SPECS = {s.name: s for s in PARAMS}

LEG_GRACE_S = 5.0  # after a leg's time, the next leg starts even if NAV_ACC_RAD was not reached
# DO_CHANGE_SPEED speed types (MAV_CMD_DO_CHANGE_SPEED param1): air and ground speed are the
# same here (the wind is the simulator's secret), both horizontal
SPEED_AIR, SPEED_GROUND, SPEED_CLIMB, SPEED_DESCENT = 0, 1, 2, 3
_SPEED_KIND = {SPEED_AIR: "h", SPEED_GROUND: "h", SPEED_CLIMB: "up", SPEED_DESCENT: "down"}


@dataclass(frozen=True)
class Waypoint:
    """A leg's end [m, NED] and the yaw there [rad] (None: keep the yaw the leg starts with)."""

    position_ned_m: np.ndarray
    yaw_rad: float | None = None


class Navigator:
    """See the module docstring. ``params`` is read at each call, so changes apply at once;
    ``acceptance``: the spec of the acceptance radius (NAV_ACC_RAD, the commander's)."""

    def __init__(self, params: Mapping[str, float], acceptance: ParamSpec):
        self.params = params
        self._acceptance = acceptance
        self.speed_set: dict[str, float] = {}  # DO_CHANGE_SPEED: 'h' / 'up' / 'down' -> m/s
        self.plan: list[Waypoint] = []
        self.index = 0  # the waypoint the current leg flies to
        self.leg: Trajectory | None = None
        self.plan_speed_h: float | None = None  # this plan's own horizontal speed (DO_REPOSITION param1)
        self.kind = ""  # what the plan is for: 'rtl', 'reposition'

    def _p(self, name: str) -> float:
        return float(read_param(_SPECS[name], self.params))

    @property
    def acceptance_m(self) -> float:
        """NAV_ACC_RAD [m]."""
        return float(read_param(self._acceptance, self.params))

    # ------------------------------------------------------------------ speeds
    def limits(self) -> LegLimits:
        """The legs' limits now: the parameters, the DO_CHANGE_SPEED values, the plan's own speed."""
        h = self.plan_speed_h or self.speed_set.get("h") or self._p("MPC_XY_CRUISE")
        return LegLimits(
            min(h, self._p("MPC_XY_VEL_MAX")),
            self.speed_set.get("up") or self._p("MPC_Z_V_AUTO_UP"),
            self.speed_set.get("down") or self._p("MPC_Z_V_AUTO_DN"),
            self._p("MPC_ACC_HOR"),
            self._p("MPC_ACC_UP_MAX"),
            self._p("MPC_ACC_DOWN_MAX"),
        )

    def speed_problem(self, speed_m_s: float | None) -> str | None:
        """Why a horizontal speed [m/s] from a ground station is refused, or None (None, -1, 0:
        the default)."""
        if speed_m_s is None or speed_m_s == -1.0 or speed_m_s == 0.0:
            return None
        vmax = self._p("MPC_XY_VEL_MAX")
        if not (0.0 < speed_m_s <= vmax):
            return f"speed {speed_m_s:g} m/s not in (0, {vmax:g}] (MPC_XY_VEL_MAX; -1 = default)"
        return None

    def change_speed_problem(self, speed_type: float | None, speed_m_s: float | None) -> str | None:
        """Why a DO_CHANGE_SPEED (command or mission item, checked at upload) is refused, or None."""
        st = SPEED_GROUND if speed_type is None else speed_type
        if st not in _SPEED_KIND:
            return f"speed type {st:g} not 0-3 (air, ground, climb, descent)"
        if speed_m_s is None:
            return "param2 (speed) missing"
        if speed_m_s == -1.0 or speed_m_s == 0.0:
            return None
        kind = _SPEED_KIND[int(st)]
        if kind == "h":
            return self.speed_problem(speed_m_s)
        spec = _SPECS["MPC_Z_V_AUTO_UP" if kind == "up" else "MPC_Z_V_AUTO_DN"]
        if not (spec.min <= speed_m_s <= spec.max):
            return (
                f"{'climb' if kind == 'up' else 'descent'} speed {speed_m_s:g} m/s not in [{spec.min:g}, {spec.max:g}]"
            )
        return None

    def change_speed(self, speed_type: float | None, speed_m_s: float | None) -> Decision:
        """MAV_CMD_DO_CHANGE_SPEED: ``speed_type`` (0/1 horizontal, 2 climb, 3 descent; None =
        horizontal), ``speed_m_s`` (-1 or 0: back to the parameter). The caller rebuilds the
        current leg (:meth:`replan`)."""
        problem = self.change_speed_problem(speed_type, speed_m_s)
        if problem is not None or speed_m_s is None:  # a missing speed is a problem
            return Decision(Outcome.DENIED, f"change speed denied: {problem}")
        kind = _SPEED_KIND[int(SPEED_GROUND if speed_type is None else speed_type)]
        if speed_m_s == -1.0 or speed_m_s == 0.0:
            self.speed_set.pop(kind, None)
            if kind == "h":
                self.plan_speed_h = None
            return ACCEPTED
        if kind == "h":
            self.plan_speed_h = None  # the newest word counts
        self.speed_set[kind] = float(speed_m_s)
        return ACCEPTED

    # ------------------------------------------------------------------ plans
    def active(self, trajectory: Trajectory | None) -> bool:
        """The commander flies a leg of the current plan (and not something it chose since)."""
        return trajectory is not None and trajectory is self.leg

    @property
    def finished(self) -> bool:
        return self.index >= len(self.plan)

    def _start(self, kind: str, plan: list[Waypoint], now_s: float, v: VehicleState, speed_h=None) -> Trajectory:
        self.kind = kind
        self.plan = plan
        self.index = 0
        self.plan_speed_h = speed_h
        self.leg = None
        return self._leg_from(now_s, v.position_ned_m, v.velocity_ned_m_s, yaw_of(v.q_wxyz))

    def _leg_from(self, now_s: float, p0, v0, yaw0: float) -> Trajectory:
        wp = self.plan[self.index]
        self.leg = straight_leg(p0, wp.position_ned_m, self.limits(), now_s, yaw0, wp.yaw_rad, v0)
        return self.leg

    def rtl(self, now_s: float, v: VehicleState, home_ned_m) -> Trajectory:
        """Start a return to ``home_ned_m`` (module docstring); the first leg."""
        p = np.array(v.position_ned_m, dtype=float)
        home = np.asarray(home_ned_m, dtype=float)
        z_return = min(p[2], home[2] - self._p("RTL_RETURN_ALT"))
        z_descend = max(z_return, home[2] - self._p("RTL_DESCEND_ALT"))
        plan = []
        if math.hypot(*(p[:2] - home[:2])) > self.acceptance_m:
            plan += [Waypoint(np.array([p[0], p[1], z_return])), Waypoint(np.array([home[0], home[1], z_return]))]
        else:
            z_descend = max(p[2], z_descend)
        plan.append(Waypoint(np.array([home[0], home[1], z_descend])))
        return self._start("rtl", plan, now_s, v)

    def reposition(
        self, now_s: float, v: VehicleState, target_ned_m, speed_m_s: float | None, yaw_rad: float | None
    ) -> Trajectory:
        """Start a straight flight to ``target_ned_m`` at ``speed_m_s`` horizontally (None, -1,
        0: the cruise speed; the caller checked :meth:`speed_problem`), turning to ``yaw_rad``
        (None: keep); the leg (it holds its end)."""
        speed = None if speed_m_s is None or speed_m_s <= 0.0 else float(speed_m_s)
        return self._start("reposition", [Waypoint(np.asarray(target_ned_m, dtype=float), yaw_rad)], now_s, v, speed)

    def replan(self, now_s: float, v: VehicleState) -> Trajectory | None:
        """The current leg again from where the vehicle is, with the limits of now (after a speed
        change); None when the plan is finished."""
        if self.finished:
            return None
        return self._leg_from(now_s, v.position_ned_m, v.velocity_ned_m_s, yaw_of(v.q_wxyz))

    def advance(self, now_s: float, v: VehicleState) -> Trajectory | None:
        """One control step of the plan: the next leg when the current one is done (module
        docstring), else None. :attr:`finished` turns True when the last leg is done."""
        if self.finished or self.leg is None:
            return None
        end = self.leg.t_end_s
        if now_s < end:
            return None
        wp = self.plan[self.index]
        near = float(np.linalg.norm(v.position_ned_m - wp.position_ned_m)) < self.acceptance_m
        if not (near or now_s > end + LEG_GRACE_S):
            return None
        self.index += 1
        if self.finished:
            return None
        last = self.leg.sample(end)
        return self._leg_from(now_s, last.position_ned_m, np.zeros(3), last.yaw_rad)
