"""The autopilot's fixed-rate loop: the only place in ``autopilot`` that reads the wall clock,
through an injected clock (:class:`SystemClock` in production: ``monotonic() -> s``,
``unix_us() -> us``).

:class:`Autopilot` glues the pure parts (commander, flight stack, parameters) and owns the
autopilot's clock ``now_s``:

* lockstep (default): ``now_s`` is the simulated time of the latest HIL_SENSOR. A control step
  runs when simulated time has advanced by >= one period (``1 / rate``) since the last step;
  otherwise the held command is sent again. Either way exactly one HIL_ACTUATOR_CONTROLS answers
  each HIL_SENSOR. Simulated time going backwards (a simulator restart) resets the clock, the
  controller and the commander (disarm). Overruns = control periods skipped because simulated
  time jumped by >= 2 periods between steps. When the commander's state (armed, flight state,
  mode) changed since the last step, the next HIL_SENSOR runs a step at once, also at the same
  timestamp (time frozen while the ground station arms a paused simulator), without moving the
  step grid: the reply to that time_usec is then the new state's command, not the old one held
  for a period (the vehicle would fall on zero thrust for one period and lag the in-process
  runner by it).
* wall clock (``lockstep=False``): ``now_s`` is wall time since start; steps run on wall
  deadlines with the latest state; every HIL_SENSOR gets the held command at once. Overruns =
  deadlines missed. A due deadline is served before pending datagrams (a simulator state that
  arrived just before it is used from the next step on; it no longer delays this one).

:class:`Runner` is the select loop around it: simulator datagrams first, then at most
``gcs_batch`` datagrams per ground link per iteration, telemetry on the autopilot clock,
wall-clock housekeeping (simulator-loss failsafe after COM_SIM_LOSS_T, datalink failsafes,
heartbeat while time stands still, tlog flush every second). It measures its own timing
(:class:`LoopTiming`: step period percentiles, missed deadlines, busy share), published once per
second and in the exit summary, and collects garbage itself (``simulator.loop.GcPacer``) where
a pause costs nothing: right after a step's command went out.
"""

from __future__ import annotations

import dataclasses
import math
import select
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from autopilot.commander import Commander, Decision, Result
from autopilot.flight_stack import build_flight_stack
from autopilot.params import ParamError, ParamStore
from autopilot.types import OutputKind, VehicleState
from simulator.loop import GcPacer

LOCKSTEP_FLAG = 1  # HIL_ACTUATOR_CONTROLS.flags bit 0 (PX4)
IDEAL_WRENCH_FLAG = 2  # bit 1, this project's ideal-wrench layout
ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED
TLOG_FLUSH_S = 1.0
LINK_CHECK_S = 0.02
SELECT_TIMEOUT_S = 0.01
GC_SLACK_S = 0.001  # wall-clock mode: collect garbage only when the next deadline is this far off


class SystemClock:
    """The production wall clock."""

    @staticmethod
    def monotonic() -> float:
        return time.monotonic()

    @staticmethod
    def unix_us() -> int:
        return time.time_ns() // 1000

    @staticmethod
    def local_time() -> time.struct_time:
        return time.localtime()


def tlog_path(log_dir: str | Path, instance: int, clock=SystemClock) -> Path:
    """``<log_dir>/<YYYY-mm-dd_HH-MM-SS>_i<N>.tlog``, with a numeric suffix if it exists."""
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S", clock.local_time())
    base = Path(log_dir) / f"{stamp}_i{instance}"
    path = base.with_suffix(".tlog")
    k = 1
    while path.exists():
        path = Path(f"{base}_{k}.tlog")
        k += 1
    return path


