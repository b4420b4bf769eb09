"""The autopilot itself, without I/O: commander + flight stack + parameters + the autopilot's
clock ``now_s``. Pure: no sockets, no clocks (wall times are arguments); the HIL adapter
(``autopilot.mavlink.hil``) or the in-process transport feeds it one exchange at a time.

* lockstep (default): ``now_s`` is the simulated time of the latest HIL_SENSOR. A control step
  runs when simulated time has advanced by >= one period (``1 / rate``) since the last step;
  otherwise the held command is sent again. Either way exactly one reply answers each
  HIL_SENSOR (:attr:`Autopilot.controls`). Simulated time going backwards (a simulator restart)
  resets the clock, the controller and the commander (disarm). Overruns = control periods
  skipped because simulated time jumped by >= 2 periods between steps. When the commander's
  state (armed, flight state, mode) changed since the last step, the next HIL_SENSOR runs a
  step at once, also at the same timestamp (time frozen while the ground station arms a paused
  simulator), without moving the step grid: the reply to that time_usec is then the new
  state's command, not the old one held for a period (the vehicle would fall on zero thrust
  for one period).
* wall clock (``lockstep=False``): the loop sets ``now_s`` from the wall clock and calls
  :meth:`Autopilot.step` on its deadlines; every HIL_SENSOR gets the held command at once.

Time sanity (HIL_SENSOR.time_usec, from the pinned simulator; see docs/architecture.md):
- a clock reset (above) only when the time goes back to below :data:`CLOCK_RESET_WINDOW_US`
  (1 s): a restarted simulator starts at 0;
- a time before the last accepted one but not near zero, a time more than
  :data:`MAX_TIME_JUMP_US` (1 s) after it (lockstep only: on the wall clock the simulator may
  run on without us), and any time >= :data:`MAX_TIME_USEC` (2^53 us, 285 years: beyond it
  seconds are no longer exact in a float) are dropped: :meth:`Autopilot.hil_sensor` returns
  'dropped', nothing else changes, and the state gets no reply; counted in ``stats``
  ('time_past', 'time_future');
- if the simulator sends nothing but such times (below MAX_TIME_USEC) for :data:`TIME_RESYNC_S`
  (2 s) of wall time, they are its real time (a simulator stepping on the wall clock while we
  were stopped, or restarted while we did not listen): accepted ('time_resyncs'), a clock reset
  when backwards.

State sanity: an exchange without a good state (HIL_SENSOR without pose, or a pose dropped by
the HIL adapter) flies on the last good state (its ``t_s`` moved to now) and tells the commander
the state is bad (health DEGRADED) until :data:`STATE_RECOVER_N` good states in a row have
come ('bad_states' counts them).

Battery: the simulator's reports (:meth:`Autopilot.on_battery`, a
:class:`~autopilot.vehicle.failsafes.BatteryReport`) are kept in :attr:`Autopilot.battery` for
telemetry (:meth:`Autopilot.fresh_battery`: none once the reports stop for
:data:`BATTERY_STALE_S` of autopilot time, e.g. SIM_BAT_ENABLE off) and checked by the battery
failsafe (``autopilot.vehicle.failsafes``): its texts go to the commander's events, its action
(land, or return where the commander has an RTL mode) to the commander as a mode request.

The reply follows the HIL contract (``sitl_common.hil``): rotor speeds [rad/s] with the
``FLAG_ROTOR_SPEEDS`` layout, or the ideal wrench; all zero while no control step flies.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from autopilot.estimation.estimator import Estimator
from autopilot.estimation.samples import imu_sample
from autopilot.laws.controllers.registry import CONTROLLER_NAMES
from autopilot.laws.flight_stack import build_flight_stack
from autopilot.laws.model import VehicleModel
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ActuatorCommand, OutputKind, VehicleState
from autopilot.ports import Sender, VehicleReport
from autopilot.vehicle.attitude_offboard import AttitudeFields, inner_target
from autopilot.vehicle.commander import Commander
from autopilot.vehicle.decisions import Decision, FlightState, Health, Level, Mode, Outcome
from autopilot.vehicle.failsafes import LAND, RTL, BatteryFailsafe, BatteryReport
from autopilot.vehicle.offboard import Setpoint
from sitl_common.hil import FLAG_IDEAL_WRENCH, FLAG_LOCKSTEP, FLAG_ROTOR_SPEEDS, N_CONTROLS
from sitl_common.params import ParamError, ParamStore

_ZERO_CONTROLS = (0.0,) * N_CONTROLS
CLOCK_RESET_WINDOW_US = 1_000_000  # a time back below this is a simulator restart
MAX_TIME_JUMP_US = 1_000_000  # lockstep: a time further ahead of the last accepted one is dropped
MAX_TIME_USEC = 1 << 53  # no simulated time reaches this (285 years); uint64 values above are dropped
TIME_RESYNC_S = 2.0  # wall time of nothing but out-of-range times before they are taken as the truth
STATE_RECOVER_N = 50  # good states in a row that end a DEGRADED state (0.2 s at 250 Hz)
BATTERY_STALE_S = 5.0  # autopilot time after the last battery report that it is still reported


class Autopilot:
    """Commander + flight stack + parameters + the autopilot clock (see the module docstring).

    Args:
        vehicle: the autopilot's :class:`VehicleModel` (or a vehicle file's contents).
        params: the :class:`ParamStore` (CTRL_TYPE selects the controller).
        rate_hz: control rate [Hz]; the period is the paper's dt.
        output_kind: 'motors' or 'ideal-wrench'.
        lockstep: simulated time drives the clock (True) or the wall clock does.
        params_file / save_file: for MAV_CMD_PREFLIGHT_STORAGE read (0) / write (1).
    """

    def __init__(
        self,
        vehicle,
        params: ParamStore,
        *,
        rate_hz: float = 250.0,
        output_kind: OutputKind | str = OutputKind.MOTORS,
        lockstep: bool = True,
        home_alt_amsl_m: float = 0.0,
        params_file: str | None = None,
        save_file: str | None = None,
        warm_up: bool = True,
    ):
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate must be a positive number of Hz, got {rate_hz}")
        self.vehicle = VehicleModel.of(vehicle)
        self.params = params
        self.rate_hz = float(rate_hz)
        self.period_s = 1.0 / self.rate_hz
        self.period_us = max(1, int(round(1e6 / self.rate_hz)))
        self.output_kind = OutputKind(output_kind)
        self.lockstep = bool(lockstep)
        self.params_file = params_file
        self.save_file = save_file
        self.commander = Commander(params, self.period_s, home_alt_amsl_m)
        self.stack = build_flight_stack(self.vehicle, params, None, self.output_kind, dt_s=self.period_s)
        self.state: VehicleState | None = None
        self.command: ActuatorCommand | None = None  # the last command while flying
        self.now_s = 0.0
        self.controls = _ZERO_CONTROLS  # the reply to the latest HIL_SENSOR (sitl_common.hil)
        self.stats = {
            "steps": 0, "overruns": 0, "held": 0, "control_errors": 0, "clock_resets": 0, "mode_steps": 0,
            "time_past": 0, "time_future": 0, "time_resyncs": 0, "bad_states": 0,
        }  # fmt: skip
        self._flying = False
        self._inner = False  # the last step flew an attitude/rate target (the inner loop alone)
        self._last_time_usec: int | None = None
        self._max_jump_us = MAX_TIME_JUMP_US if self.lockstep else MAX_TIME_USEC
        self._out_of_range_since: float | None = None  # wall time the current run of dropped times began
        self._good_states = STATE_RECOVER_N  # good states in a row
        self._last_step_usec: int | None = None
        self._step_mode: tuple | None = None  # the commander's (state, OFFBOARD shown) when the last step ran
        self.battery: BatteryReport | None = None  # the simulator's latest battery report
        self.battery_at_s = 0.0  # the autopilot time it came at
        self.battery_failsafe = BatteryFailsafe(params)
        # EST_TYPE 1: the controllers fly on the estimate, the truth is kept beside it (plots)
        self.estimator = Estimator(params, self.vehicle.gravity_m_s2, home_alt_amsl_m)
        self.truth: VehicleState | None = None
        self.estimating = False
        self._apply_est_type(force=True)
        if warm_up:
            self.warm_up()

    def warm_up(self) -> None:
        """Run every controller once on a dummy hover so that all kernels are compiled (numba)
        now: a compile inside the loop (first flight, or a CTRL_TYPE change) would stall
        lockstep for seconds. With numba's disk cache warm this takes well under a second."""
        st = VehicleState(0.0, np.zeros(3), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
        for name in CONTROLLER_NAMES:
            stack = build_flight_stack(self.vehicle, self.params, name, self.output_kind, dt_s=self.period_s)
            for traj in (
                Trajectory.hold(np.array([0.0, 0.0, -1.0])),
                Trajectory.from_arrays([0.0, 1.0], [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
            ):
                traj.sample(0.5)
                stack.update(st, traj)

    # ------------------------------------------------------------------ HIL
    @property
    def actuator_flags(self) -> int:
        """HIL_ACTUATOR_CONTROLS.flags: lockstep and the controls layout (sitl_common.hil)."""
        layout = FLAG_IDEAL_WRENCH if self.output_kind is OutputKind.IDEAL_WRENCH else FLAG_ROTOR_SPEEDS
        return (FLAG_LOCKSTEP if self.lockstep else 0) | layout

    def _mode_key(self) -> tuple:
        c = self.commander
        return (c.state, c.offboard_shown)

    def hil_sensor(
        self, time_usec: int, state: VehicleState | None, wall_s: float, specific_force=None, sensors=None
    ) -> str:
        """One HIL_SENSOR; returns 'step', 'held', 'reset' or 'dropped' (its time is not
        accepted, module docstring: nothing changed, send no reply). The reply is :attr:`controls`.

        ``state``: None when the exchange had no good state (fly on the last good one).
        ``specific_force``: the IMU's (xacc, yacc, zacc) [m/s^2, FRD], or None; the commander's
        land detector uses it. ``sensors``: the HIL adapter (``HilDecoder``: the exchange's raw
        HIL_SENSOR values and the HIL_GPS samples received), read only with EST_TYPE 1."""
        result = "held"
        last = self._last_time_usec
        if time_usec >= MAX_TIME_USEC or (last is not None and not last <= time_usec <= last + self._max_jump_us):
            result = self._check_time(time_usec, last, wall_s)
            if result == "dropped":
                return result
        elif self._out_of_range_since is not None:
            self._out_of_range_since = None
        self._last_time_usec = time_usec
        if self.estimating:
            state = self._estimate(time_usec, state, sensors)
        if specific_force is not None:
            fx, fy, fz = specific_force
            self.commander.on_imu(time_usec * 1e-6 if self.lockstep else self.now_s, fx, fy, fz)
        if not self.lockstep:
            if state is not None:
                self.state = dataclasses.replace(state, t_s=self.now_s)
                if self._good_states < STATE_RECOVER_N:
                    self._good_state()
            else:
                self._bad_state()
            return result
        self.now_s = time_usec * 1e-6
        if state is not None:
            self.state = state
            if self._good_states < STATE_RECOVER_N:
                self._good_state()
        else:
            self._bad_state()
        last = self._last_step_usec
        if last is None or time_usec - last >= self.period_us:
            if last is not None and time_usec - last >= 2 * self.period_us:
                self.stats["overruns"] += (time_usec - last) // self.period_us - 1
            self._last_step_usec = time_usec
            self.step(wall_s)
            return "step" if result == "held" else result
        if self._mode_key() != self._step_mode:
            # armed / mode changed since the last step (e.g. armed while time stood still): this
            # time_usec gets the new state's command now; the step grid stays where it was
            self.stats["mode_steps"] += 1
            self.step(wall_s)
            return "step" if result == "held" else result
        self.stats["held"] += 1
        return result

    def _estimate(self, time_usec: int, truth: VehicleState | None, sensors) -> VehicleState | None:
        """EST_TYPE 1: the truth is kept in :attr:`truth`; the estimator takes the checked IMU
        and GPS samples (bad ones were dropped by the HIL adapter / :func:`imu_sample`) and its
        estimate is the state (None before alignment: no state, as a HIL_SENSOR without pose)."""
        self.truth = truth
        t_s = time_usec * 1e-6
        est = self.estimator
        if sensors is not None:
            values = getattr(sensors, "sensor_values", None)
            sample = None if values is None else imu_sample(values)
            if sample is not None:
                est.on_imu(t_s, sample, at_rest=not self.commander.armed)
            for gps in sensors.pop_gps():
                est.on_gps(t_s, gps)
        return est.state(t_s)

    def estimator_blocker(self, now_s: float) -> str | None:
        """Arming: why the estimate may not be flown on yet (None: converged)."""
        return self.estimator.not_converged(now_s) if self.estimating else None

    def _apply_est_type(self, force: bool = False) -> None:
        """EST_TYPE into effect when it changed (a parameter reload with the same value keeps the
        running estimate); never while armed (a reload that would is refused and rolled back)."""
        on = int(self.params.get("EST_TYPE", 0)) == 1
        if on == self.estimating and not force:
            return
        if self.commander.armed:
            raise ValueError("EST_TYPE changes only when disarmed")
        self.estimating = on
        self.estimator.reset()
        self.truth = None
        self.commander.arm_blocker = self.estimator_blocker if self.estimating else None

    def _check_time(self, time_usec: int, last: int | None, wall_s: float) -> str:
        """A time outside the normal window: 'reset', 'held' (accepted) or 'dropped'."""
        if last is not None and time_usec < last and time_usec < CLOCK_RESET_WINDOW_US:
            self._out_of_range_since = None
            self.clock_reset(time_usec * 1e-6)
            return "reset"
        backwards = last is not None and time_usec < last
        self.stats["time_past" if backwards else "time_future"] += 1
        if time_usec >= MAX_TIME_USEC:
            return "dropped"
        since = self._out_of_range_since
        if since is None:
            self._out_of_range_since = wall_s
            return "dropped"
        if wall_s - since < TIME_RESYNC_S:
            return "dropped"
        self._out_of_range_since = None
        self.stats["time_resyncs"] += 1
        if backwards:
            self.clock_reset(time_usec * 1e-6)
            return "reset"
        self._last_step_usec = None  # a new step grid from here, no burst of overruns
        return "held"

    def _bad_state(self) -> None:
        """An exchange without a good state: fly on the last good one, moved to now."""
        self.stats["bad_states"] += 1
        self._good_states = 0
        st = self.state
        if st is not None and st.t_s != self.now_s:
            self.state = dataclasses.replace(st, t_s=self.now_s)
        if self.commander.state_ok:
            self.commander.set_state_ok(False)

    def _good_state(self) -> None:
        self._good_states += 1
        if self._good_states >= STATE_RECOVER_N and not self.commander.state_ok:
            self.commander.set_state_ok(True)

    def clock_reset(self, now_s: float) -> None:
        self.stats["clock_resets"] += 1
        self.now_s = now_s
        self._last_step_usec = None
        self.state = None
        self.estimator.reset()
        self.commander.on_clock_reset(now_s)
        self.stack.reset()
        self._flying = False
        self.command = None
        self.controls = _ZERO_CONTROLS

    # ------------------------------------------------------------------ control
    def step(self, wall_s: float) -> None:
        """One control period at :attr:`now_s`."""
        self.stats["steps"] += 1
        st = self.state
        traj = self.commander.update(self.now_s, wall_s, st)
        self._step_mode = self._mode_key()  # after update(): its own transitions count as seen
        if traj is None or st is None or not self.commander.armed:
            self._flying = False
            self.command = None
            self.controls = _ZERO_CONTROLS
            return
        attitude = self.commander.attitude_setpoint
        if not self._flying or self._inner != (attitude is not None):
            self.stack.reset()  # a new flight, or between path and inner loop: forget integrators, search points
            self._flying = True
            self._inner = attitude is not None
        try:
            if attitude is not None:
                m = self.stack.controller.model
                target = inner_target(attitude, self.params["MPC_THR_HOVER"], m.mass_kg, m.gravity_m_s2)
                cmd = self.stack.update_inner(st, target)
            else:
                cmd = self.stack.update(st, traj)
        except (ValueError, ArithmeticError) as exc:  # a law's bug must not stop the loop: keep the last command
            self.stats["control_errors"] += 1
            if self.stats["control_errors"] in (1, 10, 100, 1000):
                self.commander.events.append((Level.ERROR, f"control step failed: {exc}"[:120]))
            return
        self.command = cmd
        if cmd.motor_speeds_rad_s is not None:
            speeds = cmd.motor_speeds_rad_s.tolist()
            self.controls = tuple(speeds[:N_CONTROLS]) + _ZERO_CONTROLS[len(speeds) :]
        else:
            tau = cmd.torque_frd_nm
            self.controls = (float(cmd.thrust_n), float(tau[0]), float(tau[1]), float(tau[2])) + _ZERO_CONTROLS[4:]

    # ------------------------------------------------------------------ ports (autopilot.ports)
    # What the MAVLink services may ask: the commander's methods on this clock and latest state.
    def arm(self, wall_s: float, force: bool = False, sender: Sender | None = None) -> Decision:
        return self.commander.arm(self.now_s, wall_s, self.state, force, sender)

    def disarm(self, force: bool = False) -> Decision:
        return self.commander.disarm(self.now_s, self.state, force)

    def takeoff(self, altitude_m: float | None = None) -> Decision:
        return self.commander.takeoff(self.now_s, self.state, altitude_m)

    def land(self) -> Decision:
        return self.commander.land(self.now_s, self.state)

    def set_mode(self, wall_s: float, mode: Mode, sender: Sender | None = None) -> Decision:
        return self.commander.set_mode(self.now_s, wall_s, self.state, mode, sender)

    def rtl(self) -> Decision:
        return self.commander.rtl(self.now_s, self.state)

    def reposition(self, target_ned_m: Sequence[float], speed_m_s: float | None, yaw_rad: float | None) -> Decision:
        return self.commander.reposition(self.now_s, self.state, target_ned_m, speed_m_s, yaw_rad)

    def orbit(
        self,
        centre_ned_m: Sequence[float],
        radius_m: float | None,
        speed_m_s: float | None,
        yaw_behaviour: float | None,
    ) -> Decision:
        return self.commander.orbit(self.now_s, self.state, centre_ned_m, radius_m, speed_m_s, yaw_behaviour)

    def change_speed(self, speed_type: float | None, speed_m_s: float | None) -> Decision:
        return self.commander.change_speed(self.now_s, self.state, speed_type, speed_m_s)

    def on_setpoint(self, setpoint: Setpoint, wall_s: float, sender: Sender | None = None) -> Decision:
        return self.commander.on_setpoint(setpoint, self.now_s, wall_s, self.state, sender=sender)

    def on_attitude_target(self, fields: AttitudeFields, wall_s: float) -> Decision:
        return self.commander.on_attitude_target(fields, self.now_s, wall_s, self.state)

    def on_manual_control(self, x: int, y: int, z: int, r: int, wall_s: float) -> Decision:
        return self.commander.on_manual_control(x, y, z, r, wall_s)

    def on_peer_heartbeat(self, sender: Sender, wall_s: float) -> None:
        self.commander.on_peer_heartbeat(sender, wall_s)

    def on_gcs_heartbeat(self, wall_s: float) -> None:
        self.commander.on_gcs_heartbeat(wall_s)

    @property
    def home_ned_m(self) -> np.ndarray:
        return self.commander.home_ned_m

    @property
    def mission_current(self) -> int:
        return self.commander.mission_current

    @property
    def mission_size(self) -> int:
        return len(self.commander.mission_items)

    def set_mission(self, items: list) -> Decision:
        return self.commander.set_mission(items)

    def set_fence(self, items: list) -> Decision:
        return self.commander.set_fence(items)

    def set_rally(self, points_ned_m: list) -> Decision:
        return self.commander.set_rally(points_ned_m)

    def clear_mission(self) -> Decision:
        return self.commander.clear_mission(self.now_s)

    def start_mission(self) -> Decision:
        return self.commander.start_mission(self.now_s, self.state)

    def set_mission_current(self, seq: int) -> Decision:
        return self.commander.set_mission_current(self.now_s, self.state, seq)

    def pop_mission_events(self) -> list[tuple[str, int]]:
        c = self.commander
        events = c.mission_events
        if events:  # asked every loop iteration: no new list unless something happened
            c.mission_events = []
        return events

    @property
    def armed(self) -> bool:
        return self.commander.armed

    @property
    def flight_state(self) -> FlightState:
        return self.commander.state

    @property
    def offboard_shown(self) -> bool:
        return self.commander.offboard_shown

    @property
    def health(self) -> Health:
        return self.commander.health

    @property
    def mode_version(self) -> int:
        return self.commander.version

    def pop_events(self) -> list[tuple[Level, str]]:
        return self.commander.pop_events()

    def report(self) -> VehicleReport:
        c = self.commander
        return VehicleReport(
            self.state, self.command, c.trajectory, c.home_ned_m, c.armed, c.state, c.offboard_shown,
            c.landed_state, c.health, c.sim_ok and c.state_ok, self.vehicle.max_speed_rad_s,
            self.fresh_battery(), self.battery_failsafe.level,
            self.estimator.status(self.now_s) if self.estimating else None, c.orbit_status, c.fence_status,
        )  # fmt: skip

    # ------------------------------------------------------------------ battery
    def on_battery(self, report: BatteryReport, wall_s: float) -> None:
        """A battery report of the simulator: kept for telemetry, checked by the failsafe."""
        self.battery, self.battery_at_s = report, self.now_s
        cmd = self.commander
        for fs in self.battery_failsafe.check(report.remaining, cmd.flying):
            cmd.events.append((fs.level, fs.text))
            if fs.action is not None and cmd.state is not FlightState.LAND:
                self._battery_action(fs.action, wall_s)

    def fresh_battery(self) -> BatteryReport | None:
        """The latest battery report, unless older than BATTERY_STALE_S (or from before a clock reset)."""
        b = self.battery
        return b if b is not None and 0.0 <= self.now_s - self.battery_at_s <= BATTERY_STALE_S else None

    def _battery_action(self, action: str, wall_s: float) -> None:
        cmd = self.commander
        rtl = getattr(Mode, "RTL", None)  # the return mode, where the commander has one
        if action == RTL and rtl is not None and cmd.set_mode(self.now_s, wall_s, self.state, rtl).accepted:
            return
        if action in (RTL, LAND):
            cmd.land(self.now_s, self.state)

    # ------------------------------------------------------------------ parameters
    def set_param(self, name: str, value) -> str | None:
        """Validate, store and apply one parameter; None, or the reason it was rejected."""
        try:
            v = self.params.spec(name).validate(value)
        except ParamError as exc:
            return str(exc)
        old = self.params[name]
        if name == "CTRL_TYPE" and v != old and self.commander.flying:
            return "CTRL_TYPE changes only when not flying"
        if name == "EST_TYPE" and v != old and self.commander.armed:
            return "EST_TYPE changes only when disarmed"
        self.params.set(name, v)
        try:
            self._apply(name)
        except Exception as exc:
            self.params.set(name, old)
            self._apply(name)
            return str(exc)
        return None

    def _apply(self, name: str | None) -> None:
        """Push parameters into the controller: rebuild for CTRL_TYPE (or all), else configure()."""
        ctrl = self.stack.controller
        if name is None or name == "EST_TYPE":
            self._apply_est_type()
            if name is not None:
                return
        if name is None or name == "CTRL_TYPE":
            self.stack = build_flight_stack(self.vehicle, self.params, None, self.output_kind, dt_s=self.period_s)
            self._flying = False
        elif name == "CTRL_MASS":
            ctrl.model = dataclasses.replace(ctrl.model, mass_kg=float(self.params["CTRL_MASS"]))
            ctrl.configure(self.params)
        else:
            ctrl.configure(self.params)

    def storage(self, op: int) -> Decision:
        """MAV_CMD_PREFLIGHT_STORAGE: 0 = reload --params FILE, 1 = write --save-params FILE,
        2 = reset to defaults (0 and 2 only when not flying)."""
        if op == 1:
            if not self.save_file:
                return Decision(Outcome.DENIED, "no --save-params FILE given")
            try:
                self.params.save_yaml(self.save_file)
            except OSError as exc:
                return Decision(Outcome.FAILED, f"saving params failed: {exc}")
            return Decision(Outcome.ACCEPTED)
        if op in (0, 2):
            if self.commander.flying:
                return Decision(Outcome.TEMPORARILY_REJECTED, "parameter reload only when not flying")
            if op == 0 and not self.params_file:
                return Decision(Outcome.DENIED, "no --params FILE given")
            snapshot = dict(self.params)
            try:
                if op == 0:
                    assert self.params_file  # checked above
                    self.params.load_yaml(self.params_file)
                else:
                    self.params.update({n: self.params.spec(n).default for n in self.params})
                self._apply(None)
            except Exception as exc:
                self.params.update(snapshot)
                self._apply(None)
                return Decision(Outcome.FAILED, f"parameter load failed: {exc}"[:150])
            return Decision(Outcome.ACCEPTED)
        return Decision(Outcome.UNSUPPORTED, f"PREFLIGHT_STORAGE param1={op} unsupported")
