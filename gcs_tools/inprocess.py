"""The in-process runner: the plant and the flight stack in one loop, no UDP, no processes.

Per control period (``1 / control_rate_hz``) the flight stack sees the plant's true state and
returns a command, which is held (zero-order hold) over ``physics_rate_hz / control_rate_hz``
physics steps. Scenario events are applied between physics steps, at the first physics step
boundary at or after their time (exactly at it when the time is a multiple of the physics step).

The same pure code runs in the processes (``sitl-sim`` + ``sitl-autopilot``), so both give the
same numbers up to the link's quantisation; the report is a function of the :class:`RunLog`.

Choices where the scenario is silent:
- the rotors start at the speeds of the first command (as if they had been spinning), so a motor
  lag does not add a spin-up transient the paper does not have; the controller is then reset so
  that its first logged step is at t = 0 like every other;
- the run stops early (``diverged``) when the state is not finite, |x| > 100 m, or the controller
  rejects the state.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from autopilot.controllers.base import CONTROLLER_NAMES
from autopilot.flight_stack import build_flight_stack
from autopilot.params import ParamStore
from autopilot.trajectory import Trajectory
from autopilot.types import OutputKind, VehicleState
from gcs_tools.metrics import DIVERGENCE_RADIUS_M
from gcs_tools.run_log import RunLog, RunLogBuilder
from simulator.physics.plant import Plant
from simulator.scenario import Scenario, load_scenario
from simulator.vehicle_config import DEFAULT_VEHICLE, VehicleConfig, load_vehicle

PROGRESS_EVERY_S = 1.0  # simulated seconds between progress calls


class RunError(ValueError):
    """The run could not be set up (bad rates, unknown controller, bad parameter, ...)."""


def build_trajectory(scenario: Scenario) -> Trajectory:
    """The scenario's x_d(t): a circle over [0, duration] (eq. (29)/(30)) or a hold point (eq. (32))."""
    spec = scenario.trajectory
    if spec.type == "circle":
        return Trajectory.circle(
            spec.radius_m, spec.omega_rad_s, spec.center_ned_m, duration_s=scenario.duration_s, yaw_rad=spec.yaw_rad
        )
    return Trajectory.hold(spec.position_ned_m, yaw_rad=spec.yaw_rad)


def schedule_positions(trajectory: Trajectory, t_s: np.ndarray) -> np.ndarray:
    """x_d(t) [m] at each time (linear between samples, clamped at the ends, as ``sample``)."""
    tt, pos = trajectory.t_s, trajectory.position_ned_m
    if len(tt) == 1:
        return np.repeat(pos[:1], len(t_s), axis=0)
    return np.column_stack([np.interp(t_s, tt, pos[:, k]) for k in range(3)])


def configure_plant(plant: Plant, scenario: Scenario) -> None:
    """Environment, actuator and initial state of ``scenario`` on ``plant``."""
    env = scenario.environment
    plant.set_actuator(scenario.actuator)
    plant.set_drag(*(env.drag if env.drag is not None else (0.0, 0.0)))
    plant.set_wind(env.wind_ned_m_s)
    plant.set_ground(bool(env.ground), 0.0)
    plant.set_tether("off")  # before reset: the start point is checked against the tether sphere
    init = scenario.initial
    plant.reset(init.position_ned_m, init.velocity_ned_m_s, init.q_wxyz, init.omega_frd_rad_s)
    if env.tether is not None:
        plant.set_tether(env.tether.model, env.tether.length_m)


def apply_event(plant: Plant, event) -> None:
    """The changes of one :class:`simulator.scenario.Event` (None fields stay unchanged)."""
    if event.mass_kg is not None:
        plant.set_mass(event.mass_kg)  # inertia unchanged: the scenario gives only the mass
    if event.drag is not None:
        plant.set_drag(*event.drag)
    if event.wind_ned_m_s is not None:
        plant.set_wind(event.wind_ned_m_s)
    if event.tether is not None:
        if event.tether == "off":
            plant.set_tether("off")
        else:
            plant.set_tether(event.tether.model, event.tether.length_m)


def apply_due_events(plant, step_index: int, events, ev_i: int) -> int:
    """Apply the events ``events[ev_i:]`` whose physics step index is <= ``step_index``."""
    while ev_i < len(events) and events[ev_i][0] <= step_index:
        apply_event(plant, events[ev_i][1])
        ev_i += 1
    return ev_i


def advance(plant, step_index: int, n_steps: int, events, ev_i: int) -> int:
    """Step ``plant`` from physics step ``step_index`` by ``n_steps``, applying the events due
    strictly inside the interval at their own step boundary (the command stays held).

    ``events`` is a list of ``(physics step index, Event)`` sorted by index; returns the index of
    the first event not yet applied. Events due at the end boundary are left for the next call.
    """
    end = step_index + n_steps
    while ev_i < len(events) and events[ev_i][0] < end:
        k = events[ev_i][0]
        if k > step_index:
            plant.step(k - step_index)
            step_index = k
        apply_event(plant, events[ev_i][1])
        ev_i += 1
    if end > step_index:
        plant.step(end - step_index)
    return ev_i


def _check_rates(control_rate_hz: float, physics_rate_hz: float) -> int:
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
    return n


