"""The commander: the vehicle's state machine, command decisions and failsafes. Pure: no
sockets, no clocks; every call takes the autopilot's clock ``now_s`` (simulated time in lockstep)
and, for link timeouts, a wall clock ``wall_s``.

States (:class:`FlightState`) and the PX4 mode each one reports (custom_mode = main << 16 |
sub << 24, see :func:`px4_custom_mode`):

=========  =====================  =================================================
state      mode reported          what the flight stack follows
=========  =====================  =================================================
DISARMED   AUTO.LOITER (Hold), or nothing: motors off
           OFFBOARD when selected
ARMED      AUTO.LOITER            nothing: armed on the ground, motors idle
TAKEOFF    AUTO.TAKEOFF           a climb at NAV_TKO_SPEED to MIS_TAKEOFF_ALT (or param7)
HOLD       AUTO.LOITER            a hold at the position where HOLD began
OFFBOARD   OFFBOARD               the live setpoint path or the upload (autopilot.offboard)
LAND       AUTO.LAND              a descent at NAV_LAND_SPEED to 1 m below home
=========  =====================  =================================================

Transitions: arm (DISARMED -> ARMED, or -> OFFBOARD when OFFBOARD was selected, or -> HOLD at the
current position when armed in the air); takeoff (ARMED -> TAKEOFF -> HOLD at the target);
set mode Hold / OFFBOARD / Land / Takeoff; land (-> LAND -> DISARMED when landed); disarm (only on
the ground, unless forced). Automatic: ARMED for COM_DISARM_PRFLT without takeoff -> DISARMED;
landed = in LAND, still (|v| < LANDED_SPEED) for COM_DISARM_LAND while the descent reference is
below the vehicle (the ground holds it) -> DISARMED.

In the air (land detector): moving faster than IN_AIR_ARM_SPEED_M_S, or airborne by the IMU.
The IMU's specific force (HIL_SENSOR xacc/yacc/zacc, :meth:`Commander.on_imu`) reads ~1 g
upward on a vehicle resting on the ground (the ground's reaction) and ~0 in free fall: below
AIRBORNE_SPECIFIC_FORCE_G the vehicle is not supported, i.e. airborne, even at v = 0 (a scenario
that starts in the air, paused). Armed airborne -> HOLD here ('airborne: holding'); ARMED on
idle and airborne for AIRBORNE_CONFIRM_S -> the same. Without IMU data only the speed counts.

Failsafes: offboard live stream silent for COM_OF_LOSS_T (wall) -> COM_OBL_ACT (hold/land); an
upload that ends -> HOLD at its end; GCS heartbeats silent for COM_DL_LOSS_T (wall) while in
OFFBOARD -> COM_DLL_ACT (none/hold/land), only once a GCS heartbeat has been seen; simulator
link lost -> system status CRITICAL (the loop detects it with COM_SIM_LOSS_T and calls
:meth:`Commander.set_sim_link`).

Every decision is a :class:`Decision` (MAV_RESULT value + reason); every event worth a STATUSTEXT
is queued in :attr:`Commander.events` as (severity, text). :attr:`Commander.version` increases at
every change a HEARTBEAT shows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum, IntEnum

import numpy as np

from autopilot.offboard import OffboardInput, SetpointError, SetpointFields, yaw_of
from autopilot.params import ParamSpec, read_param
from autopilot.trajectory import Trajectory
from autopilot.types import VehicleState

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "COM_OF_LOSS_T",
        1.0,
        0.1,
        60.0,
        "s",
        "Offboard: live setpoint stream silent this long (wall clock) triggers COM_OBL_ACT.",
    ),
    ParamSpec(
        "COM_OBL_ACT",
        1,
        1,
        2,
        "",
        "Offboard stream loss action: 1 = hold, 2 = land.",
        type="int",
        values={1: "hold", 2: "land"},
    ),
    ParamSpec(
        "COM_OF_UPL_H",
        300.0,
        0.0,
        3600.0,
        "s",
        "Offboard: setpoints stamped at least 1 ms and at most this far in the future are "
        "uploaded trajectory samples; 0 = every setpoint is live.",
    ),
    ParamSpec(
        "COM_DL_LOSS_T",
        5.0,
        1.0,
        300.0,
        "s",
        "GCS heartbeats silent this long (wall clock) while in offboard triggers COM_DLL_ACT.",
    ),
    ParamSpec(
        "COM_DLL_ACT",
        1,
        0,
        2,
        "",
        "GCS link loss action in offboard: 0 = none, 1 = hold, 2 = land.",
        type="int",
        values={0: "none", 1: "hold", 2: "land"},
    ),
    ParamSpec(
        "COM_SIM_LOSS_T",
        0.5,
        0.05,
        10.0,
        "s",
        "No HIL_SENSOR for this long (wall clock): simulator link lost, system status CRITICAL.",
    ),
    ParamSpec(
        "COM_DISARM_PRFLT", 10.0, 0.0, 300.0, "s", "Armed on the ground without takeoff this long: disarm; 0 = never."
    ),
    ParamSpec(
        "COM_DISARM_LAND", 1.0, 0.1, 20.0, "s", "Landing: still on the ground this long counts as landed, then disarm."
    ),
    ParamSpec(
        "MIS_TAKEOFF_ALT",
        2.5,
        0.5,
        100.0,
        "m",
        "Takeoff altitude above home when NAV_TAKEOFF gives none (PX4's name, used by MAVSDK).",
    ),
    ParamSpec("NAV_TKO_SPEED", 1.5, 0.2, 5.0, "m/s", "Climb speed of the takeoff path."),
    ParamSpec("NAV_LAND_SPEED", 0.7, 0.1, 3.0, "m/s", "Descent speed of the landing path."),
    ParamSpec(
        "NAV_ACC_RAD", 0.3, 0.05, 5.0, "m", "Takeoff: altitude within this of the target ends the takeoff (then hold)."
    ),
)
_SPECS = {s.name: s for s in PARAMS}

FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 that forces arming/disarming
MAX_TAKEOFF_REL_M = 100.0
LANDED_SPEED_M_S = 0.25
BLOCKED_M = 0.3  # the landing reference this far below the vehicle: the ground holds it
IN_AIR_ARM_SPEED_M_S = 0.5  # armed while moving faster: treated as in the air
STANDARD_G_M_S2 = 9.80665
AIRBORNE_SPECIFIC_FORCE_G = 0.3  # |specific force| below this [g]: nothing holds the vehicle up
AIRBORNE_CONFIRM_S = 0.02  # ARMED on idle: airborne this long (autopilot time) before holding
TAKEOFF_GRACE_S = 5.0  # after the climb's end, hold even if NAV_ACC_RAD was not reached
LAND_BELOW_HOME_M = 1.0
LAND_FROM_AIR_M = 100.0  # descent depth when home was set in the air (ground unknown)
_PATH_DT_S = 0.05


class Result(IntEnum):
    """MAV_RESULT values."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class Severity(IntEnum):
    """MAV_SEVERITY values."""

    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6


