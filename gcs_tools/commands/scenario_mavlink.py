"""``sitl-gcs scenario NAME|FILE``: fly a scenario through the real processes over MAVLink.

Without ``--attach``: start ``sitl-sim --scenario FILE`` (paused at simulated time 0 before the
autopilot exists, see :mod:`gcs_tools.processes`) and ``sitl-autopilot`` as children with per-run
ports; set CTRL_TYPE (and ``--param`` overrides) by PARAM_SET; ask for LOCAL_POSITION_NED,
ATTITUDE_QUATERNION, POSITION_TARGET_LOCAL_NED, NAMED_VALUE_FLOAT and DEBUG_VECT at the control
rate; upload the scenario's x_d(t) ahead (stamped on the autopilot's clock, with velocity,
acceleration feed-forward and yaw); select OFFBOARD and arm (the autopilot arms straight into
OFFBOARD; the simulator applies the scenario's events itself at their exact simulated time);
let time run; stop the children when the simulator has run the scenario's duration; turn the
autopilot's .tlog into a RunLog and write the same report as the in-process runner
(``gcs_tools.report.write_report``) plus the ``.tlog``; ``metrics.json`` carries
``realtime_factor`` (simulated / wall seconds of the flight).

With ``--attach``: use the running processes at ``--connect URL``: pause the simulator, set its
SIM_* environment to the scenario's, schedule the scenario's events relative to the start, and
fly from the vehicle's current state (the initial state cannot be set over MAVLink); the log's
time axis starts at the upload's start. ``--all``: every scenario with every controller; with a
NAME|FILE, or ``--controller a,b,c`` / ``all``: that scenario with each (:mod:`gcs_tools.commands.scenario_compare`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TextIO

from autopilot.laws.controllers import plugins
from autopilot.laws.controllers.registry import CONTROLLER_NAMES
from gcs_tools.commands._common import (
    EXIT_FAILED,
    EXIT_OK,
    UsageError,
    add_connect,
    connect_url,
    guarded,
    load_signing_key,
    parse_params,
    positive_float,
)
from gcs_tools.link import PAUSER_COMPONENT, GcsLink, LinkError, mavlink2, open_autopilot
from gcs_tools.scenario_flight import SCENARIO_PARAMS, trajectory_samples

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


def _speed(text: str) -> str:
    if text.strip().lower() == "max":
        return "max"
    v = positive_float(text)
    return f"{v:g}"


def load(name: str, duration_s: float | None = None):
    from simulator.scenario import load_scenario

    scenario = load_scenario(name)
    if duration_s is not None:
        scenario = dataclasses.replace(
            scenario, duration_s=duration_s, events=tuple(e for e in scenario.events if e.t_s <= duration_s)
        )
    return scenario


def _set_environment(link: GcsLink, scenario) -> None:
    """--attach: the scenario's environment as SIM_* parameters (the tether last: it checks |x|)."""
    from simulator.sim_params import SIM_PARAM_NAMES, TETHER_CODES

    env = scenario.environment
    mu = env.drag if env.drag is not None else (0.0, 0.0)
    values = {"SIM_DRAG_MU1": mu[0], "SIM_DRAG_MU2": mu[1], "SIM_GROUND": 1 if env.ground else 0}
    values.update({f"SIM_WIND_{c}": float(w) for c, w in zip("NED", env.wind_ned_m_s)})
    values.update(scenario.sensors)  # its `sensors:` (none: the simulator's own stay)
    if env.tether is not None:
        values["SIM_TETHER_LEN"] = env.tether.length_m
        values["SIM_TETHER"] = TETHER_CODES[env.tether.model]
    else:
        values["SIM_TETHER"] = 0
    for name, value in values.items():
        assert name in SIM_PARAM_NAMES
        link.param_set(name, value, target=link.simulator, is_int=False)


def _schedule_events(link: GcsLink, scenario, t0_s: float) -> None:
    from simulator.sim_params import SIM_PARAM_NAMES, event_changes

    for ev in scenario.events:
        for name, value in event_changes(ev):
            link.schedule_sim_change(SIM_PARAM_NAMES.index(name), float(value), t0_s + ev.t_s)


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


