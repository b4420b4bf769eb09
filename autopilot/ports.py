"""The ports the MAVLink services talk to: what they may ask of the autopilot, as
:class:`typing.Protocol` classes. :class:`autopilot.core.Autopilot` implements every one (thin
delegations to its commander, on its own clock ``now_s`` and latest state); a test may hand a
service anything that has the few members its port names.

The services never reach into the commander: a command goes in through :class:`CommandPort`
(the autopilot supplies its time and vehicle state), the telemetry comes out through
:class:`TelemetryPort` (a :class:`VehicleReport` taken once per telemetry send), the mission
protocol stores through :class:`MissionPort`, the parameter protocol through
:class:`ParameterPort`. Units and frames as in the names (SI, NED).

Layer: core (below the MAVLink side, above the vehicle logic whose words it uses).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ActuatorCommand, VehicleState
from autopilot.vehicle.attitude_offboard import AttitudeFields
from autopilot.vehicle.decisions import Decision, FlightState, Health, LandedState, Level, Mode
from autopilot.vehicle.failsafes import BatteryReport
from autopilot.vehicle.offboard import Setpoint
from sitl_common.params import ParamStore

Sender = tuple[int, int]  # (MAVLink system id, component id) of a client


@dataclass(frozen=True)
class VehicleReport:
    """What the telemetry says about the vehicle, taken at once (:meth:`TelemetryPort.report`).

    Attributes:
        state: the state flown on (the estimate with EST_TYPE 1), None before the first.
        command: the last actuator command while flying, else None.
        trajectory: the path being flown, or None.
        home_ned_m: home [m, NED], shape (3,).
        armed, flight_state, offboard_shown (OFFBOARD shown as the mode), landed_state, health.
        sensors_ok: the simulator link is up and its state good (SYS_STATUS health).
        max_speed_rad_s: the rotors' top speed [rad/s] (ACTUATOR_OUTPUT_STATUS scaling).
        battery: the latest battery report while fresh, else None; battery_level: the battery
            failsafe's level (0 ok .. 3 emergency).
        estimator: the estimator's status with EST_TYPE 1, else None.
        orbit: the orbit being flown (``autopilot.vehicle.orbit.OrbitSpec``), else None.
        fence: (a geofence is set, it is breached now).
    """

    state: VehicleState | None
    command: ActuatorCommand | None
    trajectory: Trajectory | None
    home_ned_m: np.ndarray
    armed: bool
    flight_state: FlightState
    offboard_shown: bool
    landed_state: LandedState
    health: Health
    sensors_ok: bool
    max_speed_rad_s: float
    battery: BatteryReport | None
    battery_level: int
    estimator: Any
    orbit: Any
    fence: tuple[bool, bool] | None


class ClockPort(Protocol):
    """The autopilot's clock: simulated time in lockstep."""

    @property
    def now_s(self) -> float: ...

    @property
    def period_s(self) -> float:
        """The control period [s]."""
        ...


class ParameterPort(Protocol):
    """The parameters (PARAM_* protocol, MAV_CMD_PREFLIGHT_STORAGE, the failure relay's switch)."""

    @property
    def params(self) -> ParamStore: ...

    def set_param(self, name: str, value: float) -> str | None:
        """Validate, store and apply one parameter; None, or the reason it was rejected."""
        ...

    def storage(self, op: int) -> Decision:
        """MAV_CMD_PREFLIGHT_STORAGE param1: 0 reload, 1 save, 2 defaults."""
        ...