class Autopilot:
    """Commander + flight stack + parameters + the autopilot clock (see the module docstring).

    Args:
        vehicle: a :class:`simulator.vehicle_config.VehicleConfig` (the controller's geometry).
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
        self.vehicle = vehicle
        self.params = params
        self.rate_hz = float(rate_hz)
        self.period_s = 1.0 / self.rate_hz
        self.period_us = max(1, int(round(1e6 / self.rate_hz)))
        self.output_kind = OutputKind(output_kind)
        self.lockstep = bool(lockstep)
        self.params_file = params_file
        self.save_file = save_file
        self.commander = Commander(params, self.period_s, home_alt_amsl_m)
        self.stack = build_flight_stack(vehicle, params, None, self.output_kind, dt_s=self.period_s)
        self.state: VehicleState | None = None
        self.command = None  # the last ActuatorCommand while flying
        self.now_s = 0.0
        self.controls = [0.0] * 16
        self.stats = {"steps": 0, "overruns": 0, "held": 0, "control_errors": 0, "clock_resets": 0, "mode_steps": 0}
        self._flying = False
        self._last_time_usec: int | None = None
        self._last_step_usec: int | None = None
        self._step_mode = None  # the commander's (state, mode) when the last step ran
        self._max_speed = float(vehicle.motor.max_speed_rad_s)
        if warm_up:
            self.warm_up()

    def warm_up(self) -> None:
        """Run every controller once on a dummy hover so that all kernels are compiled (numba)
        now: a compile inside the loop (first flight, or a CTRL_TYPE change) would stall
        lockstep for seconds. With numba's disk cache warm this takes well under a second."""
        from autopilot.controllers.base import CONTROLLER_NAMES
        from autopilot.trajectory import Trajectory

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
    def actuator_mode(self) -> int:
        return self.commander.base_mode

    @property
    def actuator_flags(self) -> int:
        return (LOCKSTEP_FLAG if self.lockstep else 0) | (
            IDEAL_WRENCH_FLAG if self.output_kind is OutputKind.IDEAL_WRENCH else 0
        )

    def _mode_key(self) -> tuple:
        c = self.commander
        return (c.state, c.custom_mode)

    def hil_sensor(
        self, time_usec: int, state: VehicleState | None, wall_s: float, specific_force_frd_m_s2=None
    ) -> str:
        """One HIL_SENSOR; returns 'step', 'held' or 'reset'. The reply is :attr:`controls`.

        ``specific_force_frd_m_s2``: the IMU's (xacc, yacc, zacc) [m/s^2, FRD], or None; the
        commander's land detector uses it."""
        result = "held"
        if self._last_time_usec is not None and time_usec < self._last_time_usec:
            self.clock_reset(time_usec * 1e-6)
            result = "reset"
        self._last_time_usec = time_usec
        if specific_force_frd_m_s2 is not None:
            self.commander.on_imu(time_usec * 1e-6 if self.lockstep else self.now_s, specific_force_frd_m_s2)
        if not self.lockstep:
            if state is not None:
                self.state = dataclasses.replace(state, t_s=self.now_s)
            return result
        self.now_s = time_usec * 1e-6
        if state is not None:
            self.state = state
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

    def clock_reset(self, now_s: float) -> None:
        self.stats["clock_resets"] += 1
        self.now_s = now_s
        self._last_step_usec = None
        self.state = None
        self.commander.on_clock_reset(now_s)
        self.stack.reset()
        self._flying = False
        self.command = None
        self.controls = [0.0] * 16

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
            self.controls = [0.0] * 16
            return
        if not self._flying:
            self.stack.reset()  # a new flight: forget integrators and search points
            self._flying = True
        try:
            cmd = self.stack.update(st, traj)
        except ValueError as exc:  # a non-finite state: keep the last command, say why
            self.stats["control_errors"] += 1
            if self.stats["control_errors"] in (1, 10, 100, 1000):
                self.commander.events.append((3, f"control step failed: {exc}"[:120]))
            return
        self.command = cmd
        c = [0.0] * 16
        if cmd.motor_speeds_rad_s is not None and self.output_kind is OutputKind.MOTORS:
            m = self._max_speed
            for i, w in enumerate(cmd.motor_speeds_rad_s[:16].tolist()):
                u = w / m
                c[i] = 0.0 if u != u else (0.0 if u < 0.0 else 1.0 if u > 1.0 else u)
        else:
            c[0] = float(cmd.thrust_n)
            c[1], c[2], c[3] = (float(t) for t in cmd.torque_frd_nm)
        self.controls = c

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
                return Decision(Result.DENIED, "no --save-params FILE given")
            try:
                self.params.save_yaml(self.save_file)
            except OSError as exc:
                return Decision(Result.FAILED, f"saving params failed: {exc}")
            return Decision(Result.ACCEPTED)
        if op in (0, 2):
            if self.commander.flying:
                return Decision(Result.TEMPORARILY_REJECTED, "parameter reload only when not flying")
            if op == 0 and not self.params_file:
                return Decision(Result.DENIED, "no --params FILE given")
            snapshot = dict(self.params)
            try:
                if op == 0:
                    self.params.load_yaml(self.params_file)
                else:
                    self.params.update({n: self.params.spec(n).default for n in self.params})
                self._apply(None)
            except Exception as exc:
                self.params.update(snapshot)
                self._apply(None)
                return Decision(Result.FAILED, f"parameter load failed: {exc}"[:150])
            return Decision(Result.ACCEPTED)
        return Decision(Result.UNSUPPORTED, f"PREFLIGHT_STORAGE param1={op} unsupported")