def _preroll(link: GcsLink, scenario, rate_hz: float, procs, say) -> float:
    """Let the simulator run its pre-roll (the vehicle held, the sensors running, the autopilot
    disarmed) up to where it pauses itself; returns that time (the scenario's t = 0)."""
    from gcs_tools.commands._flight import autopilot_time_s

    end = preroll_end_s(scenario, rate_hz)
    say(f"pre-roll: {end:g} s held at the initial state, sensors running, for the estimator to converge")
    link.pause_simulator(False)
    deadline = time.monotonic() + 60.0 + 20.0 * end
    while True:
        try:
            if autopilot_time_s(link) >= end - 0.5e-3:
                return end
        except LinkError:  # busy (a JIT compile on a loaded machine): ask again until the deadline
            pass
        if procs is not None:
            procs.check_alive()
        if time.monotonic() > deadline:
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
) -> FlightResult:
    """The flight itself (see the module docstring); the caller owns ``link`` and ``procs``."""
    from autopilot.laws.controllers.registry import ctrl_type_of
    from gcs_tools.commands._flight import (
        autopilot_time_s,
        enter_offboard,
        heartbeat_state,
        request_high_rate,
        upload_trajectory,
    )
    from gcs_tools.estimator_match import estimator_params
    from gcs_tools.link import TlogSink
    from simulator.scenario import EST_TYPES

    say = progress or (lambda s: None)
    period = 1.0 / rate_hz
    if attach:
        link.pause_simulator(True)
        armed, mode = heartbeat_state(link)
        if armed:
            raise UsageError(f"--attach: the vehicle is armed ({mode}); land and disarm it first")
        say(
            "attached: flying from the vehicle's current state (the initial state is not settable over "
            "MAVLink); it is the scenario's start only if sitl-sim runs it with --scenario ... --paused"
        )
        link.tlog = TlogSink(work_dir / TLOG_NAME)
    link.param_set("CTRL_TYPE", ctrl_type_of(controller), is_int=True)
    if not attach:  # the baselines as published (gcs_tools.scenario_flight.SCENARIO_PARAMS)
        for name, value in SCENARIO_PARAMS.items():
            link.param_set(name, value, is_int=True)
    for name, value in estimator_params(scenario).items():  # before EST_TYPE: its reset reads them
        link.param_set(name, value)
    if attach or scenario.estimator != "truth":  # a fresh autopilot has EST_TYPE 0: no extra traffic
        link.param_set("EST_TYPE", EST_TYPES[scenario.estimator], is_int=True)
    for name, value in params.items():
        link.param_set(name, value)
    request_high_rate(link, rate_hz)
    t0 = 0.0
    if not attach and scenario.preroll_s > 0.0:
        t0 = _preroll(link, scenario, rate_hz, procs, say)
    now = autopilot_time_s(link)
    if attach:
        t0 = math.floor((now + 3 * period) * 1000.0) / 1000.0 + 0.001
        _set_environment(link, scenario)
        _schedule_events(link, scenario, t0)
    t, pos, vel, acc, yaw = trajectory_samples(scenario, scenario.duration_s + 1.0)
    say(f"uploading {len(t)} trajectory samples")
    n, first = upload_trajectory(link, t, pos, vel, acc, yaw, t0_s=t0, now_s=now)
    held = f" ({len(t) - n} at or before the autopilot's clock cannot be uploaded)" if n < len(t) else ""
    say(f"uploaded {n} of {len(t)} samples from t = {first:.3f} s{held}; entering OFFBOARD")
    try:
        enter_offboard(link)
    except LinkError as exc:
        if t0 > 0.0 and not attach:
            raise RunFailed(f"the autopilot refused the flight after a pre-roll of {t0:g} s: {exc}") from None
        raise
    from gcs_tools.commands._watch import VehicleWatch

    watch = VehicleWatch(link, "the flight")  # a failsafe disarm ends the run (as in process)
    link.skip_ids = set(_FLOOD_IDS)
    link.throttle_s = {mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.05}
    link.pause_simulator(False)
    wall0 = time.monotonic()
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
        wall = time.monotonic()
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
    wall_s = time.monotonic() - wall0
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
):
    """Fly one scenario through the processes; returns (RunLog, {what: path}) (paths empty
    without ``report_dir``). Children are always stopped before this returns or raises.
    ``signing_key_file``: MAVLink 2 signing with its key (the started autopilot gets it too).
    ``attach_sysid``: with ``attach_url``, the vehicle's system id (None: the only one heard)."""
    import tempfile

    from gcs_tools.log_to_runlog import tlog_to_runlog
    from gcs_tools.metrics import check_complete
    from gcs_tools.processes import SitlProcesses, start_paused
    from gcs_tools.report import write_report

    scenario = load(name_or_scenario) if isinstance(name_or_scenario, (str, Path)) else name_or_scenario
    try:  # a plugin's module:Class is installed here and given to the started autopilot
        plugin_arg, controller = (controller if ":" in controller else None), plugins.resolve(controller)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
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
                controller=plugin_arg,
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
            )
        except BaseException:
            if attach_url:  # fly() paused the simulator it attached to: never leave it so
                from gcs_tools.commands._flight import SimulatorPause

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


# --- the command -------------------------------------------------------------------------------


