"""The commander: arming, the transition table between the flight modes, link checks and
failsafe arbitration. Pure: no sockets, no clocks, no MAVLink; every call takes the autopilot's
clock ``now_s`` (simulated time in lockstep) and, for link timeouts, a wall clock ``wall_s``.

States (:class:`~autopilot.vehicle.decisions.FlightState`; the MAVLink side reports each as a PX4
mode, see ``autopilot.mavlink.modes``): DISARMED (motors off; OFFBOARD may be selected for
arming) and ARMED (on the ground, motors idle) are the commander's own; every other state is a
flight mode of :mod:`autopilot.vehicle.modes` (one class each, built by
:func:`~autopilot.vehicle.modes.build_modes`), the one active in :attr:`Commander.mode`, whose
setpoint is :attr:`Commander.trajectory`: TAKEOFF, HOLD (``hold``, or ``goto``: DO_REPOSITION's
leg, then its end), OFFBOARD, LAND, RTL, POSCTL (``position``), MISSION, ORBIT.

Transitions: arm (DISARMED -> ARMED, or -> OFFBOARD when OFFBOARD was selected, or -> HOLD at the
current position when armed in the air); the requests below (each checks the state it may start
from, then the mode's own ``plan`` checks the arguments); a mode that is done returns a
:class:`~autopilot.vehicle.modes.base.Switch` (takeoff -> HOLD at the target, upload end -> HOLD,
landed -> DISARMED, a mission's RTL item -> RTL). Automatic: ARMED for COM_DISARM_PRFLT (simulated
and wall time) without takeoff -> DISARMED; ARMED on idle confirmed airborne -> HOLD ('airborne:
holding'). Disarm only on the ground, unless forced.

Geofence and rally points: :mod:`autopilot.vehicle.geofence` (checked at every step in flight).

Failsafes: offboard live stream silent for COM_OF_LOSS_T (wall) -> COM_OBL_ACT (hold/land); GCS
heartbeats silent for COM_DL_LOSS_T (wall) while in OFFBOARD -> COM_DLL_ACT (none/hold/land), only
once a GCS heartbeat has been seen; simulator link lost -> health CRITICAL (the loop detects it
with COM_SIM_LOSS_T and calls :meth:`Commander.set_sim_link`); simulator state bad (no pose, or
not finite: the core flies on the last good one and calls :meth:`Commander.set_state_ok`) ->
health DEGRADED and no arming until good states resume; bad for COM_SIM_BAD_T while flying ->
LAND from the last good state; the failure detector (:mod:`autopilot.vehicle.crash_detector`).

Every decision is a :class:`~autopilot.vehicle.decisions.Decision` (outcome + reason); every
event worth telling the operator is queued in :attr:`Commander.events` as (Level, text).
:attr:`Commander.version` increases at every change a heartbeat shows.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import VehicleState
from autopilot.vehicle import failsafes, modes, navigation
from autopilot.vehicle.attitude_offboard import AttitudeFields, AttitudeSetpoint
from autopilot.vehicle.crash_detector import CrashDetector
from autopilot.vehicle.decisions import ACCEPTED, Decision, FlightState, Health, LandedState, Level, Mode, Outcome
from autopilot.vehicle.failsafes import LAND, LinkFailsafes
from autopilot.vehicle.geofence import FenceGuard
from autopilot.vehicle.land_detector import LandDetector
from autopilot.vehicle.manual import StickInput
from autopilot.vehicle.mission import MissionItem
from autopilot.vehicle.modes import FlightMode, ModeContext, Switch
from autopilot.vehicle.modes.land import COM_DISARM_LAND, NAV_LAND_SPEED
from autopilot.vehicle.modes.offboard import COM_OF_LOSS_T, COM_OF_UPL_H
from autopilot.vehicle.modes.takeoff import MIS_TAKEOFF_ALT, NAV_ACC_RAD, NAV_TKO_SPEED
from autopilot.vehicle.offboard import OffboardInput, Setpoint
from autopilot.vehicle.orbit import OrbitSpec
from sitl_common.params import ParamSpec, read_param

_OWN: tuple[ParamSpec, ...] = (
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
)
# the commander's and its automatic modes', in the param_index order they always had (MAVLink sees it)
PARAMS: tuple[ParamSpec, ...] = (COM_OF_LOSS_T, COM_OF_UPL_H, *_OWN, COM_DISARM_LAND, MIS_TAKEOFF_ALT, NAV_TKO_SPEED,
                                 NAV_LAND_SPEED, NAV_ACC_RAD)  # fmt: skip
_SPECS = {s.name: s for s in _OWN + failsafes.PARAMS}


class Commander(FenceGuard):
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
        self.sticks = StickInput()
        self.modes: dict[str, FlightMode] = modes.build_modes(self.offboard, self.sticks)
        self.mode: FlightMode | None = None  # the active flight mode (None: DISARMED, ARMED)
        self.state = FlightState.DISARMED
        self.selected_offboard = False  # OFFBOARD selected while disarmed
        self.home_ned_m = np.zeros(3)
        self.home_set = False
        self._home_on_ground = True
        self.sim_ok = False
        self.state_ok = True  # the simulator's latest states were good (set_state_ok)
        self._state_bad_since_s: float | None = None  # autopilot time the state went bad [s]
        self.arm_blocker: Callable[[float], str | None] | None = (
            None  # (now_s) -> reason arming is denied, or None (the estimator's, EST_TYPE 1)
        )
        self.events: list[tuple[Level, str]] = []
        self.version = 0
        self._since_s = 0.0  # autopilot time the current state began
        self._armed_wall_s = 0.0  # wall time of the arming into ARMED (COM_DISARM_PRFLT, docs/clocks.md)
        self._wall_s = 0.0  # the latest wall time seen [s] (a mode's context)
        self.failsafes = LinkFailsafes(params)
        self._vehicle: VehicleState | None = None
        self.land_detector = LandDetector(params)
        self.crash_detector = CrashDetector(params)
        self.navigator = navigation.Navigator(params, NAV_ACC_RAD)

    # ------------------------------------------------------------------ helpers
    def _p(self, name: str):
        return read_param(_SPECS[name], self.params)

    def _event(self, level: Level, text: str) -> None:
        self.events.append((level, text))

    def pop_events(self) -> list[tuple[Level, str]]:
        ev, self.events = self.events, []
        return ev

    def _vehicle_or(self, vehicle: VehicleState | None) -> VehicleState | None:
        if vehicle is not None:
            self._vehicle = vehicle
        return self._vehicle

    def _ctx(self, now_s: float, vehicle: VehicleState | None = None, wall_s: float | None = None) -> ModeContext:
        """What a mode sees now (:class:`~autopilot.vehicle.modes.base.ModeContext`)."""
        v = self._vehicle_or(vehicle)
        if wall_s is not None:
            self._wall_s = wall_s
        return ModeContext(
            now_s, self._wall_s, v, self.params, self.home_ned_m, self._home_on_ground, self.state_ok,
            self.navigator, self.land_detector, self._event,
        )  # fmt: skip

    # ------------------------------------------------------------------ the transition table
    def _set_state(self, state: FlightState, now_s: float) -> None:
        self.state = state
        self._since_s = now_s
        self.version += 1

    def _ground(self, state: FlightState, now_s: float) -> None:
        """DISARMED or ARMED: no mode flies."""
        if self.mode is not None:
            self.mode.deactivate(self._ctx(now_s))
        self.mode = None
        self._set_state(state, now_s)

    def _switch(self, name: str, ctx: ModeContext) -> None:
        """Leave the active mode, activate mode ``name`` (and what it asks for at once)."""
        new = self.modes[name]
        if self.mode is not None:
            self.mode.deactivate(ctx)
        self.mode = new
        self._set_state(new.state, ctx.t_s)
        self._apply(new.activate(ctx), ctx)

    def _apply(self, switch: Switch | None, ctx: ModeContext) -> None:
        """What a mode asked for: disarm, RTL (a hold if refused), or a hold."""
        if switch is None:
            return
        if switch.to is FlightState.DISARMED:
            self._disarm(ctx.t_s, switch.text, switch.level)
            return
        if switch.text:
            self._event(switch.level, switch.text)
        if switch.to is FlightState.RTL and self.rtl(ctx.t_s, ctx.vehicle).accepted:
            return
        self._hold_here(ctx.t_s, ctx.vehicle, switch.position_ned_m, switch.yaw_rad)

    def _hold_here(self, now_s: float, vehicle: VehicleState | None, position=None, yaw_rad=None) -> None:
        self.modes["hold"].at(position, yaw_rad)
        self._switch("hold", self._ctx(now_s, vehicle))

    def _request(self, name: str, now_s: float, vehicle: VehicleState | None, *args, ready=None) -> Decision:
        """A request for mode ``name``: accepted again while active (unless the mode takes a new
        request), refused from a state it cannot start from, without a vehicle state or when
        ``ready(v)`` says why; then the mode's ``plan(ctx, *args)``, and the mode is entered (or
        changed in place)."""
        mode = self.modes[name]
        if self.mode is mode and mode.retry_accepted:
            return ACCEPTED  # a retry of the request that started it
        refused = mode.refusal(self.state)
        if refused is not None:
            return refused
        v = self._vehicle_or(vehicle)
        if v is None:
            return Decision(Outcome.TEMPORARILY_REJECTED, f"{mode.word} denied: {mode.unready}")
        refused = None if ready is None else ready(v)
        if refused is not None:
            return refused
        ctx = self._ctx(now_s, v)
        d = mode.plan(ctx, *args)
        if d.accepted and self.mode is mode and mode.change(ctx):
            self.version += 1
        elif d.accepted:
            self._switch(name, ctx)
        return d

    # ------------------------------------------------------------------ what it shows
    @property
    def trajectory(self) -> Trajectory | None:
        """What the flight stack follows: the active mode's setpoint (None: motors off or idle)."""
        return None if self.mode is None else self.mode.trajectory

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
        return self.mode is not None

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
        return LandedState.ON_GROUND if self.mode is None else self.mode.landed_state

    @property
    def rtl_landing(self) -> bool:
        """RTL's last phase: the landing path (not a leg)."""
        return self.state is FlightState.RTL and self.modes["rtl"].landing

    @property
    def orbit_status(self) -> OrbitSpec | None:
        """The orbit being flown (ORBIT_EXECUTION_STATUS), else None."""
        return self.modes["orbit"].spec if self.state is FlightState.ORBIT else None

    @property
    def attitude_setpoint(self) -> AttitudeSetpoint | None:
        """The attitude/rate target to fly now (OFFBOARD from SET_ATTITUDE_TARGET), else None."""
        return self.mode.attitude_setpoint if self.state is FlightState.OFFBOARD else None

    @property
    def mission_items(self) -> list[MissionItem]:
        return self.modes["mission"].items

    @property
    def mission_current(self) -> int:
        return self.modes["mission"].current

    @property
    def mission_events(self) -> list[tuple[str, int]]:
        """('current', seq) / ('reached', seq) for MISSION_CURRENT / MISSION_ITEM_REACHED."""
        return self.modes["mission"].events

    @mission_events.setter
    def mission_events(self, events: list[tuple[str, int]]) -> None:
        self.modes["mission"].events = events

    # ------------------------------------------------------------------ arming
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
            if self.selected_offboard and not self._offboard_ok(now_s, wall_s):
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
        if self.selected_offboard and self._offboard_ok(now_s, wall_s):
            self.selected_offboard = False
            self._switch("offboard", self._ctx(now_s))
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
            self._ground(FlightState.ARMED, now_s)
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
        self._ground(FlightState.DISARMED, now_s)
        self._event(level, why)

    # ------------------------------------------------------------------ mode requests
    def set_mode(self, now_s: float, wall_s: float, vehicle: VehicleState | None, mode: Mode, sender=None) -> Decision:
        """A mode a ground station (``sender``: (sysid, compid), None: the vehicle) asked for."""
        if mode is Mode.OFFBOARD:
            return self.start_offboard(now_s, wall_s, vehicle, sender)
        request = {Mode.HOLD: self.hold, Mode.LAND: self.land, Mode.RTL: self.rtl, Mode.POSCTL: self.position_mode,
                   Mode.MISSION: self.start_mission}.get(mode)  # fmt: skip
        return self.takeoff(now_s, vehicle, None) if request is None else request(now_s, vehicle)

    def takeoff(self, now_s: float, vehicle: VehicleState | None, altitude_m: float | None = None) -> Decision:
        """From ARMED only; ``altitude_m`` above home [m] (:meth:`TakeoffMode.plan`)."""

        def ready(v: VehicleState) -> Decision | None:
            if not self.sim_ok:
                return Decision(Outcome.TEMPORARILY_REJECTED, "takeoff denied: no vehicle state")
            tilted = self.crash_detector.tilt_problem(v.R)
            return Decision(Outcome.DENIED, f"takeoff denied: {tilted}") if tilted else None

        return self._request("takeoff", now_s, vehicle, altitude_m, self.home_alt_amsl_m, ready=ready)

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

    def _start_land(self, now_s: float, v: VehicleState, why: str, level: Level = Level.INFO) -> None:
        self._switch("land", self._ctx(now_s, v))
        self._event(level, why)

    def hold(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        if self.state is FlightState.DISARMED:
            if self.selected_offboard:
                self.selected_offboard = False
                self.version += 1
            return ACCEPTED
        goto = self.modes["goto"]
        going = self.mode is goto and goto.going(self._ctx(now_s, vehicle))
        if self.state is FlightState.ARMED or (self.state is FlightState.HOLD and not going):
            return ACCEPTED  # (Hold during a go-to: stop where it is)
        self._hold_here(now_s, vehicle)
        self._event(Level.INFO, "hold")
        return ACCEPTED

    def start_offboard(self, now_s: float, wall_s: float, vehicle: VehicleState | None, sender=None) -> Decision:
        if self.state is FlightState.OFFBOARD:
            return ACCEPTED
        if not self._offboard_ok(now_s, wall_s):
            return Decision(Outcome.DENIED, "offboard denied: no setpoint stream (>= 2 Hz) and no upload")
        refusal = self.offboard.start_refusal(sender)
        if refusal:
            return Decision(Outcome.DENIED, refusal)
        if self.state is FlightState.DISARMED:
            self.selected_offboard = True
            self.version += 1
            return ACCEPTED
        self.failsafes.rearm()
        self._switch("offboard", self._ctx(now_s, vehicle))
        self._event(Level.INFO, "offboard (" + str(self.offboard.source) + ")")
        return ACCEPTED

    def rtl(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        """Return to launch (:mod:`autopilot.vehicle.modes.rtl`) to home or a nearer rally point."""

        def ready(v: VehicleState) -> Decision | None:
            why = "return to launch denied: " + self.modes["rtl"].unready
            return None if self.home_set else Decision(Outcome.TEMPORARILY_REJECTED, why)

        return self._request("rtl", now_s, vehicle, self.rally_ned_m, ready=ready)

    def reposition(self, now_s: float, vehicle, target_ned_m, speed_m_s=None, yaw_rad=None) -> Decision:
        """DO_REPOSITION: go to ``target_ned_m``, then hold (:meth:`GotoMode.plan`)."""
        return self._request("goto", now_s, vehicle, target_ned_m, speed_m_s, yaw_rad)

    def orbit(self, now_s: float, vehicle, centre_ned_m, radius_m=None, speed_m_s=None, yaw_behaviour=None) -> Decision:
        """DO_ORBIT: start or change the orbit (:meth:`OrbitMode.plan`)."""
        return self._request("orbit", now_s, vehicle, centre_ned_m, radius_m, speed_m_s, yaw_behaviour)

    def position_mode(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        return self._request("position", now_s, vehicle)

    def change_speed(
        self, now_s: float, vehicle: VehicleState | None, speed_type: float | None, speed_m_s: float | None
    ) -> Decision:
        """DO_CHANGE_SPEED (:meth:`Navigator.change_speed`); the active mode rebuilds a leg it flies."""
        d = self.navigator.change_speed(speed_type, speed_m_s)
        v = self._vehicle_or(vehicle)
        if d.accepted and v is not None and self.mode is not None:
            self.mode.replan(self._ctx(now_s, v))
        return d

    def on_manual_control(self, x: int, y: int, z: int, r: int, wall_s: float) -> Decision:
        """One MANUAL_CONTROL from a ground station (any mode: it is used in Position mode)."""
        reason = self.sticks.submit(x, y, z, r, wall_s)
        return ACCEPTED if reason is None else Decision(Outcome.DENIED, reason)

    # ------------------------------------------------------------------ the mission
    def set_mission(self, items: list[MissionItem]) -> Decision:
        """A whole uploaded mission (an empty one clears it)."""
        if self.state is FlightState.MISSION:
            return Decision(Outcome.DENIED, "mission upload denied: flying the mission, switch to Hold first")
        return self.modes["mission"].load(items, self.home_ned_m, self.navigator)

    def clear_mission(self, now_s: float) -> Decision:
        if self.state is FlightState.MISSION:
            self._hold_here(now_s, None)
            self._event(Level.INFO, "mission cleared: holding")
        return self.modes["mission"].load([], self.home_ned_m, self.navigator)

    def set_mission_current(self, now_s: float, vehicle: VehicleState | None, seq: int) -> Decision:
        mission = self.modes["mission"]
        d = mission.set_current(seq)
        v = self._vehicle_or(vehicle)
        if d.accepted and self.state is FlightState.MISSION and v is not None:
            ctx = self._ctx(now_s, v)
            self._apply(mission.jump(ctx), ctx)
        return d

    def start_mission(self, now_s: float, vehicle: VehicleState | None) -> Decision:
        return self._request("mission", now_s, vehicle, self.state is FlightState.ARMED)

    # ------------------------------------------------------------------ offboard input
    def _offboard_ok(self, now_s: float, wall_s: float) -> bool:
        return self.modes["offboard"].source_ok(self._ctx(now_s, None, wall_s))

    def on_setpoint(self, fields: Setpoint, now_s: float, wall_s: float, vehicle, sender=None) -> Decision:
        """One SET_POSITION_TARGET_LOCAL_NED from ``sender`` (:meth:`OffboardMode.take_setpoint`)."""
        ctx = self._ctx(now_s, vehicle, wall_s)
        return self.modes["offboard"].take_setpoint(
            ctx, fields, self.period_s, sender, self.state is FlightState.OFFBOARD
        )

    def on_attitude_target(self, fields: AttitudeFields, now_s: float, wall_s: float, vehicle) -> Decision:
        """One SET_ATTITUDE_TARGET (:meth:`OffboardMode.take_attitude`)."""
        ctx = self._ctx(now_s, vehicle, wall_s)
        return self.modes["offboard"].take_attitude(ctx, fields, self.state is FlightState.OFFBOARD)

    def upload(self, samples, now_s: float, vehicle: VehicleState | None = None) -> Decision:
        """A whole upload at once (:meth:`OffboardMode.take_upload`)."""
        return self.modes["offboard"].take_upload(
            self._ctx(now_s, vehicle), samples, self.state is FlightState.OFFBOARD
        )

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
        self._wall_s = wall_s
        if self.state is not FlightState.OFFBOARD:
            text = self.offboard.orphaned(wall_s)
            if text:
                self._event(Level.WARNING, text)
                if self.selected_offboard and not self._offboard_ok(now_s, wall_s):
                    self.selected_offboard = False
                    self.version += 1
            return
        for fs in self.failsafes.check(self.offboard, wall_s, float(read_param(COM_OF_LOSS_T, self.params))):
            self._event(fs.level, fs.text)
            if fs.action is not None:
                self._failsafe(now_s, fs.action == LAND)
                return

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
        text = f"failsafe: simulator state invalid for {now_s - since:.1f} s: landing"
        self._start_land(now_s, v, text, Level.CRITICAL)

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
        """One control step: automatic transitions, then the active mode's; returns the
        trajectory to follow (None = motors off or idle)."""
        v = self._vehicle_or(vehicle)
        self._wall_s = wall_s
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
        mode = self.mode
        if self.state is FlightState.ARMED:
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
        elif mode is not None and (v is not None or not mode.needs_vehicle):
            ctx = self._ctx(now_s, v)
            switch = mode.update(ctx)
            if switch is not None:
                self._apply(switch, ctx)
            elif self.state is FlightState.OFFBOARD:
                self.check_links(now_s, wall_s)
        if self.flying and self.state is not FlightState.LAND and v is not None:
            self._check_fence(now_s, v)  # geofence and its breach action (autopilot.vehicle.geofence)
        return self.trajectory
