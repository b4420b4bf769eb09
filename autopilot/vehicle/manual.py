"""Position mode (PX4's POSCTL): a ground station's sticks (MANUAL_CONTROL) as velocity
setpoints; released sticks hold position. Pure: the wall clock (stick freshness) and the
autopilot's clock are arguments. A mixin of :class:`autopilot.vehicle.commander.Commander`.

Sticks, as MANUAL_CONTROL scales them: x forward, y right, r yaw right in [-1000, 1000]; z
thrust in [0, 1000], 500 = hold altitude. Forward and right are the vehicle's heading's. A
stick within MAN_DEADZONE of centre is centred. Full deflection asks for MPC_VEL_MANUAL
horizontally, MPC_Z_VEL_MAX_UP up, MPC_Z_VEL_MAX_DN down, MPC_MAN_Y_MAX yaw rate. Input older
than :data:`STALE_S` of wall time counts as centred sticks (a lost joystick brakes and holds).
An axis at INT16_MAX is "not used" (MAVLink) and counts as centred; any other value outside its
range makes the whole message ignored, counted by reason (:attr:`StickInput.rejected`).

The setpoint: a velocity that moves toward the stick's at MPC_ACC_HOR horizontally and
MPC_ACC_UP_MAX vertically (a step of the stick is not a step of the reference), and a position
integrated from it, never below home (when home is on the ground). The controller follows a
short straight trajectory from that position along that velocity (both kinds of law can track
it: the paper's law by its nearest point, Lee and PID by time); centred sticks end in a hold
where the setpoint stopped.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from autopilot.vehicle import navigation
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, Level, Outcome
from sitl_common.params import ParamSpec, read_param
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

STALE_S = 0.5  # wall time after which the last stick input counts as centred
HORIZON_S = 1.0  # the length in time of the straight trajectory the controller follows
AXIS_UNUSED = 32767  # INT16_MAX: MAVLink's "this axis is not used"


class StickInput:
    """The latest valid sticks, normalised: (forward, right, up, yaw) in [-1, 1], and the wall
    time they came; rejected messages counted by reason."""

    def __init__(self):
        self.sticks = (0.0, 0.0, 0.0, 0.0)
        self.wall_s = -math.inf
        self.rejected: dict[str, int] = {}
        self.accepted = 0

    def submit(self, x: int, y: int, z: int, r: int, wall_s: float) -> str | None:
        """One MANUAL_CONTROL's axes; None, or the reason it was ignored."""
        axes = []
        for name, value, lo in (("x", x, -1000), ("y", y, -1000), ("z", z, 0), ("r", r, -1000)):
            if value == AXIS_UNUSED:
                axes.append(None)
                continue
            if not (isinstance(value, int) and lo <= value <= 1000):
                reason = f"MANUAL_CONTROL ignored: {name}={value} not in [{lo}, 1000]"
                key = f"{name} out of range"
                self.rejected[key] = self.rejected.get(key, 0) + 1
                return reason
            axes.append(value)
        fx, fy, fz, fr = axes
        self.sticks = (
            0.0 if fx is None else fx / 1000.0,
            0.0 if fy is None else fy / 1000.0,
            0.0 if fz is None else (fz - 500) / 500.0,
            0.0 if fr is None else fr / 1000.0,
        )
        self.wall_s = float(wall_s)
        self.accepted += 1
        return None

    def now(self, wall_s: float, deadzone: float) -> tuple[float, float, float, float]:
        """The sticks at ``wall_s``: centred when stale, each within ``deadzone`` centred (the
        rest rescaled so that full deflection stays full)."""
        if wall_s - self.wall_s > STALE_S:
            return (0.0, 0.0, 0.0, 0.0)
        out = []
        for s in self.sticks:
            a = abs(s)
            out.append(0.0 if a <= deadzone else math.copysign((a - deadzone) / (1.0 - deadzone), s))
        return tuple(out)


def _toward(v: np.ndarray, target: np.ndarray, max_step: float) -> np.ndarray:
    d = target - v
    n = float(np.linalg.norm(d))
    return target.copy() if n <= max_step else v + d * (max_step / n)


class ManualMode:
    """Position mode of the commander (module docstring)."""

    def _pm(self, name: str) -> float:
        return float(read_param(_SPECS[name], self.params))

    def on_manual_control(self, x: int, y: int, z: int, r: int, wall_s: float) -> Decision:
        """One MANUAL_CONTROL from a ground station (any mode: it is used in Position mode)."""
        reason = self.sticks.submit(x, y, z, r, wall_s)
        return ACCEPTED if reason is None else Decision(Outcome.DENIED, reason)

    def position_mode(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        if self.state is FlightState.POSCTL:
            return ACCEPTED
        if not self.flying:
            return Decision(Outcome.DENIED, "position mode denied: only in the air, take off first")
        v = self._vehicle_or(vehicle)
        if v is None:
            return Decision(Outcome.TEMPORARILY_REJECTED, "position mode denied: no vehicle state")
        self._man_p = np.array(v.position_ned_m, dtype=float)
        self._man_v = np.zeros(3)
        self._man_yaw = yaw_of(v.q_wxyz)
        self._man_t = now_s
        self._enter(FlightState.POSCTL, now_s, Trajectory.hold(self._man_p, self._man_yaw, now_s))
        self._event(Level.INFO, "position mode")
        return ACCEPTED

    def _update_manual(self, now_s: float, wall_s: float, v: VehicleState) -> None:
        """One control step of Position mode: the sticks -> the setpoint -> the trajectory."""
        dt = min(max(now_s - self._man_t, 0.0), 0.1)  # a jump of the clock must not throw the setpoint
        self._man_t = now_s
        fwd, right, up, yaw_rate = self.sticks.now(wall_s, self._pm("MAN_DEADZONE"))
        c, s = math.cos(self._man_yaw), math.sin(self._man_yaw)
        vh = self._pm("MPC_VEL_MANUAL")
        vz = -up * (self._pm("MPC_Z_VEL_MAX_UP") if up > 0 else self._pm("MPC_Z_VEL_MAX_DN"))
        target = np.array([vh * (c * fwd - s * right), vh * (s * fwd + c * right), vz])
        vel = self._man_v
        vel[:2] = _toward(vel[:2], target[:2], self._pm("MPC_ACC_HOR") * dt)
        vel[2:] = _toward(vel[2:], target[2:], self._pm("MPC_ACC_UP_MAX") * dt)
        self._man_p = self._man_p + vel * dt
        if self._home_on_ground and self._man_p[2] > self.home_ned_m[2]:
            self._man_p[2] = self.home_ned_m[2]
            vel[2] = min(vel[2], 0.0)
        rate = yaw_rate * self._pm("MPC_MAN_Y_MAX")
        self._man_yaw = math.remainder(self._man_yaw + rate * dt, 2.0 * math.pi)
        moving = bool(np.any(vel != 0.0)) or rate != 0.0
        if not moving:
            if self.trajectory is None or len(self.trajectory) != 1:
                self.trajectory = Trajectory.hold(self._man_p, self._man_yaw, now_s)
            return
        h = HORIZON_S
        self.trajectory = Trajectory.from_arrays(
            [now_s, now_s + h],
            [self._man_p, self._man_p + vel * h],
            [vel, vel],
            np.zeros((2, 3)),
            None,
            [self._man_yaw, self._man_yaw + rate * h],
        )
