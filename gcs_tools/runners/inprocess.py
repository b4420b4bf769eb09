"""The in-process runner: the real simulator session and the real autopilot in one loop, joined
by an in-memory HIL transport instead of UDP.

One data path: exactly what runs through the processes (``sitl-sim`` + ``sitl-autopilot``),
minus the sockets. The simulator side is ``simulator.session`` (physics, the scenario's events
at their simulated time); the autopilot side is ``autopilot.core.Autopilot`` (commander, flight
stack, controller, allocation). Between them the transport passes the HIL messages' values,
rounded as the wire rounds them (``sitl_common.hil.roundtrip``) and converted by the same code
that both processes' links use (``simulator.hil_values``, ``autopilot.mavlink.hil``); the
framing is skipped, since encoding would dominate the run. The scenario is flown as the ground
station flies it: the upload of its x_d(t) quantised as SET_POSITION_TARGET_LOCAL_NED carries it
(``gcs_tools.runners.plan.ScenarioPlan``: the same samples and parameters the MAVLink runner
sends), OFFBOARD, arm, then time runs. So "the same answer both ways"
holds by construction; ``tests/e2e/test_same_answer.py`` keeps checking it.

The log has one row per control period: the state the autopilot received at t (the truth,
rounded as the HIL link rounds it), the command it computed from it, and the truth the simulator
publishes (tether tension, true mass). The run stops early (``diverged``) when the state is not
finite, |x| > 100 m, or the autopilot rejects the state.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import simulator.hil_values as hv
from autopilot.core import Autopilot
from autopilot.laws.controllers.registry import CONTROLLER_NAMES
from autopilot.laws.model import VehicleModel
from autopilot.mavlink.hil import HilDecoder
from autopilot.mavlink.modes import MAV_SEVERITY, base_mode
from autopilot.param_table import make_param_store
from autopilot.vehicle.decisions import Mode
from gcs_tools.log_to_runlog import is_failsafe_text
from gcs_tools.metrics import DIVERGENCE_RADIUS_M
from gcs_tools.run_log import RunLog, RunLogBuilder
from gcs_tools.runners.plan import ScenarioPlan, schedule_positions
from simulator.scenario import Scenario, load_scenario
from simulator.session import Session, create_session
from sitl_common.geodesy import DEFAULT_HOME
from sitl_common.hil import AUTOPILOT_COMPONENT_ID, SIM_COMPONENT_ID, actuator_reply, codecs, roundtrip
from sitl_common.hil_codec import FIELDS as HIL_FIELDS
from sitl_common.params import ParamError
from sitl_common.vehicle_config import DEFAULT_VEHICLE, VehicleConfig, load_vehicle

PROGRESS_EVERY_S = 1.0  # simulated seconds between progress calls


class RunError(ValueError):
    """The run could not be set up (bad rates, unknown controller, bad parameter, ...)."""


class InMemoryHil:
    """The HIL link without sockets: the same value tuples, rounded as on the wire."""

    def __init__(self, estimating: bool = False):
        sim, ap = codecs(1, SIM_COMPONENT_ID), codecs(1, AUTOPILOT_COMPONENT_ID)
        self.estimating = estimating  # HIL_GPS decoded (EST_TYPE 1), as the node does
        # ODOMETRY's fields after the twist never change: rounded once
        self._odom_head, rest = sim["ODOMETRY"].split("pose_covariance")
        self._odom_rest = rest.unpack(rest.pack(*hv.ODOMETRY_REST))
        self._sensor = sim["HIL_SENSOR"]
        self._gps = sim["HIL_GPS"]
        self._act = ap["HIL_ACTUATOR_CONTROLS"]
        self.decoder = HilDecoder()

    def state(self, meas) -> tuple:
        """Simulator -> autopilot: (time_usec, VehicleState | None, specific force | None).
        In the exchange's order on the wire: ODOMETRY, HIL_GPS (when a fix is due; decoded only
        when estimating, checked and queued by the decoder as the node's), HIL_SENSOR."""
        head = self._odom_head
        self.decoder.odometry(head.unpack(head.pack(*hv.odometry_head(meas))) + self._odom_rest)
        if self.estimating and meas.gps is not None:
            self.decoder.gps(SimpleNamespace(**dict(zip(HIL_FIELDS["HIL_GPS"], self.gps(meas)))))
        return self.decoder.sensor(roundtrip(self._sensor, hv.sensor_values(meas)))

    def gps(self, meas) -> tuple | None:
        """The exchange's HIL_GPS values as they arrive (None when no fix is due)."""
        return None if meas.gps is None else roundtrip(self._gps, hv.gps_values(meas.time_usec, meas.gps))

    def reply(self, time_usec: int, controls, flags: int, armed: bool):
        """Autopilot -> simulator: the HIL_ACTUATOR_CONTROLS record."""
        return actuator_reply(roundtrip(self._act, (time_usec, flags, *controls, base_mode(armed))))


