"""The commander: the vehicle's state machine, command decisions and failsafes. Pure: no
sockets, no clocks, no MAVLink; every call takes the autopilot's clock ``now_s`` (simulated time
in lockstep) and, for link timeouts, a wall clock ``wall_s``.

States (:class:`~autopilot.vehicle.decisions.FlightState`) and what the flight stack follows
(the MAVLink side reports each as a PX4 mode, see ``autopilot.mavlink.modes``):

=========  =================================================================
state      what the flight stack follows
=========  =================================================================
DISARMED   nothing: motors off (OFFBOARD may be selected for arming)
ARMED      nothing: armed on the ground, motors idle
TAKEOFF    a climb at NAV_TKO_SPEED to MIS_TAKEOFF_ALT (or the given altitude)
HOLD       a hold at the position where HOLD began, or a go-to's leg, then its end
OFFBOARD   the live setpoint path or the upload (autopilot.vehicle.offboard)
LAND       a descent at NAV_LAND_SPEED to 1 m below home
RTL        return to launch: climb, home, descend, land (autopilot.vehicle.auto_modes)
POSCTL     sticks as velocities, released sticks hold (autopilot.vehicle.manual)
MISSION    the uploaded items, leg by leg (autopilot.vehicle.mission)
ORBIT      a circle around a centre, DO_ORBIT (autopilot.vehicle.orbit)
=========  =================================================================

Transitions: arm (DISARMED -> ARMED, or -> OFFBOARD when OFFBOARD was selected, or -> HOLD at the
current position when armed in the air); takeoff (ARMED -> TAKEOFF -> HOLD at the target);
set mode Hold / OFFBOARD / Land / Takeoff; land (-> LAND -> DISARMED when landed); disarm (only on
the ground, unless forced). Automatic: ARMED for COM_DISARM_PRFLT (simulated and wall time)
without takeoff -> DISARMED; landed (:mod:`autopilot.vehicle.land_detector`) for COM_DISARM_LAND
in LAND -> DISARMED; armed airborne -> HOLD here ('airborne: holding'), and ARMED on idle
confirmed airborne -> the same.

Geofence and rally points: :mod:`autopilot.vehicle.geofence` (checked at every step in flight).

Failsafes: offboard live stream silent for COM_OF_LOSS_T (wall) -> COM_OBL_ACT (hold/land); an
upload that ends -> HOLD at its end; GCS heartbeats silent for COM_DL_LOSS_T (wall) while in
OFFBOARD -> COM_DLL_ACT (none/hold/land), only once a GCS heartbeat has been seen; simulator
link lost -> health CRITICAL (the loop detects it with COM_SIM_LOSS_T and calls
:meth:`Commander.set_sim_link`); simulator state bad (no pose, or not finite: the core flies on
the last good one and calls :meth:`Commander.set_state_ok`) -> health DEGRADED and no arming
until good states resume; bad for COM_SIM_BAD_T while flying -> LAND from the last good state.

Every decision is a :class:`~autopilot.vehicle.decisions.Decision` (outcome + reason); every
event worth telling the operator is queued in :attr:`Commander.events` as (Level, text).
:attr:`Commander.version` increases at every change a heartbeat shows.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from autopilot.vehicle import failsafes, navigation
from autopilot.vehicle.attitude_offboard import AttitudeError, AttitudeFields, AttitudeSetpoint, decode_attitude_target
from autopilot.vehicle.auto_modes import AutoModes
from autopilot.vehicle.crash_detector import CrashDetector
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, Health, LandedState, Level, Mode, Outcome
from autopilot.vehicle.failsafes import LAND, LinkFailsafes
from autopilot.vehicle.geofence import FenceGuard
from autopilot.vehicle.land_detector import LandDetector
from autopilot.vehicle.manual import ManualMode, StickInput
from autopilot.vehicle.mission import MissionMode
from autopilot.vehicle.offboard import OffboardInput, Setpoint, SetpointError
from autopilot.vehicle.orbit import OrbitMode
from autopilot.vehicle.paths import ramp_path
from sitl_common.params import ParamSpec, read_param
from sitl_common.rotation import yaw_of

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
        "COM_OF_UPL_H",
        300.0,
        0.0,
        3600.0,
        "s",
        "Offboard: setpoints stamped at least 1 ms and at most this far in the future are "
        "uploaded trajectory samples; 0 = every setpoint is live.",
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
        "COM_SIM_BAD_T",
        1.0,
        0.0,
        60.0,
        "s",
        "Flying on an invalid simulator state (no pose, not finite) this long of autopilot time: "
        "failsafe land from the last good state (as PX4 descends when its estimate is lost, "
        "COM_POS_FS_DELAY); 0 = never.",
    ),
    ParamSpec(
        "COM_DISARM_PRFLT",
        10.0,
        0.0,
        300.0,
        "s",
        "Armed on the ground without takeoff this long (simulated and wall time): disarm; 0 = never.",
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
_SPECS = {s.name: s for s in PARAMS + failsafes.PARAMS}
_FLYING = (
    FlightState.TAKEOFF,
    FlightState.HOLD,
    FlightState.OFFBOARD,
    FlightState.LAND,
    FlightState.RTL,
    FlightState.POSCTL,
    FlightState.MISSION,
    FlightState.ORBIT,
)

MAX_TAKEOFF_REL_M = 100.0
TAKEOFF_GRACE_S = 5.0  # after the climb's end, hold even if NAV_ACC_RAD was not reached
LAND_BELOW_HOME_M = 1.0
LAND_FROM_AIR_M = 100.0  # descent depth when home was set in the air (ground unknown)
LAND_SETTLE_S = 0.5  # a landing younger than this is never judged landed


class Commander(AutoModes, ManualMode, MissionMode, OrbitMode, FenceGuard):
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
        self.offboard = OffboardInput(params)
        self.state = FlightState.DISARMED
        self.selected_offboard = False  # OFFBOARD selected while disarmed
        self.trajectory: Trajectory | None = None
        self.home_ned_m = np.zeros(3)
        self.home_set = False
        self._home_on_ground = True
        self.sim_ok = False
        self.state_ok = True  # the simulator's latest states were good (set_state_ok)
        self._state_bad_since_s: float | None = None  # autopilot time the state went bad [s]
        # (now_s) -> reason arming is denied, or None (the estimator's, EST_TYPE 1)
        self.arm_blocker: Callable[[float], str | None] | None = None
        self.events: list[tuple[Level, str]] = []
        self.version = 0
        self._since_s = 0.0  # autopilot time the current state began
        self._armed_wall_s = 0.0  # wall time of the arming into ARMED (COM_DISARM_PRFLT, docs/clocks.md)
        self._still_since_s: float | None = None
        self._takeoff_target: np.ndarray | None = None
        self.failsafes = LinkFailsafes(params)
        self._vehicle: VehicleState | None = None
        self.land_detector = LandDetector(params)
        self.crash_detector = CrashDetector(params)
        self.navigator = navigation.Navigator(params, _SPECS["NAV_ACC_RAD"])
        self.sticks = StickInput()
        self._mission_init()

    # ------------------------------------------------------------------ helpers
    def _p(self, name: str):
        return read_param(_SPECS[name], self.params)

    def _event(self, level: Level, text: str) -> None:
        self.events.append((level, text))

    def pop_events(self) -> list[tuple[Level, str]]:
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

    def on_imu(self, now_s: float, fx: float, fy: float, fz: float) -> None:
        """The IMU's specific force [m/s^2, FRD] (HIL_SENSOR xacc, yacc, zacc) at ``now_s``; a
        non-finite reading is ignored (the last one stands)."""
        self.land_detector.on_imu(now_s, fx, fy, fz)

    @property
    def airborne(self) -> bool:
        """The latest IMU reading says nothing supports the vehicle (the land detector's)."""
        return self.land_detector.airborne

    @property
    def armed(self) -> bool:
        return self.state is not FlightState.DISARMED

    @property
    def flying(self) -> bool:
        return self.state in _FLYING

    @property
    def offboard_shown(self) -> bool:
        """OFFBOARD is the mode to report: flown, or selected for arming."""
        return self.state is FlightState.OFFBOARD or (self.state is FlightState.DISARMED and self.selected_offboard)

    @property
    def health(self) -> Health:
        if not self.sim_ok:
            return Health.CRITICAL
        if not self.state_ok:
            return Health.DEGRADED
        return Health.ACTIVE if self.armed else Health.STANDBY

    @property
    def landed_state(self) -> LandedState:
        return {
            FlightState.DISARMED: LandedState.ON_GROUND,
            FlightState.ARMED: LandedState.ON_GROUND,
            FlightState.TAKEOFF: LandedState.TAKEOFF,
            FlightState.LAND: LandedState.LANDING,
        }.get(self.state, self._auto_landed_state())

    def _offboard_source_ok(self, now_s: float, wall_s: float) -> bool:
        ob = self.offboard
        if ob.source == "upload":
            return ob.upload_ready(now_s)
        return ob.source in ("live", "attitude") and ob.stream_ok(wall_s, float(self._p("COM_OF_LOSS_T")))

    # ------------------------------------------------------------------ commands
    def arm(
        self, now_s: float, wall_s: float, vehicle: VehicleState | None, force: bool = False, sender=None
    ) -> Decision:
        """``sender``: who asks ((sysid, compid); None: the vehicle itself), for an open upload."""
        if self.armed:
            return ACCEPTED
        v = self._vehicle_or(vehicle)
        if not force:
            if not self.sim_ok:
                return Decision(Outcome.TEMPORARILY_REJECTED, "arming denied: simulator link down")
            if v is None:
                return Decision(Outcome.TEMPORARILY_REJECTED, "arming denied: no vehicle state yet")
            if not self.state_ok:
                return Decision(Outcome.TEMPORARILY_REJECTED, "arming denied: simulator state invalid")
            why = None if self.arm_blocker is None else self.arm_blocker(now_s)
            if why:
                return Decision(Outcome.TEMPORARILY_REJECTED, f"arming denied: {why}")
            why = self.fence_arm_problem(v)
            if why:
                return Decision(Outcome.DENIED, f"arming denied: {why}")
            if self.selected_offboard and not self._offboard_source_ok(now_s, wall_s):
                return Decision(Outcome.DENIED, "arming denied: OFFBOARD selected but no setpoint stream or upload")
            refusal = self.offboard.start_refusal(sender) if self.selected_offboard else None
            if refusal:
                return Decision(Outcome.DENIED, refusal.replace("offboard denied", "arming denied"))
            tilted = None if self.airborne else self.crash_detector.tilt_problem(v.R)
            if tilted:
                return Decision(Outcome.DENIED, f"arming denied: {tilted}")
        moving = v is not None and self.land_detector.moving(float(np.linalg.norm(v.velocity_ned_m_s)))
        airborne = self.airborne
        self.home_ned_m = np.array(v.position_ned_m, dtype=float) if v is not None else np.zeros(3)
        self.home_set = v is not None
        self._home_on_ground = not (moving or airborne)
        self.failsafes.rearm()
        self.crash_detector.reset()
        if self.selected_offboard and self._offboard_source_ok(now_s, wall_s):
            self.selected_offboard = False
            self._enter_offboard(now_s)
            self._event(Level.INFO, "armed in OFFBOARD")
        elif airborne:
            self.selected_offboard = False
            self._hold_here(now_s, v)
            self._event(Level.WARNING, "airborne: holding")
        elif moving:
            self.selected_offboard = False
            self._hold_here(now_s, v)
            self._event(Level.WARNING, "armed in flight: holding position")
        else:
            self.selected_offboard = False
            self._armed_wall_s = wall_s
            self._enter(FlightState.ARMED, now_s, None)
            self._event(Level.INFO, "armed")
        return ACCEPTED

    def disarm(self, now_s: float, vehicle: VehicleState | None = None, force: bool = False) -> Decision:
        if not self.armed:
            return ACCEPTED
        v = self._vehicle_or(vehicle)
        on_ground = (
            self.state is FlightState.ARMED
            or self.crash_detector.crashed  # lying on the ground (FD_ACT 0 only tells)
            or (
                self.state is FlightState.LAND
                and v is not None
                and self.land_detector.still(float(np.linalg.norm(v.velocity_ned_m_s)))
            )
        )
        if not (on_ground or force):
            return Decision(
                Outcome.DENIED,
                f"disarm denied: in flight ({self.state.value}); land first or force it",
            )
        self._disarm(now_s, "disarmed" + (" (forced)" if force and not on_ground else ""))
        return ACCEPTED

    def _disarm(self, now_s: float, why: str, level: Level = Level.INFO) -> None:
        self.offboard.clear_upload()
        self.selected_offboard = False
        self._enter(FlightState.DISARMED, now_s, None)
        self._event(level, why)

    def takeoff(self, now_s: float, vehicle: VehicleState | None, altitude_m: float | None = None) -> Decision:
        """``altitude_m``: above home [m]; None/NaN = MIS_TAKEOFF_ALT. A value above 100 m that is
        within 100 m above the origin's AMSL altitude is read as AMSL (QGroundControl/PX4)."""
        if self.state is FlightState.TAKEOFF:
            return ACCEPTED  # a retry of the command that started it
        if self.state is FlightState.DISARMED:
            return Decision(Outcome.DENIED, "takeoff denied: disarmed, arm first")
        if self.state is not FlightState.ARMED:
            return Decision(Outcome.DENIED, f"takeoff denied: already flying ({self.state.value})")
        v = self._vehicle_or(vehicle)
        if v is None or not self.sim_ok:
            return Decision(Outcome.TEMPORARILY_REJECTED, "takeoff denied: no vehicle state")
        tilted = self.crash_detector.tilt_problem(v.R)
        if tilted:
            return Decision(Outcome.DENIED, f"takeoff denied: {tilted}")
        alt = float(self._p("MIS_TAKEOFF_ALT")) if altitude_m is None or math.isnan(altitude_m) else float(altitude_m)
        if alt > MAX_TAKEOFF_REL_M and self.home_alt_amsl_m < alt <= self.home_alt_amsl_m + MAX_TAKEOFF_REL_M:
            alt -= self.home_alt_amsl_m - self.home_ned_m[2]
        if not (0.0 < alt <= MAX_TAKEOFF_REL_M) or not math.isfinite(alt):
            return Decision(
                Outcome.DENIED, f"takeoff denied: altitude {altitude_m} m not in (0, {MAX_TAKEOFF_REL_M:g}] above home"
            )
        p0 = np.array(v.position_ned_m, dtype=float)
        target = np.array([p0[0], p0[1], self.home_ned_m[2] - alt])
        if target[2] >= p0[2]:
            return Decision(Outcome.DENIED, f"takeoff denied: already above {alt:g} m")
        self._takeoff_target = target
        path = ramp_path(p0, target, float(self._p("NAV_TKO_SPEED")), now_s, yaw_of(v.q_wxyz))
        self._enter(FlightState.TAKEOFF, now_s, path)
        self._event(Level.INFO, f"takeoff to {alt:.1f} m")
        return ACCEPTED

    def land(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        if self.state is FlightState.LAND:
            return ACCEPTED
        if self.state is FlightState.DISARMED:
            return Decision(Outcome.DENIED, "land denied: disarmed (on the ground)")
        if self.state is FlightState.ARMED:
            self._disarm(now_s, "landed: disarmed")
            return ACCEPTED
        v = self._vehicle_or(vehicle)
        if v is None:
            return Decision(Outcome.TEMPORARILY_REJECTED, "land denied: no vehicle state")
        self._start_land(now_s, v, "landing")
        return ACCEPTED

    def _start_land(self, now_s: float, v: VehicleState, why: str) -> None:
        self._enter(FlightState.LAND, now_s, self._land_path(now_s, v))
        self._event(Level.INFO, why)

    def _land_path(self, now_s: float, v: VehicleState, xy_ned_m=None) -> Trajectory:
        """Down at NAV_LAND_SPEED from the vehicle (above ``xy_ned_m`` when given) into the ground."""
        p0 = np.array(v.position_ned_m, dtype=float)
        if xy_ned_m is not None:
            p0[:2] = xy_ned_m
        z_end = (self.home_ned_m[2] + LAND_BELOW_HOME_M) if self._home_on_ground else p0[2] + LAND_FROM_AIR_M
        z_end = max(z_end, p0[2] + LAND_BELOW_HOME_M)
        return ramp_path(p0, np.array([p0[0], p0[1], z_end]), float(self._p("NAV_LAND_SPEED")), now_s, yaw_of(v.q_wxyz))

    def hold(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        if self.state is FlightState.DISARMED:
            if self.selected_offboard:
                self.selected_offboard = False
                self.version += 1
            return ACCEPTED
        going = self.navigator.active(self.trajectory) and now_s < self.trajectory.t_end_s
        if self.state is FlightState.ARMED or (self.state is FlightState.HOLD and not going):
            return ACCEPTED  # (Hold during a go-to: stop where it is)
        self._hold_here(now_s, vehicle)
        self._event(Level.INFO, "hold")
        return ACCEPTED

    def _enter_offboard(self, now_s: float) -> None:
        if self.offboard.source == "upload":
            self.offboard.commit_upload()  # started: complete, whatever its uploader does next
        self._enter(FlightState.OFFBOARD, now_s, self._offboard_path(now_s))

    def start_offboard(self, now_s: float, wall_s: float, vehicle: VehicleState | None, sender=None) -> Decision:
        if self.state is FlightState.OFFBOARD:
            return ACCEPTED
        if not self._offboard_source_ok(now_s, wall_s):
            return Decision(Outcome.DENIED, "offboard denied: no setpoint stream (>= 2 Hz) and no upload")
        refusal = self.offboard.start_refusal(sender)
        if refusal:
            return Decision(Outcome.DENIED, refusal)
        if self.state is FlightState.DISARMED:
            self.selected_offboard = True
            self.version += 1
            return ACCEPTED
        self._vehicle_or(vehicle)
        self.failsafes.rearm()
        self._enter_offboard(now_s)
        self._event(Level.INFO, "offboard (" + str(self.offboard.source) + ")")
        return ACCEPTED

    def set_mode(self, now_s: float, wall_s: float, vehicle: VehicleState | None, mode: Mode, sender=None) -> Decision:
        """A mode a ground station (``sender``: (sysid, compid), None: the vehicle) asked for."""
        if mode is Mode.OFFBOARD:
            return self.start_offboard(now_s, wall_s, vehicle, sender)
        if mode is Mode.HOLD:
            return self.hold(now_s, vehicle)
        if mode is Mode.LAND:
            return self.land(now_s, vehicle)
        if mode is Mode.RTL:
            return self.rtl(now_s, vehicle)
        if mode is Mode.POSCTL:
            return self.position_mode(now_s, vehicle)
        if mode is Mode.MISSION:
            return self.start_mission(now_s, vehicle)
        return self.takeoff(now_s, vehicle, None)

    def on_setpoint(
        self, fields: Setpoint, now_s: float, wall_s: float, vehicle: VehicleState | None, sender=None
    ) -> Decision:
        """One SET_POSITION_TARGET_LOCAL_NED from ``sender`` ((sysid, compid); keys the
        offset-clock streamer test of :mod:`autopilot.vehicle.offboard`); DENIED with the reason when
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
            return Decision(Outcome.DENIED, str(exc))
        finally:
            for text in self.offboard.events:
                self._event(Level.NOTICE, text)
            self.offboard.events.clear()
        if self.state is FlightState.OFFBOARD:
            if kind == "live" or self.trajectory is not self.offboard.upload:
                self.trajectory = self.offboard.trajectory()
        return ACCEPTED

    def _offboard_path(self, now_s: float) -> Trajectory:
        """The offboard source's path; for an attitude target (no path) a hold here, which the
        core does not fly while :attr:`attitude_setpoint` is set but keeps every path-based
        check (land detector, failsafes) defined."""
        traj = self.offboard.trajectory()
        if traj is not None:
            return traj
        v = self._vehicle
        p = v.position_ned_m if v is not None else self.home_ned_m
        return Trajectory.hold(np.asarray(p, dtype=float), yaw_of(v.q_wxyz) if v is not None else 0.0, now_s)

    @property
    def attitude_setpoint(self) -> AttitudeSetpoint | None:
        """The attitude/rate target to fly now (OFFBOARD from SET_ATTITUDE_TARGET), else None."""
        ob = self.offboard
        return ob.attitude if self.state is FlightState.OFFBOARD and ob.source == "attitude" else None

    def on_attitude_target(
        self, fields: AttitudeFields, now_s: float, wall_s: float, vehicle: VehicleState | None
    ) -> Decision:
        """One SET_ATTITUDE_TARGET (:mod:`autopilot.vehicle.attitude_offboard`): the newest
        offboard source; DENIED with the reason when refused (nothing changes)."""
        v = self._vehicle_or(vehicle)
        try:
            sp = decode_attitude_target(fields)
        except AttitudeError as exc:
            self.offboard.rejected += 1
            return Decision(Outcome.DENIED, str(exc))
        was = self.offboard.source
        self.offboard.note_attitude(sp, wall_s)
        if self.state is FlightState.OFFBOARD and was != "attitude":
            self.trajectory = self._offboard_path(now_s) if v is not None else self.trajectory
        return ACCEPTED

    def upload(self, samples, now_s: float, vehicle: VehicleState | None = None) -> Decision:
        """A whole upload at once (:meth:`OffboardInput.upload_batch`; ``samples`` = (time_boot_ms,
        position, velocity, acceleration, yaw)); DENIED with the reason when rejected."""
        self._vehicle_or(vehicle)
        try:
            self.offboard.upload_batch(*samples, now_s, float(self._p("COM_OF_UPL_H")))
        except SetpointError as exc:
            return Decision(Outcome.DENIED, str(exc))
        if self.state is FlightState.OFFBOARD:
            self.trajectory = self.offboard.trajectory()
        return ACCEPTED

    def on_peer_heartbeat(self, sender, wall_s: float) -> None:
        """A HEARTBEAT from any client ``sender`` ((sysid, compid)): an open upload's uploader is alive."""
        self.offboard.heartbeat(sender, wall_s)

    def on_gcs_heartbeat(self, wall_s: float) -> None:
        text = self.failsafes.gcs_heartbeat(wall_s)
        if text:
            self._event(Level.INFO, text)

    def set_sim_link(self, ok: bool) -> None:
        if ok == self.sim_ok:
            return
        self.sim_ok = ok
        self.version += 1
        if ok:
            self._event(Level.INFO, "simulator link up")
        else:
            self._event(Level.CRITICAL, "simulator link lost")

    def set_state_ok(self, ok: bool) -> None:
        """The simulator's state went bad (the vehicle flies on the last good one) or good again."""
        if ok == self.state_ok:
            return
        self.state_ok = ok
        self.version += 1
        if ok:
            self._event(Level.INFO, "simulator state valid again")
        else:
            self._event(Level.CRITICAL, "simulator state invalid: flying on the last good state")

    def on_clock_reset(self, now_s: float) -> None:
        """The simulator restarted (its time went backwards): disarm, forget trajectories."""
        self.offboard.reset()
        self.home_set = False
        self.land_detector.reset()
        if self.armed:
            self._disarm(now_s, "simulator restarted: disarmed")
        else:
            self._since_s = now_s
        self._vehicle = None

    # ------------------------------------------------------------------ periodic
    def check_links(self, now_s: float, wall_s: float) -> None:
        """Wall-clock failsafes (call often, also when no control step runs)."""
        if self.state is not FlightState.OFFBOARD:
            text = self.offboard.orphaned(wall_s)
            if text:
                self._event(Level.WARNING, text)
                if self.selected_offboard and not self._offboard_source_ok(now_s, wall_s):
                    self.selected_offboard = False
                    self.version += 1
            return
        for fs in self.failsafes.check(self.offboard, wall_s, float(self._p("COM_OF_LOSS_T"))):
            self._event(fs.level, fs.text)
            if fs.action is not None:
                self._failsafe(now_s, fs.action == LAND)
                return

    def _check_landed(self, now_s: float, v: VehicleState) -> None:
        """Landing (LAND, RTL's last phase): still and held by the ground for COM_DISARM_LAND: disarm."""
        if not self.state_ok:  # a frozen last good state looks still: never disarm on it
            self._still_since_s = None
            return
        speed = float(np.linalg.norm(v.velocity_ned_m_s))
        ref_z = self.trajectory.sample(now_s).position_ned_m[2]
        held = self.land_detector.held_by_ground(ref_z, v.position_ned_m[2])
        if self.land_detector.still(speed) and held and now_s - self._since_s > LAND_SETTLE_S:
            if self._still_since_s is None:
                self._still_since_s = now_s
            elif now_s - self._still_since_s >= float(self._p("COM_DISARM_LAND")):
                self._disarm(now_s, "landed: disarmed")
        else:
            self._still_since_s = None

    def _check_state_failsafe(self, now_s: float, v: VehicleState | None) -> None:
        """COM_SIM_BAD_T of invalid simulator states while flying (not landing already): land from
        the last good state (the descent is flown on that state until good ones come back)."""
        if self.state_ok:
            self._state_bad_since_s = None
            return
        since = self._state_bad_since_s
        if since is None:
            self._state_bad_since_s = since = now_s
        limit = float(self._p("COM_SIM_BAD_T"))
        if limit <= 0.0 or v is None or not self.flying or self.state is FlightState.LAND or now_s - since < limit:
            return
        self._enter(FlightState.LAND, now_s, self._land_path(now_s, v))
        self._event(Level.CRITICAL, f"failsafe: simulator state invalid for {now_s - since:.1f} s: landing")

    def _failsafe(self, now_s: float, land: bool) -> None:
        v = self._vehicle
        if land and v is not None:
            self._start_land(now_s, v, "failsafe: landing")
        else:
            self._hold_here(now_s, v)

    def _check_failures(self, now_s: float, v: VehicleState) -> bool:
        """The failure detector (:mod:`autopilot.vehicle.crash_detector`) while flying; True when
        it disarmed the vehicle."""
        speed = float(np.linalg.norm(v.velocity_ned_m_s))
        found = self.crash_detector.check(
            now_s, v.R, speed, self.airborne, self.land_detector.still_speed_m_s, self._home_on_ground
        )
        if found is None:
            return False
        self._event(Level.CRITICAL, found.text)
        if found.disarm:
            self._disarm(now_s, f"failsafe: disarmed ({found.kind})", Level.CRITICAL)
        return found.disarm

    def update(self, now_s: float, wall_s: float, vehicle: VehicleState | None) -> Trajectory | None:
        """One control step: automatic transitions; returns the trajectory to follow (None =
        motors off or idle)."""
        v = self._vehicle_or(vehicle)
        if v is not None and not self.home_set:
            self.home_ned_m = np.array(v.position_ned_m, dtype=float)
            self.home_set = True
        if v is not None and self.flying and self._check_failures(now_s, v):
            return None
        ob = self.offboard
        if (
            ob.upload is not None
            and now_s > ob.upload.t_end_s
            and not (self.state is FlightState.OFFBOARD and ob.source == "upload")
        ):
            text = ob.drop_stale()  # never flown
            if text:
                self._event(Level.WARNING, text)
        self._check_state_failsafe(now_s, v)
        s = self.state
        if s is FlightState.ARMED:
            limit = float(self._p("COM_DISARM_PRFLT"))
            if self.land_detector.airborne_confirmed(now_s):
                # idle motors in the air: falling. Hold here; the ground is unknown below.
                self._home_on_ground = False
                self._hold_here(now_s, v)
                self._event(Level.WARNING, "airborne: holding")
            elif limit > 0 and now_s - self._since_s > limit and wall_s - self._armed_wall_s > limit:
                # waits for an operator's takeoff: on both clocks, so that it fires neither early
                # at a high speed factor nor while simulated time stands still (docs/clocks.md)
                self._disarm(now_s, f"auto-disarm: no takeoff within {limit:g} s")
        elif s is FlightState.TAKEOFF and v is not None:
            end = self.trajectory.t_end_s
            reached = abs(v.position_ned_m[2] - self._takeoff_target[2]) < float(self._p("NAV_ACC_RAD"))
            if now_s >= end and (reached or now_s > end + TAKEOFF_GRACE_S):
                self._hold_here(now_s, v, self._takeoff_target)
                self._event(Level.INFO, "takeoff complete: holding")
        elif s is FlightState.LAND and v is not None:
            self._check_landed(now_s, v)
        elif s in (FlightState.HOLD, FlightState.RTL) and v is not None:
            self._update_auto(now_s, v)
        elif s is FlightState.POSCTL and v is not None:
            self._update_manual(now_s, wall_s, v)
        elif s is FlightState.MISSION and v is not None:
            self._update_mission(now_s, v)
        elif s is FlightState.ORBIT and v is not None:
            self._update_orbit(now_s, v)
        elif s is FlightState.OFFBOARD:
            if ob.source == "upload" and not ob.upload_ready(now_s):
                end = ob.upload.t_end_s if ob.upload is not None else now_s
                last = ob.upload.sample(end) if ob.upload is not None else None
                ob.clear_upload()
                self._event(Level.INFO, "offboard upload finished: holding")
                if last is not None:
                    self._enter(FlightState.HOLD, now_s, Trajectory.hold(last.position_ned_m, last.yaw_rad, now_s))
                else:
                    self._hold_here(now_s, v)
            else:
                self.check_links(now_s, wall_s)
        if self.state in _FLYING and self.state is not FlightState.LAND and v is not None:
            self._check_fence(now_s, v)  # geofence and its breach action (autopilot.vehicle.geofence)
        return self.trajectory