class LandedState(IntEnum):
    """MAV_LANDED_STATE values."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class SystemStatus(IntEnum):
    """MAV_STATE values."""

    STANDBY = 3
    ACTIVE = 4
    CRITICAL = 5


class FlightState(str, Enum):
    DISARMED = "disarmed"
    ARMED = "armed"
    TAKEOFF = "takeoff"
    HOLD = "hold"
    OFFBOARD = "offboard"
    LAND = "land"


# PX4 main / sub modes (px4_custom_mode.h)
PX4_MAIN_MANUAL, PX4_MAIN_ALTCTL, PX4_MAIN_POSCTL, PX4_MAIN_AUTO = 1, 2, 3, 4
PX4_MAIN_ACRO, PX4_MAIN_OFFBOARD, PX4_MAIN_STABILIZED = 5, 6, 7
PX4_SUB_AUTO_TAKEOFF, PX4_SUB_AUTO_LOITER, PX4_SUB_AUTO_RTL, PX4_SUB_AUTO_LAND = 2, 3, 5, 6

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_SAFETY_ARMED = 128


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's custom_mode: main mode in bits 16-23, sub mode in bits 24-31."""
    return (int(main) & 0xFF) << 16 | (int(sub) & 0xFF) << 24


HOLD_MODE = px4_custom_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER)  # 50593792
TAKEOFF_MODE = px4_custom_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_TAKEOFF)  # 33816576
LAND_MODE = px4_custom_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND)  # 100925440
OFFBOARD_MODE = px4_custom_mode(PX4_MAIN_OFFBOARD)  # 393216