def _check_rates(control_rate_hz: float, physics_rate_hz: float) -> None:
    for name, rate in (("control rate", control_rate_hz), ("physics rate", physics_rate_hz)):
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            raise RunError(f"{name} must be a positive number of Hz, got {rate!r}")
    ratio = physics_rate_hz / control_rate_hz
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(ratio, 1.0):
        raise RunError(
            f"physics rate {physics_rate_hz:g} Hz must be an integer multiple of the control "
            f"rate {control_rate_hz:g} Hz (ratio {ratio:g})"
        )


def prepare(scenario: Scenario, controller: str, control_rate_hz: float, physics_rate_hz: float,
            params: Mapping[str, float] | None, vehicle: VehicleConfig) -> tuple[Session, Autopilot]:  # fmt: skip
    """The simulator session at the scenario's start and the autopilot, disarmed, with the plan's
    parameters (:meth:`ScenarioPlan.autopilot_params`: CTRL_TYPE = ``controller``, ..., then
    ``params``) set as the ground station sets them."""
    try:
        values = ScenarioPlan(scenario).autopilot_params(controller, params)
        store = make_param_store({name: value for name, value, _ in values})
    except (ValueError, ParamError) as exc:
        raise RunError(str(exc)) from None
    try:
        ap = Autopilot(
            VehicleModel.from_config(vehicle), store, rate_hz=control_rate_hz, output_kind=scenario.actuator,
            warm_up=False, home_alt_amsl_m=DEFAULT_HOME[2],  # as sitl-autopilot's default --home
        )  # fmt: skip
    except ValueError as exc:
        raise RunError(f"cannot build the flight stack: {exc}") from None
    session = create_session(vehicle, scenario, rate_hz=control_rate_hz, physics_rate_hz=physics_rate_hz)
    return session, ap


def preroll(session: Session, ap: Autopilot, hil: InMemoryHil) -> None:
    """The held exchanges before the scenario's t = 0 (``preroll_s``; none without one), as
    through the processes: the vehicle held at rest, the sensors running, the autopilot disarmed
    and answering; the session pauses itself at the end."""
    flags = ap.actuator_flags
    while session.holding and not session.paused:
        t_us, state, acc = hil.state(session.measure())
        ap.hil_sensor(t_us, state, t_us * 1e-6, acc, hil.decoder)
        reply = hil.reply(t_us, ap.controls, flags, ap.commander.armed)
        session.apply_actuators(reply.controls, reply.layout)
        session.advance()


def take_off_into_scenario(session: Session, ap: Autopilot, hil: InMemoryHil, scenario: Scenario) -> None:
    """What the ground station does with time frozen at the scenario's start (after the
    pre-roll, if any): the first exchange (the autopilot learns the state), the upload of x_d(t)
    for t = 0 at that time, OFFBOARD, arm; then time runs."""
    ap.commander.set_sim_link(True)
    preroll(session, ap, hil)
    t0 = session.hold_end_s
    t_us, state, acc = hil.state(session.measure())
    ap.hil_sensor(t_us, state, t0, acc, hil.decoder)
    state = ap.state  # the truth, or the estimate with EST_TYPE 1 (what the autopilot believes)
    now = ap.now_s
    samples = ScenarioPlan(scenario).upload(t0_s=t0, now_s=now)  # the samples the MAVLink runner sends
    for decision in (
        ap.commander.upload(samples, now, state),
        ap.commander.set_mode(now, now, state, Mode.OFFBOARD),
        ap.commander.arm(now, now, state),
    ):
        if not decision.accepted:
            after = f" after a pre-roll of {t0:g} s" if t0 > 0 else ""
            raise RunError(f"the autopilot refused the flight{after}: {decision.reason}")
    ap.commander.pop_events()
    session.set_paused(False)  # the pre-roll's end paused it