def add_mavlink_arguments(p: argparse.ArgumentParser) -> None:
    """Only the options the in-process ``scenario`` parser of ``gcs_tools.cli`` lacks."""
    p.add_argument(
        "--speed",
        type=_speed,
        default="max",
        metavar="X|max",
        help="MAVLink runs: simulator real-time factor cap (default max)",
    )
    p.add_argument(
        "--attach",
        action="store_true",
        help="MAVLink runs: use the processes already running at --connect instead of starting them",
    )
    add_connect(p)


def scenario_controllers(args) -> tuple[str, ...]:
    """The controllers a scenario run flies: ``--controller`` (a tuple), every one for ``--all``
    with a NAME|FILE (the one scenario with every controller), else paper."""
    if args.controller:
        return args.controller
    return CONTROLLER_NAMES if args.all and args.name else ("paper",)


def run(args, out: TextIO | None = None, err: TextIO | None = None) -> int:
    def body(out: TextIO, err: TextIO) -> int:
        if not args.all and not args.name:
            raise UsageError("give NAME|FILE or --all")
        controllers = scenario_controllers(args)
        if args.all and not args.name and args.report is None:
            raise UsageError("--all needs --report DIR")
        if len(controllers) > 1 and args.report is None:
            raise UsageError("several controllers (--all or --controller a,b,...) need --report DIR")
        if (args.all or len(controllers) > 1) and args.attach:
            raise UsageError("--all and several controllers start their own processes; they cannot --attach")
        params = parse_params(args.param)
        attach = connect_url(args) if args.attach else None

        def progress(label):
            def say(text):
                err.write(f"{label}: {text}\n")
                err.flush()

            return say

        if args.name and len(controllers) > 1:
            from gcs_tools.commands.scenario_compare import fly_controllers

            def fly(scenario, controller, sub, label):
                log, _ = run_one(
                    scenario, controller, report_dir=sub, rate_hz=args.rate, speed=args.speed, params=params,
                    plots=not args.no_plots, progress=progress(label),
                    signing_key_file=getattr(args, "signing_key", None),
                )  # fmt: skip
                return log

            scenario = load(args.name, args.duration)
            return fly_controllers(scenario, controllers, args.report, fly, out, err, plots=not args.no_plots)
        if not args.all:
            from gcs_tools.report import brief_lines

            scenario = load(args.name, args.duration)
            controller = controllers[0]
            log, paths = run_one(
                scenario,
                controller,
                report_dir=args.report,
                rate_hz=args.rate,
                speed=args.speed,
                params=params,
                attach_url=attach,
                plots=not args.no_plots,
                progress=progress(f"{scenario.name} / {controller}"),
                signing_key_file=getattr(args, "signing_key", None),
                attach_sysid=getattr(args, "sysid", None),
            )
            rtf = {"realtime_factor": log.metadata.get("realtime_factor")}
            out.writelines(line + "\n" for line in brief_lines(log, scenario, extra=rtf))
            if paths:
                out.write(f"report: {paths['summary']}\n")
                if not args.no_plots:
                    out.write(f"plots: {Path(paths['summary']).parent}\n")
                out.write(f"log: {paths['tlog']}\n")
            return EXIT_FAILED if log.diverged else EXIT_OK
        return _run_all(args, params, out, err, progress)

    return guarded("scenario", body, out, err)


def _run_all(args, params, out, err, progress) -> int:
    from gcs_tools.report import write_comparison

    root: Path = args.report
    controllers = args.controller or CONTROLLER_NAMES
    runs, failed = [], []
    t_all = time.perf_counter()
    total = len(ALL_SCENARIOS) * len(controllers)
    k = 0
    for name in ALL_SCENARIOS:
        scenario = load(name, args.duration)
        for controller in controllers:
            k += 1
            label = f"[{k}/{total}] {scenario.name} / {controller}"
            sub = root / scenario.name / controller
            t0 = time.perf_counter()
            try:
                log, _ = run_one(
                    scenario,
                    controller,
                    report_dir=sub,
                    rate_hz=args.rate,
                    speed=args.speed,
                    params=params,
                    plots=not args.no_plots,
                    progress=progress(label),
                    signing_key_file=getattr(args, "signing_key", None),
                )
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # one failed run must not lose the others' reports
                err.write(f"{label}: FAILED: {exc}\n")
                failed.append((scenario.name, controller, str(exc)))
                continue
            runs.append((scenario, controller, log, sub, time.perf_counter() - t0))
    paths = write_comparison(
        runs, root, failed=failed, plots=not args.no_plots, wall_time_s=time.perf_counter() - t_all
    )
    out.write(f"comparison: {paths['summary']}\n")
    return EXIT_FAILED if failed else EXIT_OK


__all__ = ["add_mavlink_arguments", "run", "run_one", "fly", "load", "ALL_SCENARIOS"]
