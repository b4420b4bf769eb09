"""The runner through the processes: a scenario flown by ``sitl-sim`` + ``sitl-autopilot`` over
MAVLink (``sitl-gcs scenario NAME``, ``sitl-gcs sweep --through-processes``).

:func:`run_one` without ``attach_url``: start ``sitl-sim --scenario FILE`` (paused at simulated
time 0 before the autopilot exists, see :mod:`gcs_tools.processes`) and ``sitl-autopilot`` as
children with per-run ports; set the plan's autopilot parameters
(:meth:`gcs_tools.runners.plan.ScenarioPlan.autopilot_params`, then ``params``) by PARAM_SET; ask
for LOCAL_POSITION_NED, ATTITUDE_QUATERNION, POSITION_TARGET_LOCAL_NED, NAMED_VALUE_FLOAT and
DEBUG_VECT at the control rate; upload the plan's x_d(t) (:meth:`ScenarioPlan.upload`: the same
samples the in-process runner hands the autopilot) as SET_POSITION_TARGET_LOCAL_NED; select
OFFBOARD and arm (the autopilot arms straight into OFFBOARD; the simulator applies the scenario's
events itself at their exact simulated time); let time run; stop the children when the simulator
has run the scenario's duration; turn the autopilot's .tlog into a RunLog and write the same
report as the in-process runner (``gcs_tools.report.write_report``) plus the ``.tlog``;
``metrics.json`` carries ``realtime_factor`` (simulated / wall seconds of the flight).

With ``attach_url``: use the running processes there: pause the simulator, set its SIM_*
environment to the plan's (:meth:`ScenarioPlan.sim_values`, the mapping the simulator starts a
run with, turbulence included), schedule the plan's events relative to the start (parameter
changes only: a gust or a failure cannot be scheduled over MAVLink, so such a scenario is refused
before anything is changed), and fly from the vehicle's current state (the initial state cannot
be set over MAVLink); the log's time axis starts at the upload's start.

Wall time (bounds on a hang, progress lines, the realtime factor) comes from ``clock``
(``time.monotonic`` by default); simulated time from the autopilot.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path

from autopilot.laws.controllers.registry import CONTROLLER_NAMES
from gcs_tools.link import PAUSER_COMPONENT, GcsLink, LinkError, mavlink2, open_autopilot
from gcs_tools.runners.plan import ScenarioPlan
from gcs_tools.usage import UsageError, load_signing_key

ALL_SCENARIOS = (
    "paper-1",
    "paper-1-free",
    "paper-2a",
    "paper-2b",
    "paper-2c",
    "paper-3",
    "paper-3-ideal",
    "circle-wind-mass",
    "hover-turbulence",  # issue 11: Dryden turbulence and a gust
    "circle-motor-degraded",  # issue 11: motor 1 at 70 % from 5 s
    "paper-2a-realistic",  # issue 11: paper-2a on the EKF with realistic sensors
    "circle-gps-loss",  # issue 11: the circle on the EKF, GPS off for 3 s
    "hover-motor-degraded",  # issue 19: hover, motor 1 at 60 % from 2 s
    "hover-com-offset",  # issue 19: hover, centre of mass 3 cm forward
    "figure8",  # issue 26: the lemniscate of Gerono
    "lissajous",  # issue 26: a 2 : 3 : 1 Lissajous curve in three dimensions
    "min-snap",  # issue 26: a minimum-snap polynomial through waypoints
)
PHYSICS_RATE_HZ = 1000.0  # sitl-sim's default, which run_one starts it with
PROGRESS_EVERY_S = 1.0  # wall seconds between progress lines
TLOG_NAME = "run.tlog"
# Skipped (not decoded) on the live link while flying: the run log comes from the .tlog.
_FLOOD_IDS = {
    mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    mavlink2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
    mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
    mavlink2.MAVLINK_MSG_ID_DEBUG_VECT,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT,
    mavlink2.MAVLINK_MSG_ID_ODOMETRY,
    mavlink2.MAVLINK_MSG_ID_HIL_STATE_QUATERNION,
    mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS,
}


def _vehicle_name(procs) -> str:
    """The simulated vehicle's name ('?' when attached to processes started elsewhere)."""
    if procs is None:
        return "?"
    from sitl_common.vehicle_config import DEFAULT_VEHICLE, load_vehicle

    return load_vehicle(procs.vehicle or DEFAULT_VEHICLE).name


class RunFailed(LinkError):
    """The flight could not be completed (a child died, the run timed out)."""