def _log_estimate(log: RunLogBuilder, ap: Autopilot, truth) -> None:
    """The row just appended gets the estimate the autopilot flew on and its NEES."""
    est = ap.state
    i = len(log) - 1
    if est is None:
        return
    nees_pv, nees_att = ap.estimator.ekf.nees(truth.position_ned_m, truth.velocity_ned_m_s, truth.R)
    for name, value in (("est_position_ned_m", est.position_ned_m), ("est_velocity_ned_m_s", est.velocity_ned_m_s),
                        ("est_q_wxyz", est.q_wxyz), ("est_nees_pv", nees_pv), ("est_nees_att", nees_att)):  # fmt: skip
        log.column(name)[i] = value


def run_scenario(
    scenario: Scenario | str | Path,
    controller: str = "paper",
    control_rate_hz: float = 250.0,
    physics_rate_hz: float = 1000.0,
    params: Mapping[str, float] | None = None,
    progress: Callable[[float, float], None] | None = None,
    *,
    vehicle: VehicleConfig | str | Path | None = None,
    clock: Callable[[], float] | None = time.perf_counter,
) -> RunLog:
    """Fly ``scenario`` with ``controller`` in this process and return its :class:`RunLog`.

    Args:
        scenario: a :class:`Scenario`, or a name / path for :func:`load_scenario`.
        controller: one of :data:`autopilot.laws.controllers.registry.CONTROLLER_NAMES`.
        control_rate_hz: control (and exchange) rate [Hz]; the paper's dt is its period.
        physics_rate_hz: RK4 rate [Hz], an integer multiple of ``control_rate_hz``.
        params: autopilot parameter overrides (MAVLink names, e.g. ``{'PAP_KP': 2.0}``).
        progress: called as ``progress(t_s, duration_s)`` about once per simulated second.
        vehicle: the vehicle file (default ``config/vehicles/paper_quad.yaml``), for both sides.
        clock: wall clock for the realtime factor (None: not measured).

    Raises:
        RunError: bad rates, controller or parameters (nothing has run).
        sitl_common.vehicle_config.ConfigError: bad scenario or vehicle file.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if controller not in CONTROLLER_NAMES:
        raise RunError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLER_NAMES)}")
    _check_rates(control_rate_hz, physics_rate_hz)
    if vehicle is None or isinstance(vehicle, (str, Path)):
        vehicle = load_vehicle(DEFAULT_VEHICLE if vehicle is None else vehicle)
    session, ap = prepare(scenario, controller, control_rate_hz, physics_rate_hz, params, vehicle)
    hil = InMemoryHil(estimating=ap.estimating)
    take_off_into_scenario(session, ap, hil, scenario)
    t0_s = session.hold_end_s  # the scenario's t = 0 in simulated time (after the pre-roll)

    n_periods = int(round(scenario.duration_s * control_rate_hz))
    meta = {
        "scenario": scenario.name,
        "scenario_source": scenario.source,
        "controller": controller,
        "control_rate_hz": float(control_rate_hz),
        "physics_rate_hz": float(physics_rate_hz),
        "actuator": scenario.actuator,
        "duration_s": float(scenario.duration_s),
        "vehicle": vehicle.name,
        "params": {k: float(v) for k, v in (params or {}).items()},
        "source": "in-process",
    }
    if t0_s > 0:
        meta["preroll_s"] = t0_s
    n_motors = vehicle.airframe.n_motors
    if ap.estimating:
        meta["estimator"] = scenario.estimator
    log = RunLogBuilder(capacity=n_periods + 1, n_motors=n_motors, metadata=meta, estimator=ap.estimating)
    nan_motors = np.full(n_motors, np.nan)
    limit2 = DIVERGENCE_RADIUS_M**2
    flags = ap.actuator_flags

    diverged, why, t_div = False, None, None
    failsafes: list[list] = []  # [t [s], text]: failsafe events and CRITICAL ones (log_to_runlog.is_failsafe_text)
    last_said: list = []
    next_progress = PROGRESS_EVERY_S
    wall0 = clock() if clock is not None else None
    for i in range(n_periods + 1):
        meas = session.measure()
        t_us, state, acc = hil.state(meas)
        # after a pre-roll: the scenario's time as log_to_runlog computes it from the tlog (ms grid)
        t = t_us * 1e-6 if not t0_s else (t_us // 1000) * 1e-3 - t0_s
        if state is None:
            diverged, why, t_div = True, "non-finite state", t
            break
        x = state.position_ned_m
        if float(x @ x) > limit2:
            diverged, why, t_div = True, f"|x| > {DIVERGENCE_RADIUS_M:g} m", t
            break
        ap.hil_sensor(t_us, state, t_us * 1e-6, acc, hil.decoder)
        if ap.commander.events:  # what the autopilot said; its failsafes go on record
            said = ap.commander.pop_events()
            failsafes += [[t, text] for level, text in said if is_failsafe_text(MAV_SEVERITY[level], text)]
            last_said = said
        cmd = ap.command
        if cmd is None:
            diverged, why, t_div = True, "the autopilot stopped flying: " + "; ".join(t for _, t in last_said), t
            break
        c = cmd.control
        log.append(
            t_s=t, position_ned_m=x, velocity_ned_m_s=state.velocity_ned_m_s, q_wxyz=state.q_wxyz,
            omega_frd_rad_s=state.omega_frd_rad_s, x_ref_ned_m=c.x_ref_ned_m, v_desired_ned_m_s=c.v_desired_ned_m_s,
            t1_s=c.t1_s, att_err_rad=c.att_err_rad, thrust_n=cmd.thrust_n, torque_frd_nm=cmd.torque_frd_nm,
            motor_speeds_rad_s=cmd.motor_speeds_rad_s if cmd.motor_speeds_rad_s is not None else nan_motors,
            tether_tension_n=meas.tether_tension_n, mass_true_kg=meas.mass_kg,
        )  # fmt: skip
        if ap.estimating:  # the state above is the truth; the estimate beside it, with its consistency
            _log_estimate(log, ap, state)
        if i == n_periods:
            break  # the last row logs the state at t = duration; its command is never applied
        reply = hil.reply(t_us, ap.controls, flags, ap.commander.armed)
        session.apply_actuators(reply.controls, reply.layout)
        session.advance()
        if session.paused:  # the physics diverged (the session froze itself)
            diverged, why, t_div = True, "non-finite state", session.t_s - t0_s
            break
        if progress is not None and t >= next_progress:
            progress(t, scenario.duration_s)
            next_progress += PROGRESS_EVERY_S

    wall = (clock() - wall0) if clock is not None else None
    if len(log):
        log.set_column("x_desired_ned_m", schedule_positions(ScenarioPlan(scenario).trajectory, log.column("t_s")))
    sim_t = log.column("t_s")[-1] if len(log) else 0.0
    extra = {"diverged": diverged, "diverge_reason": why, "diverge_t_s": t_div}
    extra["injections"] = [[t_s - t0_s, what] for t_s, what in session.disturbances.injections]  # failures, on record
    extra["geofence_breaches"] = [[t_s - t0_s, why] for t_s, why in ap.commander.fence_breaches]
    extra["failsafes"] = failsafes
    if wall is not None:
        extra["wall_time_s"] = wall
        extra["realtime_factor"] = (sim_t / wall) if wall > 0 else None
    if progress is not None:
        progress(sim_t, scenario.duration_s)
    return log.build(**extra)