class LoopTiming:
    """Wall-clock timing of the control steps: the step period [us] (time between the starts of
    consecutive control steps), missed deadlines, and the busy share of the wall time.

    :meth:`step` per control step and :meth:`busy` per handled exchange / step cost a list append
    and an add; :meth:`window` (once per REPORT_S) sorts the window's periods. The whole run's
    periods go into 1-us bins (up to HIST_US) for the exit summary, so memory stays constant.
    In wall-clock mode the period error |period - 1/rate| is the loop's jitter.
    """

    REPORT_S = 1.0
    HIST_US = 20000
    GAP_US = 1e6

    def __init__(self, period_s: float, start_s: float):
        self.period_us = period_s * 1e6
        self._last: float | None = None
        self._periods: list[float] = []
        self._window_start = start_s
        self._busy_s = 0.0
        self._missed = 0
        self._hist = [0] * (self.HIST_US + 1)
        self.max_us = 0.0
        self.steps = 0
        self.missed_total = 0
        self.latest: dict | None = None  # the last window's figures

    def step(self, wall_s: float) -> None:
        last = self._last
        self._last = wall_s
        if last is None:
            return
        us = (wall_s - last) * 1e6
        if us > self.GAP_US:  # time stood still (paused simulator, no simulator): not a period
            return
        self._periods.append(us)
        self.steps += 1
        self._hist[min(int(us), self.HIST_US)] += 1
        if us > self.max_us:
            self.max_us = us

    def busy(self, seconds: float) -> None:
        self._busy_s += seconds

    def missed(self, n: int) -> None:
        self._missed += n
        self.missed_total += n

    def window(self, wall_s: float) -> dict | None:
        """The figures of the window that ended, once per REPORT_S; else None. Keys: p50_us,
        p99_us, max_us, jit99_us (p99 of |period - 1/rate|), missed, load (busy share, 0-1)."""
        span = wall_s - self._window_start
        if span < self.REPORT_S:
            return None
        periods = sorted(self._periods)
        nominal = self.period_us
        errors = sorted(abs(p - nominal) for p in periods)
        out = {
            "p50_us": _quantile(periods, 0.5),
            "p99_us": _quantile(periods, 0.99),
            "max_us": periods[-1] if periods else math.nan,
            "jit99_us": _quantile(errors, 0.99),
            "missed": self._missed,
            "load": min(1.0, self._busy_s / span),
            "n": len(periods),
        }
        self._periods = []
        self._busy_s = 0.0
        self._missed = 0
        self._window_start = wall_s
        self.latest = out
        return out

    def summary(self) -> dict:
        """The whole run: p50/p99 [us] from the 1-us histogram, exact max, missed deadlines."""
        n = sum(self._hist)
        out = {
            "p50_us": math.nan,
            "p99_us": math.nan,
            "max_us": self.max_us if n else math.nan,
            "missed": self.missed_total,
            "n": n,
        }
        if n:
            marks = {"p50_us": 0.5 * (n - 1), "p99_us": 0.99 * (n - 1)}
            seen = 0
            for us, count in enumerate(self._hist):
                seen += count
                for key, mark in list(marks.items()):
                    if seen > mark:
                        out[key] = float(us)
                        del marks[key]
                if not marks:
                    break
        return out


def _quantile(sorted_values: list, q: float) -> float:
    if not sorted_values:
        return math.nan
    return sorted_values[min(len(sorted_values) - 1, int(round(q * (len(sorted_values) - 1))))]


