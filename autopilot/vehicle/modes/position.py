"""Position mode (PX4's POSCTL): a ground station's sticks (:class:`autopilot.vehicle.manual.StickInput`)
as velocity setpoints; released sticks hold position. Pure: the wall clock (stick freshness) and
the autopilot's clock come in the context.

Forward and right are the vehicle's heading's. Full deflection asks for MPC_VEL_MANUAL
horizontally, MPC_Z_VEL_MAX_UP up, MPC_Z_VEL_MAX_DN down, MPC_MAN_Y_MAX yaw rate. The setpoint: a
velocity that moves toward the stick's at MPC_ACC_HOR horizontally and MPC_ACC_UP_MAX vertically
(a step of the stick is not a step of the reference), and a position integrated from it, never
below home (when home is on the ground). The controller follows a short straight trajectory from
that position along that velocity (both kinds of law can track it: the paper's law by its nearest
point, Lee and PID by time); centred sticks end in a hold where the setpoint stopped.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.vehicle import navigation
from autopilot.vehicle.decisions import Decision, FlightState, Level, Outcome
from autopilot.vehicle.manual import StickInput
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch
from sitl_common.params import ParamSpec
from sitl_common.rotation import yaw_of

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("MPC_VEL_MANUAL", 5.0, 0.5, 20.0, "m/s", "Position mode: horizontal speed at full stick."),
    ParamSpec("MPC_Z_VEL_MAX_UP", 3.0, 0.2, 8.0, "m/s", "Position mode: climb speed at full stick."),
    ParamSpec("MPC_Z_VEL_MAX_DN", 1.5, 0.2, 4.0, "m/s", "Position mode: descent speed at full stick."),
    ParamSpec(
        "MPC_MAN_Y_MAX", 2.0, 0.1, 6.0, "rad/s", "Position mode: yaw rate at full stick (rad/s, where PX4 says deg/s)."
    ),
    ParamSpec("MAN_DEADZONE", 0.1, 0.0, 0.5, "", "Position mode: a stick within this fraction of centre is centred."),
)
_SPECS = {s.name: s for s in PARAMS + navigation.PARAMS}  # the accelerations are the legs'

HORIZON_S = 1.0  # the length in time of the straight trajectory the controller follows


def _toward(v: np.ndarray, target: np.ndarray, max_step: float) -> np.ndarray:
    d = target - v
    n = float(np.linalg.norm(d))
    return target.copy() if n <= max_step else v + d * (max_step / n)


class PositionMode(FlightMode):
    """State POSCTL over ``sticks`` (module docstring)."""

    name = "position"
    state = FlightState.POSCTL
    PARAMS = PARAMS
    word = "position mode"

    def refusal(self, state: FlightState) -> Decision | None:
        if state in (FlightState.DISARMED, FlightState.ARMED):
            return Decision(Outcome.DENIED, "position mode denied: only in the air, take off first")
        return None

    def __init__(self, sticks: StickInput) -> None:
        super().__init__()
        self.sticks = sticks
        self.p_ned_m = np.zeros(3)  # the setpoint's position [m, NED]
        self.v_ned_m_s = np.zeros(3)  # its velocity [m/s, NED]
        self.yaw_rad = 0.0
        self._t_s = 0.0  # the last step's time [s]

    def activate(self, ctx: ModeContext) -> Switch | None:
        super().activate(ctx)
        v = ctx.vehicle
        self.p_ned_m = np.array(v.position_ned_m, dtype=float)
        self.v_ned_m_s = np.zeros(3)
        self.yaw_rad = yaw_of(v.q_wxyz)
        self._t_s = ctx.t_s
        self.trajectory = Trajectory.hold(self.p_ned_m, self.yaw_rad, ctx.t_s)
        ctx.emit(Level.INFO, "position mode")
        return None

    def update(self, ctx: ModeContext) -> Switch | None:
        """One control step: the sticks -> the setpoint -> the trajectory."""
        p = lambda name: ctx.param(_SPECS[name])  # noqa: E731
        now_s = ctx.t_s
        dt = min(max(now_s - self._t_s, 0.0), 0.1)  # a jump of the clock must not throw the setpoint
        self._t_s = now_s
        fwd, right, up, yaw_rate = self.sticks.now(ctx.wall_s, p("MAN_DEADZONE"))
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        vh = p("MPC_VEL_MANUAL")
        vz = -up * (p("MPC_Z_VEL_MAX_UP") if up > 0 else p("MPC_Z_VEL_MAX_DN"))
        target = np.array([vh * (c * fwd - s * right), vh * (s * fwd + c * right), vz])
        vel = self.v_ned_m_s
        vel[:2] = _toward(vel[:2], target[:2], p("MPC_ACC_HOR") * dt)
        vel[2:] = _toward(vel[2:], target[2:], p("MPC_ACC_UP_MAX") * dt)
        self.p_ned_m = self.p_ned_m + vel * dt
        if ctx.home_on_ground and self.p_ned_m[2] > ctx.home_ned_m[2]:
            self.p_ned_m[2] = ctx.home_ned_m[2]
            vel[2] = min(vel[2], 0.0)
        rate = yaw_rate * p("MPC_MAN_Y_MAX")
        self.yaw_rad = math.remainder(self.yaw_rad + rate * dt, 2.0 * math.pi)
        moving = bool(np.any(vel != 0.0)) or rate != 0.0
        if not moving:
            if self.trajectory is None or len(self.trajectory) != 1:
                self.trajectory = Trajectory.hold(self.p_ned_m, self.yaw_rad, now_s)
            return None
        h = HORIZON_S
        self.trajectory = Trajectory.from_arrays(
            [now_s, now_s + h],
            [self.p_ned_m, self.p_ned_m + vel * h],
            [vel, vel],
            np.zeros((2, 3)),
            None,
            [self.yaw_rad, self.yaw_rad + rate * h],
        )
        return None