def load(name: str, duration_s: float | None = None):
    from simulator.scenario import load_scenario

    scenario = load_scenario(name)
    if duration_s is not None:
        scenario = dataclasses.replace(
            scenario, duration_s=duration_s, events=tuple(e for e in scenario.events if e.t_s <= duration_s)
        )
    return scenario


def _attach_events(plan: ScenarioPlan, t0_s: float) -> list[tuple[float, int, float]]:
    """The plan's events as (time [s], SIM_* index, value) for MAV_CMD_SCHEDULE_SIM_CHANGE;
    UsageError for a gust or a failure, which that command cannot carry."""
    from simulator.sim_params import SIM_PARAM_NAMES

    out = []
    for t_s, name, value in plan.sim_events(t0_s):
        if name not in SIM_PARAM_NAMES:
            raise UsageError(
                f"--attach: the scenario's {name.lstrip('@')} at t = {t_s - t0_s:g} s cannot be scheduled "
                "over MAVLink; fly it without --attach"
            )
        out.append((t_s, SIM_PARAM_NAMES.index(name), float(value)))
    return out


def _set_environment(link: GcsLink, plan: ScenarioPlan, events: list[tuple[float, int, float]]) -> None:
    """--attach: the plan's SIM_* environment (every parameter of it, turbulence included; the
    tether last), then its events."""
    for name, value in plan.sim_values().items():
        link.param_set(name, value, target=link.simulator, is_int=False)
    for t_s, index, value in events:
        link.schedule_sim_change(index, value, t_s)


@dataclasses.dataclass
class FlightResult:
    tlog: Path
    t0_s: float  # autopilot time of x_d(0)
    wall_s: float  # wall time of the flight (unpause -> end)
    sim_s: float  # simulated time flown
    first_upload_s: float

    @property
    def realtime_factor(self) -> float | None:
        return self.sim_s / self.wall_s if self.wall_s > 0 else None


def preroll_end_s(scenario, rate_hz: float) -> float:
    """Simulated time of the scenario's t = 0 when sitl-sim runs it (after its pre-roll)."""
    from simulator.session import hold_end_step

    steps = int(round(PHYSICS_RATE_HZ / rate_hz))
    return hold_end_step(scenario.preroll_s, PHYSICS_RATE_HZ, steps) / PHYSICS_RATE_HZ


def _preroll(link: GcsLink, scenario, rate_hz: float, procs, say, clock: Callable[[], float]) -> float:
    """Let the simulator run its pre-roll (the vehicle held, the sensors running, the autopilot
    disarmed) up to where it pauses itself; returns that time (the scenario's t = 0)."""
    from gcs_tools.link.flight import autopilot_time_s

    end = preroll_end_s(scenario, rate_hz)
    say(f"pre-roll: {end:g} s held at the initial state, sensors running, for the estimator to converge")
    link.pause_simulator(False)
    deadline = clock() + 60.0 + 20.0 * end
    while True:
        try:
            if autopilot_time_s(link) >= end - 0.5e-3:
                return end
        except LinkError:  # busy (a JIT compile on a loaded machine): ask again until the deadline
            pass
        if procs is not None:
            procs.check_alive()
        if clock() > deadline:
            raise RunFailed(f"the pre-roll did not reach t = {end:g} s within {60.0 + 20.0 * end:g} s wall")
        link.pump(0.05)