class Runner:
    """The select loop (module docstring). ``stop()`` ends it within ~10 ms.

    Loop timing (:class:`LoopTiming`, :attr:`timing`) goes to the ground links once per second
    (``node.send_loop_timing``) and into ``SYS_STATUS.load``; garbage is collected by a
    :class:`simulator.loop.GcPacer` right after a step's command went out (a no-op unless the
    process switched the automatic collector off, see ``gc_after_startup``).
    """

    def __init__(
        self,
        autopilot: Autopilot,
        node,
        clock=SystemClock,
        *,
        gcs_batch: int = 8,
        stop: Callable[[], bool] = lambda: False,
    ):
        self.ap = autopilot
        self.node = node
        self.clock = clock
        self.gcs_batch = int(gcs_batch)
        self.stop = stop
        self.stop_requested = False
        self._last_hil_wall = -math.inf
        self._next_flush = 0.0
        self._next_link_check = 0.0
        self.timing = LoopTiming(autopilot.period_s, clock.monotonic())
        self._gc = GcPacer()

    def request_stop(self, *_args) -> None:
        self.stop_requested = True

    def run(self, duration_s: float | None = None) -> dict:
        ap, node, clock = self.ap, self.node, self.clock
        sim_sock = node.sim.sock
        socks = [sim_sock] + [lk.sock for lk in node.gcs_links]
        gcs_by_sock = {lk.sock: lk for lk in node.gcs_links}
        start = clock.monotonic()
        next_deadline = start
        node.send_heartbeat()
        while not (self.stop_requested or self.stop()):
            wall = clock.monotonic()
            if duration_s is not None and wall - start >= duration_s:
                break
            self._housekeeping(wall)
            timeout = SELECT_TIMEOUT_S
            if not ap.lockstep:
                timeout = min(timeout, max(0.0, next_deadline - wall))
            try:
                readable, _, _ = select.select(socks, [], [], timeout)
            except InterruptedError:
                continue
            if not ap.lockstep:
                # the deadline first: a simulator datagram that arrived just before it waits the
                # step's ~100 us instead of delaying the step (the pair's clocks drift through
                # each other's phase, which made every other period late by the handling time)
                next_deadline = self._wall_clock_step(start, next_deadline)
            if sim_sock in readable:
                self._service_sim()
            for s in readable:
                link = gcs_by_sock.get(s)
                if link is not None:
                    node.poll_gcs(self.gcs_batch, (link,))
        return ap.stats

    def _wall_clock_step(self, start: float, next_deadline: float) -> float:
        """Wall-clock mode: the control step when its deadline has come; returns the next one."""
        ap, node, clock = self.ap, self.node, self.clock
        wall = clock.monotonic()
        if wall < next_deadline:
            return next_deadline
        missed = int((wall - next_deadline) / ap.period_s)
        if missed:
            ap.stats["overruns"] += missed
            self.timing.missed(missed)
        next_deadline += (missed + 1) * ap.period_s
        ap.now_s = wall - start
        self.timing.step(wall)
        ap.step(wall)
        node.send_telemetry(ap.now_s)
        node.flush_events()
        done = clock.monotonic()
        self.timing.busy(done - wall)
        if next_deadline - done > GC_SLACK_S:  # never collect or report into the next deadline
            self._gc.maybe_collect(done)
            self._report_timing(done)
        return next_deadline

    def _report_timing(self, wall: float) -> None:
        report = self.timing.window(wall)
        if report is not None:
            self.ap.stats["load_permille"] = int(round(1000.0 * report["load"]))
            self.node.send_loop_timing(report, jitter=not self.ap.lockstep)

    def _service_sim(self) -> None:
        ap, node = self.ap, self.node
        clock = self.clock
        wall = clock.monotonic()
        exchanges = node.read_sim()
        if not exchanges:
            return
        self._last_hil_wall = wall
        if not ap.commander.sim_ok:
            ap.commander.set_sim_link(True)
        timing = self.timing
        for time_usec, state, specific_force in exchanges:
            result = ap.hil_sensor(time_usec, state, wall, specific_force)
            if ap.lockstep and result != "held":
                timing.step(wall)
            node.send_actuators(time_usec, ap.controls, ap.actuator_mode, ap.actuator_flags)
            if result == "reset":
                node.reset_streams(ap.now_s)
                node.statustext("simulator time went backwards: clock reset", throttle=False)
            if ap.lockstep:
                node.send_telemetry(ap.now_s)
        node.flush_events()
        done = clock.monotonic()
        timing.busy(done - wall)
        if ap.lockstep:
            self._gc.maybe_collect(done)  # the simulator is computing now: our pause costs nothing

    def _housekeeping(self, wall: float) -> None:
        ap, node = self.ap, self.node
        cmd = ap.commander
        if ap.lockstep:  # wall-clock mode reports right after a step, where the slack is
            self._report_timing(wall)
            if wall - self._last_hil_wall > 1.0:  # no simulator: nothing else would collect
                self._gc.maybe_collect(wall)
        if wall >= self._next_link_check:
            self._next_link_check = wall + LINK_CHECK_S
            if cmd.sim_ok and wall - self._last_hil_wall > float(ap.params["COM_SIM_LOSS_T"]):
                cmd.set_sim_link(False)
            cmd.check_links(ap.now_s, wall)
            node.housekeeping()
        if wall >= self._next_flush:
            self._next_flush = wall + TLOG_FLUSH_S
            if node.tlog is not None:
                node.tlog.flush()
