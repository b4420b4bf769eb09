"""The scenario plan: what flying a scenario means, shared by the in-process runner
(:mod:`gcs_tools.runners.inprocess`) and the runner through the processes
(:mod:`gcs_tools.runners.mavlink`), so that both fly exactly the same thing:

- :class:`ScenarioPlan`: per scenario, the autopilot parameters a run sets and their order
  (:meth:`~ScenarioPlan.autopilot_params`), the upload (:meth:`~ScenarioPlan.upload`: the same
  sample grid and values both ways), the simulator's SIM_* environment
  (:meth:`~ScenarioPlan.sim_values`, ``simulator.sim_params.scenario_values``, the one scenario ->
  SIM_* mapping the simulator itself starts a run with) and its event schedule
  (:meth:`~ScenarioPlan.sim_events`, ``simulator.sim_params.scheduled_changes``, as the session runs it);

- :func:`build_trajectory`: the scenario's x_d(t), a circle over [0, duration] (eq. (29)/(30)),
  a hold point (eq. (32)), or a figure-eight, Lissajous curve or minimum-snap polynomial
  (:mod:`autopilot.laws.trajectory_shapes`);
- :func:`upload_samples`: the samples uploaded to the autopilot as SET_POSITION_TARGET_LOCAL_NED,
  quantised as the message carries them (integer milliseconds on the autopilot clock, float32
  position, velocity, acceleration and yaw), and only those the autopilot takes as an upload
  (stamped at least 1 ms after its clock, strictly increasing);
- :func:`schedule_positions`: x_d(t) at the log's times, for the run log.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from autopilot.laws import trajectory_shapes as shapes
from autopilot.laws.trajectory import Trajectory

# What a scenario run sets before the user's parameters (``--param``), both ways (in process and
# through freshly started processes; not with ``--attach``, which keeps the vehicle's): a scenario
# is an experiment on the control law, so the protections of a hand-flown vehicle (issue 26) stay
# out of its results.
# - LEE_LIMITS 0: the baselines as published. The paper compares its law with Lee et al. 2010 and
#   a PID; with its set-point limits Lee cannot fly the 10.5 m/s tethered circle (paper-2a:
#   2.0 m/s, its 55 m/s^2 centripetal feed-forward held to 15) and recovers from the flip in 9.2 s
#   instead of 4.2 s (paper-3). PID_ACC_LIMITS 0 likewise: PID's acceleration limits (issue 26)
#   are newer than its published results (its tilt and velocity limits are part of them).
# - FD_ACT 0: the failure detector tells (STATUSTEXT, the report's list) but does not disarm, nor
#   refuse to arm tilted: a pre-roll holds the vehicle as the ground would, so a run with one
#   counts as begun on the ground, and paper-2a-realistic's 80 deg tilt in its first second (the
#   paper's law, every time) would end the run.
SCENARIO_PARAMS: dict[str, int] = {"LEE_LIMITS": 0, "PID_ACC_LIMITS": 0, "FD_ACT": 0}
UPLOAD_TAIL_S = 1.0  # a hold point's last sample this long past the scenario's end (trajectory_samples)


class UploadSamples(NamedTuple):
    """Upload samples as SET_POSITION_TARGET_LOCAL_NED carries them: time_boot_ms [ms] (int64),
    position NED [m], velocity NED [m/s], acceleration NED [m/s^2] (n, 3) (None: not sent, the
    autopilot estimates it), yaw [rad] (n,); float32 values held in float64 arrays."""

    time_boot_ms: np.ndarray
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray | None
    acceleration_ned_m_s2: np.ndarray | None
    yaw_rad: np.ndarray


def build_trajectory(scenario) -> Trajectory:
    """The scenario's x_d(t)."""
    spec, duration = scenario.trajectory, scenario.duration_s
    if spec.type == "circle":
        return Trajectory.circle(
            spec.radius_m, spec.omega_rad_s, spec.center_ned_m, duration_s=duration, yaw_rad=spec.yaw_rad
        )
    if spec.type == "figure8":
        return shapes.figure_eight(
            spec.amplitude_m, spec.omega_rad_s, spec.center_ned_m, duration_s=duration, yaw_rad=spec.yaw_rad
        )
    if spec.type == "lissajous":
        return shapes.lissajous(spec.amplitude_ned_m, spec.omega_ned_rad_s, spec.phase_ned_rad, spec.center_ned_m,
                                duration_s=duration, yaw_rad=spec.yaw_rad)  # fmt: skip
    if spec.type == "min_snap":
        end = max(duration, float(spec.waypoint_t_s[-1]))
        return shapes.min_snap(spec.waypoints_ned_m, spec.waypoint_t_s, duration_s=end, yaw_rad=spec.yaw_rad)
    return Trajectory.hold(spec.position_ned_m, yaw_rad=spec.yaw_rad)