def fly(
    link: GcsLink,
    scenario,
    controller: str,
    *,
    rate_hz: float,
    params: Mapping[str, float],
    work_dir: Path,
    procs=None,
    attach: bool = False,
    wall_timeout_s: float | None = None,
    progress: Callable[[str], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> FlightResult:
    """The flight itself (see the module docstring); the caller owns ``link`` and ``procs``.
    ``clock``: wall time [s] for the bounds, the progress lines and the realtime factor."""
    from gcs_tools.link import TlogSink
    from gcs_tools.link.flight import (
        autopilot_time_s,
        enter_offboard,
        heartbeat_state,
        request_high_rate,
        upload_trajectory,
    )

    say = progress or (lambda s: None)
    period = 1.0 / rate_hz
    plan = ScenarioPlan(scenario)
    if attach:
        events = _attach_events(plan, 0.0)  # refused before anything changes: a gust, a failure
        link.pause_simulator(True)
        armed, mode = heartbeat_state(link)
        if armed:
            raise UsageError(f"--attach: the vehicle is armed ({mode}); land and disarm it first")
        say(
            "attached: flying from the vehicle's current state (the initial state is not settable over "
            "MAVLink); it is the scenario's start only if sitl-sim runs it with --scenario ... --paused"
        )
        link.tlog = TlogSink(work_dir / TLOG_NAME)
    for name, value, is_int in plan.autopilot_params(controller, params, fresh=not attach):
        link.param_set(name, value, is_int=is_int)
    request_high_rate(link, rate_hz)
    t0 = 0.0
    if not attach and scenario.preroll_s > 0.0:
        t0 = _preroll(link, scenario, rate_hz, procs, say, clock)
    now = autopilot_time_s(link)
    if attach:
        t0 = math.floor((now + 3 * period) * 1000.0) / 1000.0 + 0.001
        _set_environment(link, plan, [(t_s + t0, index, value) for t_s, index, value in events])
    try:
        samples = plan.upload(t0_s=t0, now_s=now)
    except ValueError as exc:
        raise RunFailed(str(exc)) from None
    say(f"uploading {len(samples.time_boot_ms)} trajectory samples")
    n, first = upload_trajectory(link, samples)
    say(f"uploaded {n} samples from t = {first:.3f} s; entering OFFBOARD")
    try:
        enter_offboard(link)
    except LinkError as exc:
        if t0 > 0.0 and not attach:
            raise RunFailed(f"the autopilot refused the flight after a pre-roll of {t0:g} s: {exc}") from None
        raise
    from gcs_tools.link.watch import VehicleWatch

    watch = VehicleWatch(link, "the flight")  # a failsafe disarm ends the run (as in process)
    link.skip_ids = set(_FLOOD_IDS)
    link.throttle_s = {mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.05}
    link.pause_simulator(False)
    wall0 = clock()
    end_t = t0 + scenario.duration_s
    last_t = now
    next_report = wall0 + PROGRESS_EVERY_S
    if wall_timeout_s is None:
        wall_timeout_s = 120.0 + 20.0 * scenario.duration_s
    while True:
        link.pump(0.02)
        lp = link.get("LOCAL_POSITION_NED", link.autopilot)
        if lp is not None:
            last_t = max(last_t, lp.time_boot_ms * 1e-3)
            far = math.sqrt(lp.x**2 + lp.y**2 + lp.z**2)
            # on the EKF this is the estimate, not the vehicle: the run log judges the truth (as in process)
            if scenario.estimator == "truth" and (not math.isfinite(far) or far > 100.0):
                say(f"t = {last_t:.2f} s: diverged (|x| = {far:.3g} m), stopping")
                break
        if watch.armed() is False and last_t < end_t:
            raise RunFailed(f"t = {last_t - t0:.2f} s: the autopilot stopped flying: {watch.texts(4)}")
        wall = clock()
        if procs is not None:
            if procs.sim is not None and procs.sim.poll() is not None:
                break  # the simulator ran its --duration
            if last_t >= end_t:
                # the simulator exits right after --duration; do not wait for its teardown
                if procs.wait_sim_exit(3.0) is None:
                    procs.check_alive()
                break
            procs.check_alive()
        elif last_t >= end_t + 2 * period:
            break
        if wall > next_report:
            next_report = wall + PROGRESS_EVERY_S
            rtf = (last_t - now) / (wall - wall0) if wall > wall0 else 0.0
            speed = math.sqrt(lp.vx**2 + lp.vy**2 + lp.vz**2) if lp is not None else float("nan")
            say(
                f"t = {last_t - t0:6.2f} / {scenario.duration_s:g} s  speed {speed:5.2f} m/s  "
                f"x = [{lp.x:+.2f} {lp.y:+.2f} {lp.z:+.2f}]  {rtf:.1f}x real time"
                if lp is not None
                else f"t = {last_t - t0:.2f} s"
            )
        if wall - wall0 > wall_timeout_s:
            raise RunFailed(
                f"the flight did not finish within {wall_timeout_s:g} s wall (simulated time "
                f"{last_t:.2f} s of {end_t:.2f} s)"
            )
    wall_s = clock() - wall0
    sim_s = min(last_t, end_t) - now
    if procs is not None:
        sim_s = max(sim_s, end_t - now)  # it exits exactly after --duration
    return FlightResult(tlog=work_dir / TLOG_NAME, t0_s=t0, wall_s=wall_s, sim_s=sim_s, first_upload_s=first)


def run_one(
    name_or_scenario,
    controller: str = "paper",
    *,
    report_dir: Path | None,
    rate_hz: float = 250.0,
    speed: str | None = "max",
    params: Mapping[str, float] | None = None,
    attach_url: str | None = None,
    plots: bool = True,
    progress: Callable[[str], None] | None = None,
    signing_key_file: str | None = None,
    attach_sysid: int | None = None,
    clock: Callable[[], float] = time.monotonic,
):
    """Fly one scenario through the processes; returns (RunLog, {what: path}) (paths empty
    without ``report_dir``). Children are always stopped before this returns or raises.
    ``signing_key_file``: MAVLink 2 signing with its key (the started autopilot gets it too).
    ``attach_sysid``: with ``attach_url``, the vehicle's system id (None: the only one heard).
    ``clock``: wall time [s] (:func:`fly`)."""
    import tempfile

    from gcs_tools.log_to_runlog import tlog_to_runlog
    from gcs_tools.metrics import check_complete
    from gcs_tools.processes import SitlProcesses, start_paused
    from gcs_tools.report import write_report

    scenario = load(name_or_scenario) if isinstance(name_or_scenario, (str, Path)) else name_or_scenario
    if controller not in CONTROLLER_NAMES:
        raise UsageError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLER_NAMES)}")
    params = dict(params or {})
    tmp = None
    if report_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix="sitl-gcs-")
        work = Path(tmp.name)
    else:
        work = Path(report_dir)
        work.mkdir(parents=True, exist_ok=True)
    procs = None
    try:
        key = load_signing_key(signing_key_file)
        if attach_url:
            link = open_autopilot(attach_url, signing_key=key, component=PAUSER_COMPONENT, sysid=attach_sysid)  # pauses
        else:
            rate_ratio = 1000.0 / rate_hz
            if abs(rate_ratio - round(rate_ratio)) > 1e-9 or round(rate_ratio) < 1:
                raise UsageError(f"--rate {rate_hz:g}: the physics rate 1000 Hz must be an integer multiple of it")
            procs = SitlProcesses(
                work / "processes",
                scenario=scenario.source,
                rate_hz=rate_hz,
                speed=speed,
                output=scenario.actuator,
                truth_rate_hz=rate_hz,
                sim_duration_s=preroll_end_s(scenario, rate_hz) + scenario.duration_s + 2.5 / rate_hz,
                extra_autopilot_args=() if signing_key_file is None else ("--signing-key", str(signing_key_file)),
            )
            link = start_paused(procs, progress=progress, signing_key=key)
        try:
            result = fly(
                link,
                scenario,
                controller,
                rate_hz=rate_hz,
                params=params,
                work_dir=work,
                procs=procs,
                attach=bool(attach_url),
                progress=progress,
                clock=clock,
            )
        except BaseException:
            if attach_url:  # fly() paused the simulator it attached to: never leave it so
                from gcs_tools.link.flight import SimulatorPause

                pause = SimulatorPause(link, progress)
                pause.paused = True
                pause.__exit__()
            raise
        finally:
            link.close()
        if procs is not None:
            procs.stop()
            tlogs = procs.tlogs()
            if not tlogs:
                raise RunFailed(f"the autopilot wrote no .tlog in {procs.log_dir}")
            shutil.move(str(tlogs[-1]), str(result.tlog))
        meta = {
            "controller": controller,
            "control_rate_hz": rate_hz,
            "physics_rate_hz": 1000.0,
            "vehicle": _vehicle_name(procs),
            "params": params,
            "realtime_factor": result.realtime_factor,
            "wall_time_s": result.wall_s,
            "source": "mavlink-processes" if procs is not None else "mavlink-attach",
            "tlog": TLOG_NAME,
            "speed": speed,
            "first_upload_t_s": result.first_upload_s,
        }
        log = tlog_to_runlog(
            result.tlog,
            scenario,
            control_rate_hz=rate_hz,
            metadata=meta,
            t_end_s=result.t0_s + scenario.duration_s,
            t_offset_s=result.t0_s,
        )
        check_complete(log, scenario)  # a truncated log is a failed run, never metrics
        paths: dict = {}
        if report_dir is not None:
            paths = write_report(log, scenario, work, plots=plots)
            paths["tlog"] = result.tlog
        return log, paths
    finally:
        if procs is not None:
            procs.stop()
        if tmp is not None:
            tmp.cleanup()


__all__ = ["ALL_SCENARIOS", "FlightResult", "RunFailed", "fly", "load", "preroll_end_s", "run_one"]