class CommandPort(ClockPort, Protocol):
    """What a ground station may ask the vehicle to do; each answers a :class:`Decision`.
    ``wall_s``: the wall clock [s] (link freshness); ``sender``: who asked (None: the vehicle)."""

    @property
    def state(self) -> VehicleState | None:
        """The state flown on (the body and offset frames of a setpoint are read against it)."""
        ...

    def arm(self, wall_s: float, force: bool = False, sender: Sender | None = None) -> Decision: ...

    def disarm(self, force: bool = False) -> Decision: ...

    def takeoff(self, altitude_m: float | None = None) -> Decision:
        """``altitude_m`` above home [m]; None: MIS_TAKEOFF_ALT."""
        ...

    def land(self) -> Decision: ...

    def set_mode(self, wall_s: float, mode: Mode, sender: Sender | None = None) -> Decision: ...

    def rtl(self) -> Decision: ...

    def reposition(self, target_ned_m: Sequence[float], speed_m_s: float | None, yaw_rad: float | None) -> Decision:
        """Go to ``target_ned_m`` [m, NED; NaN keeps the vehicle's component], then Hold."""
        ...

    def orbit(
        self,
        centre_ned_m: Sequence[float],
        radius_m: float | None,
        speed_m_s: float | None,
        yaw_behaviour: float | None,
    ) -> Decision: ...

    def change_speed(self, speed_type: float | None, speed_m_s: float | None) -> Decision: ...

    def on_setpoint(self, setpoint: Setpoint, wall_s: float, sender: Sender | None = None) -> Decision:
        """One decoded offboard setpoint (LOCAL NED; :mod:`autopilot.mavlink.position_target`)."""
        ...

    def on_attitude_target(self, fields: AttitudeFields, wall_s: float) -> Decision: ...

    def on_manual_control(self, x: int, y: int, z: int, r: int, wall_s: float) -> Decision: ...

    def on_peer_heartbeat(self, sender: Sender, wall_s: float) -> None:
        """Any client's HEARTBEAT (an open upload's uploader is alive)."""
        ...

    def on_gcs_heartbeat(self, wall_s: float) -> None:
        """A ground station's HEARTBEAT (the GCS-loss failsafe)."""
        ...


class MissionPort(ClockPort, Protocol):
    """The mission, fence and rally store (MAVLink's mission protocol) and the mission progress."""

    @property
    def home_ned_m(self) -> np.ndarray:
        """Home [m, NED], shape (3,): the reference of relative altitudes."""
        ...

    @property
    def mission_current(self) -> int: ...

    @property
    def mission_size(self) -> int: ...

    def set_mission(self, items: list) -> Decision: ...

    def set_fence(self, items: list) -> Decision: ...

    def set_rally(self, points_ned_m: list) -> Decision: ...

    def clear_mission(self) -> Decision: ...

    def start_mission(self) -> Decision: ...

    def set_mission_current(self, seq: int) -> Decision: ...

    def pop_mission_events(self) -> list[tuple[str, int]]:
        """('reached' | 'current', item) since the last call."""
        ...


class TelemetryPort(ClockPort, Protocol):
    """What the node reports (HEARTBEAT, streams, STATUSTEXT of the vehicle's events)."""

    @property
    def stats(self) -> dict[str, int]: ...

    @property
    def estimating(self) -> bool:
        """EST_TYPE 1: the vehicle flies on its estimate (the simulator's truth is for the log)."""
        ...

    @property
    def armed(self) -> bool: ...

    @property
    def flight_state(self) -> FlightState: ...

    @property
    def offboard_shown(self) -> bool: ...

    @property
    def health(self) -> Health: ...

    @property
    def mode_version(self) -> int:
        """Changes with every visible change of armed / mode / state (a HEARTBEAT is due)."""
        ...

    def pop_events(self) -> list[tuple[Level, str]]:
        """The vehicle's texts since the last call."""
        ...

    def report(self) -> VehicleReport: ...

    def on_battery(self, report: BatteryReport, wall_s: float) -> None:
        """The simulator's battery report."""
        ...


class AutopilotPort(ParameterPort, CommandPort, MissionPort, TelemetryPort, Protocol):
    """Every port at once: what the node is given (:class:`autopilot.mavlink.node.AutopilotNode`)."""