def make_params(params: Mapping[str, float] | None) -> ParamStore:
    """The declared defaults with ``params`` overrides; a bad name/value raises :class:`RunError`."""
    try:
        return ParamStore(values=dict(params or {}))
    except ValueError as exc:
        raise RunError(str(exc)) from None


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
        controller: one of :data:`autopilot.controllers.base.CONTROLLER_NAMES`.
        control_rate_hz: flight-stack rate [Hz]; the paper's dt is its period.
        physics_rate_hz: RK4 rate [Hz], an integer multiple of ``control_rate_hz``.
        params: parameter overrides (MAVLink names, e.g. ``{'PAP_KP': 2.0}``).
        progress: called as ``progress(t_s, duration_s)`` about once per simulated second.
        vehicle: the vehicle (default ``config/vehicles/paper_quad.yaml``).
        clock: wall clock for the realtime factor (None: not measured).

    Raises:
        RunError: bad rates, controller or parameters (nothing has run).
        simulator.vehicle_config.ConfigError: bad scenario or vehicle file.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if controller not in CONTROLLER_NAMES:
        raise RunError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLER_NAMES)}")
    steps_per_period = _check_rates(control_rate_hz, physics_rate_hz)
    if vehicle is None or isinstance(vehicle, (str, Path)):
        vehicle = load_vehicle(DEFAULT_VEHICLE if vehicle is None else vehicle)
    store = make_params(params)
    dt_ctrl = 1.0 / control_rate_hz
    output_kind = OutputKind(scenario.actuator)
    try:
        stack = build_flight_stack(vehicle, store, controller_name=controller, output_kind=output_kind, dt_s=dt_ctrl)
    except ValueError as exc:
        raise RunError(f"cannot build the flight stack: {exc}") from None
    trajectory = build_trajectory(scenario)

    plant = Plant(vehicle, rate_hz=physics_rate_hz)
    configure_plant(plant, scenario)
    n_periods = int(round(scenario.duration_s * control_rate_hz))
    # Physics step index of each event (first boundary at or after its time).
    events = [(max(0, math.ceil(ev.t_s * physics_rate_hz - 1e-6)), ev) for ev in scenario.events]
    ev_i = apply_due_events(plant, 0, events, 0)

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
    log = RunLogBuilder(capacity=n_periods + 1, n_motors=plant.n_motors, metadata=meta)
    motors = output_kind is OutputKind.MOTORS
    nan_motors = np.full(plant.n_motors, np.nan)
    limit2 = DIVERGENCE_RADIUS_M**2

    # Rotors start at the first command's speeds (see the module docstring).
    s = plant.state
    first = stack.update(
        VehicleState(s.t_s, s.position_ned_m, s.velocity_ned_m_s, s.q_wxyz, s.omega_frd_rad_s), trajectory
    )
    if motors:
        plant.reset(
            s.position_ned_m,
            s.velocity_ned_m_s,
            s.q_wxyz,
            s.omega_frd_rad_s,
            motor_speeds_rad_s=first.motor_speeds_rad_s,
        )
    stack.reset()

    diverged, why, t_div = False, None, None
    next_progress = PROGRESS_EVERY_S
    wall0 = clock() if clock is not None else None
    step_index = 0
    for i in range(n_periods + 1):
        ev_i = apply_due_events(plant, step_index, events, ev_i)
        s = plant.state
        t = s.t_s
        x = s.position_ned_m
        q = s.q_wxyz
        if not (math.isfinite(x[0] + x[1] + x[2]) and math.isfinite(q[0] + q[1] + q[2] + q[3])):
            diverged, why, t_div = True, "non-finite state", t
            break
        if x[0] * x[0] + x[1] * x[1] + x[2] * x[2] > limit2:
            diverged, why, t_div = True, f"|x| > {DIVERGENCE_RADIUS_M:g} m", t
            break
        try:
            cmd = stack.update(VehicleState(t, x, s.velocity_ned_m_s, q, s.omega_frd_rad_s), trajectory)
        except ValueError as exc:
            diverged, why, t_div = True, f"controller rejected the state: {exc}", t
            break
        c = cmd.control
        log.append(
            t_s=t,
            position_ned_m=x,
            velocity_ned_m_s=s.velocity_ned_m_s,
            q_wxyz=q,
            omega_frd_rad_s=s.omega_frd_rad_s,
            x_ref_ned_m=c.x_ref_ned_m,
            v_desired_ned_m_s=c.v_desired_ned_m_s,
            t1_s=c.t1_s,
            att_err_rad=c.att_err_rad,
            thrust_n=cmd.thrust_n,
            torque_frd_nm=cmd.torque_frd_nm,
            motor_speeds_rad_s=cmd.motor_speeds_rad_s if motors else nan_motors,
            tether_tension_n=s.tether_tension_n,
            mass_true_kg=s.mass_kg,
        )
        if i == n_periods:
            break  # the last row logs the state at t = duration; its command is never applied
        if motors:
            plant.command_motors(cmd.motor_speeds_rad_s)
        else:
            plant.command_wrench(cmd.thrust_n, cmd.torque_frd_nm)
        try:
            ev_i = advance(plant, step_index, steps_per_period, events, ev_i)
            step_index += steps_per_period
        except FloatingPointError:
            diverged, why, t_div = True, "non-finite state", plant.t_s
            break
        if progress is not None and t >= next_progress:
            progress(t, scenario.duration_s)
            next_progress += PROGRESS_EVERY_S

    wall = (clock() - wall0) if clock is not None else None
    if len(log):
        log.set_column("x_desired_ned_m", schedule_positions(trajectory, log.column("t_s")))
    sim_t = log.column("t_s")[-1] if len(log) else 0.0
    extra = {"diverged": diverged, "diverge_reason": why, "diverge_t_s": t_div}
    if wall is not None:
        extra["wall_time_s"] = wall
        extra["realtime_factor"] = (sim_t / wall) if wall > 0 else None
    if progress is not None:
        progress(sim_t, scenario.duration_s)
    return log.build(**extra)