def schedule_positions(trajectory: Trajectory, t_s: np.ndarray) -> np.ndarray:
    """x_d(t) [m] at each time (linear between samples, clamped at the ends, as ``sample``)."""
    tt, pos = trajectory.t_s, trajectory.position_ned_m
    if len(tt) == 1:
        return np.repeat(pos[:1], len(t_s), axis=0)
    return np.column_stack([np.interp(t_s, tt, pos[:, k]) for k in range(3)])


def trajectory_samples(scenario, hold_end_s: float) -> tuple:
    """(t, pos, vel, acc, yaw) of the scenario's x_d(t) to upload: the trajectory's samples (1 ms
    apart); a hold point becomes equal samples at 0, 0.05 s and ``hold_end_s`` (x_d(0) itself
    cannot be uploaded, see :func:`upload_samples`; the point is the same, so is the law)."""
    traj = build_trajectory(scenario)
    if len(traj) == 1:
        t = np.array([0.0, 0.05, max(hold_end_s, 0.1)])

        def rep(a):
            return np.repeat(a[:1], 3, axis=0)

        return (t, rep(traj.position_ned_m), rep(traj.velocity_ned_m_s), rep(traj.acceleration_ned_m_s2),
                np.repeat(traj.yaw_rad[:1], 3))  # fmt: skip
    return traj.t_s, traj.position_ned_m, traj.velocity_ned_m_s, traj.acceleration_ned_m_s2, traj.yaw_rad


def upload_samples(t_s, position_ned_m, velocity_ned_m_s, acceleration_ned_m_s2, yaw_rad, *, t0_s: float,
                   now_s: float) -> UploadSamples:  # fmt: skip
    """Samples ``x_d(t)`` executed at autopilot time ``t0_s + t`` [s], as they travel.

    Times become integer milliseconds; samples not strictly after ``now_s`` (the autopilot would
    take them as live setpoints) or repeating a millisecond are dropped. A sample whose time is
    not on the millisecond grid (a fractional ``t0_s``, a spacing that is not a whole number of
    ms) is moved to its stamp: position and velocity advanced by the rounding ``d`` [s] to
    second order from the velocity and acceleration given (``p + v d + a d^2 / 2``, ``v + a d``),
    so that the samples describe the same motion on the grid the autopilot judges them on (the
    raw samples 0.5 ms off their stamps, 1 ms apart, imply ~1000 m/s^2 at 2 m/s). ValueError when
    nothing is left."""
    t_s = np.asarray(t_s, dtype=float)
    exact = t0_s + t_s
    ms = np.round(exact * 1000.0).astype(np.int64)
    shift_s = ms * 1e-3 - exact
    off_grid = np.abs(shift_s) > 1e-9  # beyond the float error of an exact grid: leave those alone
    first_ok = math.floor(now_s * 1000.0 + 1e-6) + 1
    keep = ms >= first_ok
    keep[1:] &= np.diff(ms) > 0
    idx = np.flatnonzero(keep)
    if idx.size == 0:
        raise ValueError("upload: every sample lies in the autopilot's past or present")

    if velocity_ned_m_s is not None and off_grid.any():
        d = np.where(off_grid, shift_s, 0.0)[:, None]
        vel = np.asarray(velocity_ned_m_s, dtype=float)
        acc = np.zeros_like(vel) if acceleration_ned_m_s2 is None else np.asarray(acceleration_ned_m_s2, dtype=float)
        position_ned_m = np.asarray(position_ned_m, dtype=float) + vel * d + 0.5 * acc * d * d
        velocity_ned_m_s = vel + acc * d

    def f32(a):
        return None if a is None else np.asarray(a, dtype=float)[idx].astype(np.float32).astype(np.float64)

    yaw = f32(np.zeros(len(t_s)) if yaw_rad is None else yaw_rad)
    return UploadSamples(ms[idx], f32(position_ned_m), f32(velocity_ned_m_s), f32(acceleration_ned_m_s2), yaw)