@dataclass(frozen=True)
class Decision:
    """The answer to a command: a MAV_RESULT and, when not accepted, the reason."""

    result: Result
    reason: str = ""

    @property
    def accepted(self) -> bool:
        return self.result == Result.ACCEPTED


ACCEPTED = Decision(Result.ACCEPTED)


def ramp_path(p0, p1, speed_m_s: float, t0_s: float, yaw_rad: float) -> Trajectory:
    """Straight path p0 -> p1 [m, NED] at constant speed [m/s] from t0 [s]; at rest at the end.

    Constant speed from the first sample on, not a smooth start: the paper's reference is the
    path point nearest the vehicle (eq. 9), and a path that starts at rest where the vehicle is
    gives v_1 = 0 there, so the vehicle would never set off.
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    d_vec = p1 - p0
    d = float(np.linalg.norm(d_vec))
    if d < 1e-6:
        return Trajectory.hold(p1, yaw_rad, t0_s)
    T = d / speed_m_s
    m = max(2, int(math.ceil(T / _PATH_DT_S)) + 1)
    tau = np.linspace(0.0, T, m)
    pos = p0 + (tau / T)[:, None] * d_vec
    vel = np.repeat((d_vec * (speed_m_s / d))[None, :], m, axis=0)
    vel[-1] = 0.0
    return Trajectory.from_arrays(t0_s + tau, pos, vel, np.zeros((m, 3)), None, np.full(m, yaw_rad))


class Commander:
    """See the module docstring.

    Args:
        params: the live parameter mapping (read at each call, so changes apply at once).
        period_s: control period [s].
        home_alt_amsl_m: altitude of the local origin above mean sea level [m] (for a NAV_TAKEOFF
            param7 given as AMSL altitude, as QGroundControl does for PX4).
    """

    def __init__(self, params: Mapping[str, float], period_s: float, home_alt_amsl_m: float = 0.0):
        self.params = params
        self.period_s = float(period_s)
        self.home_alt_amsl_m = float(home_alt_amsl_m)
        self.offboard = OffboardInput()
        self.state = FlightState.DISARMED
        self.selected_offboard = False  # OFFBOARD selected while disarmed
        self.trajectory: Trajectory | None = None
        self.home_ned_m = np.zeros(3)
        self.home_set = False
        self._home_on_ground = True
        self.sim_ok = False
        self.events: list[tuple[int, str]] = []
        self.version = 0
        self._since_s = 0.0  # autopilot time the current state began
        self._still_since_s: float | None = None
        self._takeoff_target: np.ndarray | None = None
        self._gcs_seen_wall: float | None = None
        self._gcs_lost = False
        self._vehicle: VehicleState | None = None
        self._specific_force_m_s2: float | None = None  # |IMU specific force| [m/s^2], None = unknown
        self._free_fall_since_s: float | None = None

    # ------------------------------------------------------------------ helpers
    def _p(self, name: str):
        return read_param(_SPECS[name], self.params)

    def _event(self, severity: Severity, text: str) -> None:
        self.events.append((int(severity), text))

    def pop_events(self) -> list[tuple[int, str]]:
        ev, self.events = self.events, []
        return ev

    def _enter(self, state: FlightState, now_s: float, trajectory: Trajectory | None) -> None:
        self.state = state
        self.trajectory = trajectory
        self._since_s = now_s
        self._still_since_s = None
        self.version += 1

    def _vehicle_or(self, vehicle: VehicleState | None) -> VehicleState | None:
        if vehicle is not None:
            self._vehicle = vehicle
        return self._vehicle

    def _hold_here(self, now_s: float, vehicle: VehicleState | None, position=None) -> None:
        v = self._vehicle_or(vehicle)
        if position is None:
            position = v.position_ned_m if v is not None else self.home_ned_m
        yaw = yaw_of(v.q_wxyz) if v is not None else 0.0
        self._enter(FlightState.HOLD, now_s, Trajectory.hold(np.asarray(position, dtype=float), yaw, now_s))

    def on_imu(self, now_s: float, specific_force_frd_m_s2) -> None:
        """The IMU's specific force [m/s^2, FRD] (HIL_SENSOR xacc, yacc, zacc) at ``now_s``.
        A non-finite or mis-shaped reading is ignored (the last one stands)."""
        # three floats per exchange: plain arithmetic (numpy costs ~7 us here, in the lockstep hot path)
        try:
            fx, fy, fz = (float(c) for c in specific_force_frd_m_s2)
        except (TypeError, ValueError):
            return
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not math.isfinite(norm):  # NaN or inf in any component
            return
        self._specific_force_m_s2 = norm
        if self._specific_force_m_s2 < AIRBORNE_SPECIFIC_FORCE_G * STANDARD_G_M_S2:
            if self._free_fall_since_s is None:
                self._free_fall_since_s = float(now_s)
        else:
            self._free_fall_since_s = None

    @property
    def airborne(self) -> bool:
        """The latest IMU reading says nothing supports the vehicle (module docstring)."""
        return self._free_fall_since_s is not None

    @property
    def armed(self) -> bool:
        return self.state is not FlightState.DISARMED

    @property
    def flying(self) -> bool:
        return self.state in (FlightState.TAKEOFF, FlightState.HOLD, FlightState.OFFBOARD, FlightState.LAND)

    @property
    def custom_mode(self) -> int:
        s = self.state
        if s is FlightState.OFFBOARD or (s is FlightState.DISARMED and self.selected_offboard):
            return OFFBOARD_MODE
        if s is FlightState.TAKEOFF:
            return TAKEOFF_MODE
        if s is FlightState.LAND:
            return LAND_MODE
        return HOLD_MODE

    @property
    def base_mode(self) -> int:
        m = (
            MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | MAV_MODE_FLAG_AUTO_ENABLED
            | MAV_MODE_FLAG_GUIDED_ENABLED
            | MAV_MODE_FLAG_STABILIZE_ENABLED
        )
        return m | MAV_MODE_FLAG_SAFETY_ARMED if self.armed else m

    @property
    def system_status(self) -> SystemStatus:
        if not self.sim_ok:
            return SystemStatus.CRITICAL
        return SystemStatus.ACTIVE if self.armed else SystemStatus.STANDBY

    @property
    def landed_state(self) -> LandedState:
        return {
            FlightState.DISARMED: LandedState.ON_GROUND,
            FlightState.ARMED: LandedState.ON_GROUND,
            FlightState.TAKEOFF: LandedState.TAKEOFF,
            FlightState.LAND: LandedState.LANDING,
        }.get(self.state, LandedState.IN_AIR)

    def _offboard_source_ok(self, now_s: float, wall_s: float) -> bool:
        ob = self.offboard
        if ob.source == "upload":
            return ob.upload_ready(now_s)
        return ob.source == "live" and ob.stream_ok(wall_s, float(self._p("COM_OF_LOSS_T")))

    # ------------------------------------------------------------------ commands
    def arm(self, now_s: float, wall_s: float, vehicle: VehicleState | None, force: bool = False) -> Decision:
        if self.armed:
            return ACCEPTED
        v = self._vehicle_or(vehicle)
        if not force:
            if not self.sim_ok:
                return Decision(Result.TEMPORARILY_REJECTED, "arming denied: simulator link down")
            if v is None:
                return Decision(Result.TEMPORARILY_REJECTED, "arming denied: no vehicle state yet")
            if self.selected_offboard and not self._offboard_source_ok(now_s, wall_s):
                return Decision(Result.DENIED, "arming denied: OFFBOARD selected but no setpoint stream or upload")
        moving = v is not None and float(np.linalg.norm(v.velocity_ned_m_s)) > IN_AIR_ARM_SPEED_M_S
        airborne = self.airborne
        self.home_ned_m = np.array(v.position_ned_m, dtype=float) if v is not None else np.zeros(3)
        self.home_set = v is not None
        self._home_on_ground = not (moving or airborne)
        self._gcs_lost = False
        if self.selected_offboard and self._offboard_source_ok(now_s, wall_s):
            self.selected_offboard = False
            self._enter(FlightState.OFFBOARD, now_s, self.offboard.trajectory())
            self._event(Severity.INFO, "armed in OFFBOARD")
        elif airborne:
            self.selected_offboard = False
            self._hold_here(now_s, v)
            self._event(Severity.WARNING, "airborne: holding")
        elif moving:
            self.selected_offboard = False
            self._hold_here(now_s, v)
            self._event(Severity.WARNING, "armed in flight: holding position")
        else:
            self.selected_offboard = False
            self._enter(FlightState.ARMED, now_s, None)
            self._event(Severity.INFO, "armed")
        return ACCEPTED

    def disarm(self, now_s: float, vehicle: VehicleState | None = None, force: bool = False) -> Decision:
        if not self.armed:
            return ACCEPTED
        v = self._vehicle_or(vehicle)
        on_ground = self.state is FlightState.ARMED or (
            self.state is FlightState.LAND
            and v is not None
            and float(np.linalg.norm(v.velocity_ned_m_s)) < LANDED_SPEED_M_S
        )
        if not (on_ground or force):
            return Decision(
                Result.DENIED,
                f"disarm denied: in flight ({self.state.value}); land first or force with param2={FORCE_MAGIC}",
            )
        self._disarm(now_s, "disarmed" + (" (forced)" if force and not on_ground else ""))
        return ACCEPTED

    def _disarm(self, now_s: float, why: str) -> None:
        self.offboard.clear_upload()
        self.selected_offboard = False
        self._enter(FlightState.DISARMED, now_s, None)
        self._event(Severity.INFO, why)

    def takeoff(self, now_s: float, vehicle: VehicleState | None, altitude_m: float | None = None) -> Decision:
        """``altitude_m``: above home [m]; None/NaN = MIS_TAKEOFF_ALT. A value above 100 m that is
        within 100 m above the origin's AMSL altitude is read as AMSL (QGroundControl/PX4)."""
        if self.state is FlightState.TAKEOFF:
            return ACCEPTED  # a retry of the command that started it
        if self.state is FlightState.DISARMED:
            return Decision(Result.DENIED, "takeoff denied: disarmed, arm first")
        if self.state is not FlightState.ARMED:
            return Decision(Result.DENIED, f"takeoff denied: already flying ({self.state.value})")
        v = self._vehicle_or(vehicle)
        if v is None or not self.sim_ok:
            return Decision(Result.TEMPORARILY_REJECTED, "takeoff denied: no vehicle state")
        alt = float(self._p("MIS_TAKEOFF_ALT")) if altitude_m is None or math.isnan(altitude_m) else float(altitude_m)
        if alt > MAX_TAKEOFF_REL_M and self.home_alt_amsl_m < alt <= self.home_alt_amsl_m + MAX_TAKEOFF_REL_M:
            alt -= self.home_alt_amsl_m - self.home_ned_m[2]
        if not (0.0 < alt <= MAX_TAKEOFF_REL_M) or not math.isfinite(alt):
            return Decision(
                Result.DENIED, f"takeoff denied: altitude {altitude_m} m not in (0, {MAX_TAKEOFF_REL_M:g}] above home"
            )
        p0 = np.array(v.position_ned_m, dtype=float)
        target = np.array([p0[0], p0[1], self.home_ned_m[2] - alt])
        if target[2] >= p0[2]:
            return Decision(Result.DENIED, f"takeoff denied: already above {alt:g} m")
        self._takeoff_target = target
        path = ramp_path(p0, target, float(self._p("NAV_TKO_SPEED")), now_s, yaw_of(v.q_wxyz))
        self._enter(FlightState.TAKEOFF, now_s, path)
        self._event(Severity.INFO, f"takeoff to {alt:.1f} m")
        return ACCEPTED

    def land(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        if self.state is FlightState.LAND:
            return ACCEPTED
        if self.state is FlightState.DISARMED:
            return Decision(Result.DENIED, "land denied: disarmed (on the ground)")
        if self.state is FlightState.ARMED:
            self._disarm(now_s, "landed: disarmed")
            return ACCEPTED
        v = self._vehicle_or(vehicle)
        if v is None:
            return Decision(Result.TEMPORARILY_REJECTED, "land denied: no vehicle state")
        self._start_land(now_s, v, "landing")
        return ACCEPTED

    def _start_land(self, now_s: float, v: VehicleState, why: str) -> None:
        p0 = np.array(v.position_ned_m, dtype=float)
        z_end = (self.home_ned_m[2] + LAND_BELOW_HOME_M) if self._home_on_ground else p0[2] + LAND_FROM_AIR_M
        z_end = max(z_end, p0[2] + LAND_BELOW_HOME_M)
        path = ramp_path(p0, np.array([p0[0], p0[1], z_end]), float(self._p("NAV_LAND_SPEED")), now_s, yaw_of(v.q_wxyz))
        self._enter(FlightState.LAND, now_s, path)
        self._event(Severity.INFO, why)

    def hold(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        if self.state is FlightState.DISARMED:
            if self.selected_offboard:
                self.selected_offboard = False
                self.version += 1
            return ACCEPTED
        if self.state in (FlightState.ARMED, FlightState.HOLD):
            return ACCEPTED
        self._hold_here(now_s, vehicle)
        self._event(Severity.INFO, "hold")
        return ACCEPTED

    def start_offboard(self, now_s: float, wall_s: float, vehicle: VehicleState | None) -> Decision:
        if self.state is FlightState.OFFBOARD:
            return ACCEPTED
        if not self._offboard_source_ok(now_s, wall_s):
            return Decision(Result.DENIED, "offboard denied: no setpoint stream (>= 2 Hz) and no upload")
        if self.state is FlightState.DISARMED:
            self.selected_offboard = True
            self.version += 1
            return ACCEPTED
        self._vehicle_or(vehicle)
        self._gcs_lost = False
        self._enter(FlightState.OFFBOARD, now_s, self.offboard.trajectory())
        self._event(Severity.INFO, "offboard (" + str(self.offboard.source) + ")")
        return ACCEPTED

    def set_mode(self, now_s: float, wall_s: float, vehicle: VehicleState | None, main: int, sub: int = 0) -> Decision:
        """DO_SET_MODE / SET_MODE with PX4 main and sub modes."""
        main, sub = int(main), int(sub)
        if main == PX4_MAIN_OFFBOARD:
            return self.start_offboard(now_s, wall_s, vehicle)
        if main == PX4_MAIN_AUTO:
            if sub == PX4_SUB_AUTO_LOITER:
                return self.hold(now_s, vehicle)
            if sub == PX4_SUB_AUTO_LAND:
                return self.land(now_s, vehicle)
            if sub == PX4_SUB_AUTO_TAKEOFF:
                return self.takeoff(now_s, vehicle, None)
        if main in (PX4_MAIN_MANUAL, PX4_MAIN_ALTCTL, PX4_MAIN_POSCTL, PX4_MAIN_ACRO, PX4_MAIN_STABILIZED):
            return Decision(Result.DENIED, f"mode {main}.{sub} denied: manual modes need RC, none here")
        return Decision(
            Result.DENIED, f"mode {main}.{sub} unsupported: use OFFBOARD (6), Hold (4.3), Takeoff (4.2) or Land (4.6)"
        )

    def on_setpoint(
        self, fields: SetpointFields, now_s: float, wall_s: float, vehicle: VehicleState | None, sender=None
    ) -> Decision:
        """One SET_POSITION_TARGET_LOCAL_NED from ``sender`` ((sysid, compid); keys the
        offset-clock streamer test of :mod:`autopilot.offboard`); DENIED with the reason when
        rejected."""
        v = self._vehicle_or(vehicle)
        try:
            kind = self.offboard.submit(
                fields,
                now_s,
                wall_s,
                self.period_s,
                float(self._p("COM_OF_LOSS_T")),
                float(self._p("COM_OF_UPL_H")),
                None if v is None else v.position_ned_m,
                None if v is None else v.velocity_ned_m_s,
                None if v is None else yaw_of(v.q_wxyz),
                sender=sender,
            )
        except SetpointError as exc:
            return Decision(Result.DENIED, str(exc))
        finally:
            for text in self.offboard.events:
                self._event(Severity.NOTICE, text)
            self.offboard.events.clear()
        if self.state is FlightState.OFFBOARD:
            if kind == "live" or self.trajectory is not self.offboard.upload:
                self.trajectory = self.offboard.trajectory()
        return ACCEPTED

    def on_gcs_heartbeat(self, wall_s: float) -> None:
        if self._gcs_lost:
            self._event(Severity.INFO, "GCS link regained")
        self._gcs_seen_wall = wall_s
        self._gcs_lost = False

    def set_sim_link(self, ok: bool) -> None:
        if ok == self.sim_ok:
            return
        self.sim_ok = ok
        self.version += 1
        if ok:
            self._event(Severity.INFO, "simulator link up")
        else:
            self._event(Severity.CRITICAL, "simulator link lost")

    def on_clock_reset(self, now_s: float) -> None:
        """The simulator restarted (its time went backwards): disarm, forget trajectories."""
        self.offboard.reset()
        self.home_set = False
        self._specific_force_m_s2 = None
        self._free_fall_since_s = None
        if self.armed:
            self._disarm(now_s, "simulator restarted: disarmed")
        else:
            self._since_s = now_s
        self._vehicle = None

    # ------------------------------------------------------------------ periodic
    def check_links(self, now_s: float, wall_s: float) -> None:
        """Wall-clock failsafes (call often, also when no control step runs)."""
        if self.state is not FlightState.OFFBOARD:
            return
        ob = self.offboard
        if (
            not self._gcs_lost
            and self._gcs_seen_wall is not None
            and wall_s - self._gcs_seen_wall > float(self._p("COM_DL_LOSS_T"))
        ):
            self._gcs_lost = True
            act = int(self._p("COM_DLL_ACT"))
            self._event(Severity.CRITICAL, "GCS link lost" + {0: "", 1: ": holding", 2: ": landing"}[act])
            if act:
                self._failsafe(now_s, act == 2)
                return
        if ob.source == "live" and ob.stream_lost(wall_s, float(self._p("COM_OF_LOSS_T"))):
            land = int(self._p("COM_OBL_ACT")) == 2
            self._event(Severity.WARNING, "offboard setpoints lost: " + ("landing" if land else "holding"))
            self._failsafe(now_s, land)
        elif ob.source is None:
            self._event(Severity.WARNING, "offboard: no setpoint source: holding")
            self._failsafe(now_s, False)

    def _failsafe(self, now_s: float, land: bool) -> None:
        v = self._vehicle
        if land and v is not None:
            self._start_land(now_s, v, "failsafe: landing")
        else:
            self._hold_here(now_s, v)

    def update(self, now_s: float, wall_s: float, vehicle: VehicleState | None) -> Trajectory | None:
        """One control step: automatic transitions; returns the trajectory to follow (None =
        motors off or idle)."""
        v = self._vehicle_or(vehicle)
        if v is not None and not self.home_set:
            self.home_ned_m = np.array(v.position_ned_m, dtype=float)
            self.home_set = True
        ob = self.offboard
        if (
            ob.upload is not None
            and now_s > ob.upload.t_end_s
            and not (self.state is FlightState.OFFBOARD and ob.source == "upload")
        ):
            ob.clear_upload()  # stale: never flown
        s = self.state
        if s is FlightState.ARMED:
            limit = float(self._p("COM_DISARM_PRFLT"))
            if self.airborne and now_s - self._free_fall_since_s >= AIRBORNE_CONFIRM_S:
                # idle motors in the air: falling. Hold here; the ground is unknown below.
                self._home_on_ground = False
                self._hold_here(now_s, v)
                self._event(Severity.WARNING, "airborne: holding")
            elif limit > 0 and now_s - self._since_s > limit:
                self._disarm(now_s, f"auto-disarm: no takeoff within {limit:g} s")
        elif s is FlightState.TAKEOFF and v is not None:
            end = self.trajectory.t_end_s
            reached = abs(v.position_ned_m[2] - self._takeoff_target[2]) < float(self._p("NAV_ACC_RAD"))
            if now_s >= end and (reached or now_s > end + TAKEOFF_GRACE_S):
                self._hold_here(now_s, v, self._takeoff_target)
                self._event(Severity.INFO, "takeoff complete: holding")
        elif s is FlightState.LAND and v is not None:
            speed = float(np.linalg.norm(v.velocity_ned_m_s))
            ref_z = self.trajectory.sample(now_s).position_ned_m[2]
            blocked = ref_z - v.position_ned_m[2] > BLOCKED_M
            if speed < LANDED_SPEED_M_S and blocked and now_s - self._since_s > 0.5:
                if self._still_since_s is None:
                    self._still_since_s = now_s
                elif now_s - self._still_since_s >= float(self._p("COM_DISARM_LAND")):
                    self._disarm(now_s, "landed: disarmed")
            else:
                self._still_since_s = None
        elif s is FlightState.OFFBOARD:
            if ob.source == "upload" and not ob.upload_ready(now_s):
                end = ob.upload.t_end_s if ob.upload is not None else now_s
                last = ob.upload.sample(end) if ob.upload is not None else None
                ob.clear_upload()
                self._event(Severity.INFO, "offboard upload finished: holding")
                if last is not None:
                    self._enter(FlightState.HOLD, now_s, Trajectory.hold(last.position_ned_m, last.yaw_rad, now_s))
                else:
                    self._hold_here(now_s, v)
            else:
                self.check_links(now_s, wall_s)
        return self.trajectory