class ScenarioPlan:
    """One scenario's run, as both runners carry it out (module docstring).

    Args: ``scenario`` (a :class:`simulator.scenario.Scenario`).
    """

    def __init__(self, scenario):
        self.scenario = scenario
        self.trajectory = build_trajectory(scenario)

    def autopilot_params(self, controller: str, params=None, *, fresh: bool = True) -> list[tuple[str, float, bool]]:
        """(name, value, is_int) in the order a run sets them: CTRL_TYPE = ``controller``;
        :data:`SCENARIO_PARAMS` on a ``fresh`` autopilot (an attached one keeps its own); the
        EST_* matching the sensors before EST_TYPE (its reset reads them); EST_TYPE (skipped on a
        fresh autopilot when it is its default 0, the truth); last the user's ``params``, which win.
        """
        from autopilot.laws.controllers.registry import ctrl_type_of  # the controllers: a heavy import
        from gcs_tools.estimator_match import estimator_params
        from simulator.scenario import EST_TYPES

        out = [("CTRL_TYPE", ctrl_type_of(controller), True)]
        if fresh:
            out += [(name, value, True) for name, value in SCENARIO_PARAMS.items()]
        out += [(name, value, False) for name, value in estimator_params(self.scenario).items()]
        est_type = EST_TYPES[self.scenario.estimator]
        if est_type != 0 or not fresh:
            out.append(("EST_TYPE", est_type, True))
        out += [(name, float(value), False) for name, value in dict(params or {}).items()]
        return out

    def upload(self, *, t0_s: float, now_s: float) -> UploadSamples:
        """The x_d(t) upload (:func:`trajectory_samples` to ``UPLOAD_TAIL_S`` past the end,
        quantised by :func:`upload_samples`), x_d(0) at autopilot time ``t0_s``, the autopilot's
        clock at ``now_s``. ValueError when nothing is left to upload."""
        sc = self.scenario
        return upload_samples(*trajectory_samples(sc, sc.duration_s + UPLOAD_TAIL_S), t0_s=t0_s, now_s=now_s)

    def sim_values(self) -> dict[str, float]:
        """The scenario's SIM_* environment (``simulator.sim_params.scenario_values``), SIM_TETHER
        last (the simulator checks the tether against the vehicle's position when it changes)."""
        from simulator.sim_params import scenario_values

        values = scenario_values(self.scenario)
        tether = values.pop("SIM_TETHER")
        return {**values, "SIM_TETHER": tether}

    def sim_events(self, t0_s: float = 0.0) -> list[tuple[float, str, object]]:
        """The scenario's events as (simulated time [s], SIM_* name or ``@failure`` / ``@gust``,
        value), x_d(0) at ``t0_s`` (``simulator.sim_params.scheduled_changes``, as the session
        schedules them)."""
        from simulator.sim_params import scheduled_changes

        return scheduled_changes(self.scenario, t0_s)
