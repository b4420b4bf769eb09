"""Metrics of one run, computed from a :class:`~gcs_tools.run_log.RunLog` and its scenario.

Errors are measured two ways, because the paper's law tracks the *path* (the nearest-point
reference of eq. (9)) while the baselines track the *schedule* x_d(t):

- path error: distance from x to the nearest point of the geometric path (the circle of
  eq. (29)/(30), or the hold point of eq. (32));
- track error: |x - x_d(t)|, the time-indexed schedule.

"Final" values are averages over the last :data:`FINAL_FRACTION` of the logged run. A settle time
is the first time after which a signal stays below its tolerance until the end of the run; None
when it is above the tolerance at the end (reports print "never"). Times are simulated times [s]
from the run's start: t = 0 is x_d(0) of a scenario, the first logged step of a hand-recorded log
(``gcs_tools.log_to_runlog``).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from gcs_tools.estimator_metrics import EST_METRIC_DOCS, estimator_metrics
from gcs_tools.path_geometry import polyline_distance_m, schedule_lag_s
from gcs_tools.run_log import RunLog

FINAL_FRACTION = 0.2  # "final" = the last 20 % of the run
POS_SETTLE_TOL_M = 0.05  # |x - x_d(t)| band for pos_settle_s
PATH_SETTLE_TOL_M = 0.05  # path-distance band for path_settle_s
Z_SETTLE_TOL_M = 0.05  # |z - z_d| band for z_settle_s ("z converges to 0")
ATT_SETTLE_TOL_RAD = 0.1  # attitude error band for att_err_settle_s
ATT_ZERO_TOL_RAD = 0.01  # "attitude error converges to 0"
SPEED_SETTLE_FRACTION = 0.1  # |v| within 10 % of r*w for speed_settle_s
EVENT_WINDOW_S = 1.0  # before/after windows around the first event [s]
DIVERGENCE_RADIUS_M = 100.0  # |x| beyond this counts as diverged (as the runner)

# name -> (unit, description); the order is the order of the report's table.
METRIC_DOCS: dict[str, tuple[str, str]] = {
    "diverged": ("", "the run was stopped because the state blew up"),
    "diverge_t_s": ("s", "time of the divergence"),
    "run_duration_s": ("s", "logged time span"),
    "speed_target_mps": ("m/s", "r*|w| of the circle (0 for hold; none for the curves of varying speed)"),
    "speed_final_mps": ("m/s", "mean |v|, last 20 %"),
    "speed_std_final_mps": ("m/s", "std of |v|, last 20 % (oscillation)"),
    "speed_settle_s": ("s", "|v| stays within 10 % of r*|w| after this"),
    "path_err_final_m": ("m", "mean distance to the path, last 20 %"),
    "path_err_peak_m": ("m", "max distance to the path"),
    "path_settle_s": ("s", "distance to the path stays < 0.05 m after this"),
    "radius_final_m": ("m", "mean horizontal distance from the circle's centre, last 20 %"),
    "track_err_final_m": ("m", "mean |x - x_d(t)|, last 20 %"),
    "lag_final_s": (
        "s",
        "mean time by which x trails x_d(t) along the path, last 20 % (circle: unwrapped phase, may exceed a "
        "period; other curves: the nearest point's time, followed continuously)",
    ),
    "pos_err_peak_m": ("m", "max |x - x_d(t)| (the overshoot for hold)"),
    "pos_settle_s": ("s", "|x - x_d(t)| stays < 0.05 m after this"),
    "z_err_peak_m": ("m", "max |z - z_d|"),
    "z_err_final_m": ("m", "mean |z - z_d|, last 20 %"),
    "z_err_final_max_m": ("m", "max |z - z_d|, last 20 %"),
    "z_below_max_m": ("m", "max of z - z_d (NED: how far below x_d it fell; < 0 if never)"),
    "z_settle_s": ("s", "|z - z_d| stays < 0.05 m after this"),
    "att_err_peak_rad": ("rad", "max attitude error angle of R^T R_d"),
    "att_err_settle_s": ("s", "attitude error stays < 0.1 rad after this"),
    "att_err_settle_0p05_s": ("s", "attitude error stays < 0.05 rad after this"),
    "att_err_settle_0p01_s": ("s", "attitude error stays < 0.01 rad after this"),
    "att_err_final_rad": ("rad", "mean attitude error, last 20 %"),
    "att_err_final_max_rad": ("rad", "max attitude error, last 20 % (oscillation amplitude)"),
    "att_err_total_variation_rad": ("rad", "sum of |change| of the attitude error (smoothness)"),
    "tilt_max_deg": ("deg", "max angle between body z and NED down"),
    "thrust_min_n": ("N", "min realised collective thrust"),
    "thrust_max_n": ("N", "max realised collective thrust"),
    "motor_speed_max_rad_s": ("rad/s", "max commanded rotor speed (null: ideal wrench)"),
    "tether_tension_max_n": ("N", "max tether tension"),
    "mass_initial_kg": ("kg", "true mass at the start"),
    "event_t_s": ("s", "time of the first event"),
    "mass_before_event_kg": ("kg", "true mass just before the first event"),
    "mass_after_event_kg": ("kg", "true mass at the end"),
    "z_err_after_event_peak_m": ("m", "max |z - z_d| after the first event"),
    "path_err_after_event_peak_m": ("m", "max distance to the path after the first event"),
    "speed_before_event_mps": ("m/s", "mean |v| in the 1 s before the first event"),
    "speed_after_event_mps": ("m/s", "mean |v|, last 20 %"),
    "att_err_before_event_max_rad": ("rad", "max attitude error in the 1 s before the first event"),
    "att_err_after_event_max_rad": ("rad", "max attitude error in the 1 s after the first event"),
}
METRIC_DOCS.update(EST_METRIC_DOCS)  # None unless the run flew on the estimator


# --- signal helpers (pure, vectorised) -----------------------------------------------------------


def settle_time(t_s: np.ndarray, err: np.ndarray, tol: float) -> float | None:
    """First time after which ``err < tol`` holds until the end; None if it fails at the end.

    Non-finite samples count as outside the band. An empty log gives None.
    """
    t_s = np.asarray(t_s, dtype=float)
    err = np.asarray(err, dtype=float)
    if len(t_s) == 0:
        return None
    outside = ~(err < tol)  # NaN -> outside
    if not outside.any():
        return float(t_s[0])
    last = int(np.flatnonzero(outside)[-1])
    if last == len(t_s) - 1:
        return None
    return float(t_s[last + 1])


def final_mask(t_s: np.ndarray, fraction: float = FINAL_FRACTION) -> np.ndarray:
    """Rows in the last ``fraction`` of the logged time span (at least the last row)."""
    t_s = np.asarray(t_s, dtype=float)
    if len(t_s) == 0:
        return np.zeros(0, dtype=bool)
    t0, t1 = t_s[0], t_s[-1]
    mask = t_s >= t1 - fraction * (t1 - t0)
    mask[-1] = True
    return mask


def tilt_rad(q_wxyz: np.ndarray) -> np.ndarray:
    """Angle between body z (FRD down) and NED down [rad], per row: cos = R[2,2]."""
    q = np.asarray(q_wxyz, dtype=float)
    norm2 = np.sum(q * q, axis=1)
    r22 = 1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2) / np.where(norm2 > 0, norm2, np.nan)
    return np.arccos(np.clip(r22, -1.0, 1.0))


def path_distance_m(position_ned_m: np.ndarray, trajectory, samples_ned_m: np.ndarray | None = None) -> np.ndarray:
    """Distance [m] from each position to the nearest point of the scenario's path.

    ``trajectory`` is a :class:`simulator.scenario.TrajectorySpec`: a horizontal circle
    (centre, radius) or a hold point in closed form; any other type needs ``samples_ned_m``, the
    built trajectory's positions (the distance to their polyline, :mod:`gcs_tools.path_geometry`).
    """
    x = np.asarray(position_ned_m, dtype=float)
    if trajectory.type not in ("circle", "hold"):
        if samples_ned_m is None:
            raise ValueError(f"path_distance_m: a {trajectory.type} path needs its samples")
        return polyline_distance_m(x, samples_ned_m)
    if trajectory.type == "circle":
        c = np.asarray(trajectory.center_ned_m, dtype=float)
        rho = np.hypot(x[:, 0] - c[0], x[:, 1] - c[1])
        return np.hypot(rho - float(trajectory.radius_m), x[:, 2] - c[2])
    p = np.asarray(trajectory.position_ned_m, dtype=float)
    return np.linalg.norm(x - p, axis=1)


def circle_lag_s(position_ned_m: np.ndarray, x_desired_ned_m: np.ndarray, trajectory) -> np.ndarray:
    """Time [s] by which the vehicle's phase on the circle trails that of x_d(t) (NaN for hold).

    The phase difference is unwrapped along the log (rows in time order), so a lag that grows past
    half a period stays a lag: 0.633 s behind on a 1.2 s period is +0.633 s, not -0.56 s. The
    first row's difference is taken in (-pi, pi] (the run starts on or near x_d(0)); rows where
    either phase is undefined (not finite) are NaN and do not break the unwrapping of the others.
    """
    x = np.asarray(position_ned_m, dtype=float)
    if trajectory.type != "circle":
        return np.full(len(x), np.nan)
    c = np.asarray(trajectory.center_ned_m, dtype=float)
    xd = np.asarray(x_desired_ned_m, dtype=float)
    phase = np.arctan2(x[:, 1] - c[1], x[:, 0] - c[0])
    phase_d = np.arctan2(xd[:, 1] - c[1], xd[:, 0] - c[0])
    dphi = np.angle(np.exp(1j * (phase_d - phase)))  # wrapped to (-pi, pi]
    ok = np.isfinite(dphi)
    out = np.full(len(x), np.nan)
    out[ok] = np.unwrap(dphi[ok]) / float(trajectory.omega_rad_s)
    return out


def _finite_stat(reduce, a) -> float | None:
    """``reduce`` over the finite entries of ``a``; None when there are none."""
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(reduce(a)) if a.size else None


_mean = functools.partial(_finite_stat, np.mean)
_first = functools.partial(_finite_stat, lambda a: a[0])  # through MAVLink truth starts a row late
_last = functools.partial(_finite_stat, lambda a: a[-1])
_max = functools.partial(_finite_stat, np.max)
_min = functools.partial(_finite_stat, np.min)
_std = functools.partial(_finite_stat, np.std)


def detect_divergence(run_log: RunLog) -> tuple[bool, float | None, str | None]:
    """(diverged, time, reason) from the metadata, else from the columns themselves."""
    meta = run_log.metadata
    if meta.get("diverged"):
        return True, meta.get("diverge_t_s"), meta.get("diverge_reason")
    x = run_log.position_ned_m
    state = np.column_stack([x, run_log.velocity_ned_m_s, run_log.q_wxyz, run_log.omega_frd_rad_s])
    bad = ~np.all(np.isfinite(state), axis=1)
    far = np.linalg.norm(np.where(np.isfinite(x), x, 0.0), axis=1) > DIVERGENCE_RADIUS_M
    hit = np.flatnonzero(bad | far)
    if hit.size:
        i = int(hit[0])
        why = "non-finite state" if bad[i] else f"|x| > {DIVERGENCE_RADIUS_M:g} m"
        return True, float(run_log.t_s[i]), why
    return False, None, None


# --- a run, or no run -------------------------------------------------------------------------

MIN_RUN_SAMPLES = 10  # fewer logged steps than this are no run
COMPLETE_TOL_S = 0.1  # a log may end this much before the scenario's duration [s] ...
COMPLETE_TOL_FRACTION = 0.02  # ... or this fraction of it, whichever is larger


class IncompleteRun(Exception):
    """The run log does not cover the scenario: a failed run, never metrics (issue 26: a one-sample
    log through the processes was reported as "not diverged", every error exactly 1 m)."""


def incomplete_reason(run_log: RunLog, scenario) -> str | None:
    """Why ``run_log`` is no complete run of ``scenario`` (None: it is). A run stopped early as
    diverged (its metadata says so, with the reason) is complete: it ended for its reason. Any
    other log must hold :data:`MIN_RUN_SAMPLES` steps and span the scenario's duration within
    max(:data:`COMPLETE_TOL_S`, :data:`COMPLETE_TOL_FRACTION` of it)."""
    if run_log.diverged:
        return None
    n = len(run_log)
    if n < MIN_RUN_SAMPLES:
        return f"the run log holds {n} sample(s), fewer than {MIN_RUN_SAMPLES}: no run to measure"
    want = float(scenario.duration_s)
    tol = max(COMPLETE_TOL_S, COMPLETE_TOL_FRACTION * want)
    if run_log.duration_s < want - tol:
        return (
            f"the run log spans {run_log.duration_s:.3f} s of the scenario's {want:g} s "
            f"(more than {tol:g} s short): an incomplete run, not measured"
        )
    return None


def check_complete(run_log: RunLog, scenario) -> None:
    """Raise :class:`IncompleteRun` with the reason when ``run_log`` is no complete run."""
    why = incomplete_reason(run_log, scenario)
    if why is not None:
        raise IncompleteRun(why)


# --- the metrics -------------------------------------------------------------------------------


def compute_metrics(run_log: RunLog, scenario=None) -> dict[str, Any]:
    """Every metric of :data:`METRIC_DOCS` (None where it does not apply or cannot be computed).

    ``scenario`` (a :class:`simulator.scenario.Scenario`) gives the path and the events; without
    it the path metrics, the lag and the event metrics are None.
    """
    t = run_log.t_s
    x = run_log.position_ned_m
    xd = run_log.x_desired_ned_m
    v = run_log.velocity_ned_m_s
    att = run_log.att_err_rad
    speed = np.linalg.norm(v, axis=1)
    track = np.linalg.norm(x - xd, axis=1)
    z_err = np.abs(x[:, 2] - xd[:, 2])
    fin = final_mask(t)
    traj = scenario.trajectory if scenario is not None else None

    diverged, div_t, _ = detect_divergence(run_log)
    m: dict[str, Any] = {name: None for name in METRIC_DOCS}
    m["diverged"] = bool(diverged)
    m["diverge_t_s"] = div_t
    m["run_duration_s"] = run_log.duration_s
    if len(t) == 0:
        return m

    if traj is not None and traj.type == "circle":
        target = abs(float(traj.radius_m) * float(traj.omega_rad_s))
        m["speed_target_mps"] = target
        m["speed_settle_s"] = settle_time(t, np.abs(speed - target), SPEED_SETTLE_FRACTION * target)
        m["lag_final_s"] = _mean(circle_lag_s(x, xd, traj)[fin])
        c = np.asarray(traj.center_ned_m, dtype=float)
        m["radius_final_m"] = _mean(np.hypot(x[fin, 0] - c[0], x[fin, 1] - c[1]))
    elif traj is not None and traj.type == "hold":
        m["speed_target_mps"] = 0.0
    samples = None
    if traj is not None and traj.type not in ("circle", "hold"):
        from gcs_tools.runners.plan import build_trajectory

        built = build_trajectory(scenario)
        samples = built.position_ned_m
        m["lag_final_s"] = _mean(schedule_lag_s(t, x, built.t_s, samples)[fin])
    m["speed_final_mps"] = _mean(speed[fin])
    m["speed_std_final_mps"] = _std(speed[fin])

    if traj is not None:
        path = path_distance_m(x, traj, samples)
        m["path_err_final_m"] = _mean(path[fin])
        m["path_err_peak_m"] = _max(path)
        m["path_settle_s"] = settle_time(t, path, PATH_SETTLE_TOL_M)
    m["track_err_final_m"] = _mean(track[fin])
    m["pos_err_peak_m"] = _max(track)
    m["pos_settle_s"] = settle_time(t, track, POS_SETTLE_TOL_M)

    m["z_err_peak_m"] = _max(z_err)
    m["z_err_final_m"] = _mean(z_err[fin])
    m["z_err_final_max_m"] = _max(z_err[fin])
    m["z_below_max_m"] = _max(x[:, 2] - xd[:, 2])
    m["z_settle_s"] = settle_time(t, z_err, Z_SETTLE_TOL_M)

    m["att_err_peak_rad"] = _max(att)
    m["att_err_settle_s"] = settle_time(t, att, ATT_SETTLE_TOL_RAD)
    m["att_err_settle_0p05_s"] = settle_time(t, att, 0.05)
    m["att_err_settle_0p01_s"] = settle_time(t, att, ATT_ZERO_TOL_RAD)
    m["att_err_final_rad"] = _mean(att[fin])
    m["att_err_final_max_rad"] = _max(att[fin])
    finite_att = att[np.isfinite(att)]
    m["att_err_total_variation_rad"] = float(np.sum(np.abs(np.diff(finite_att)))) if finite_att.size > 1 else 0.0

    tilt_max = _max(tilt_rad(run_log.q_wxyz))
    m["tilt_max_deg"] = None if tilt_max is None else math.degrees(tilt_max)
    m["thrust_min_n"] = _min(run_log.thrust_n)
    m["thrust_max_n"] = _max(run_log.thrust_n)
    m["motor_speed_max_rad_s"] = _max(run_log.motor_speeds_rad_s.ravel())
    m["tether_tension_max_n"] = _max(run_log.tether_tension_n)

    mass = run_log.mass_true_kg
    m["mass_initial_kg"] = _first(mass)

    events = tuple(getattr(scenario, "events", ()) or ())
    if events and events[0].t_s <= t[-1]:
        t_ev = float(events[0].t_s)
        before = (t >= t_ev - EVENT_WINDOW_S) & (t < t_ev)
        after = t >= t_ev
        just_after = after & (t <= t_ev + EVENT_WINDOW_S)
        m["event_t_s"] = t_ev
        m["mass_before_event_kg"] = _last(mass[before]) if before.any() else m["mass_initial_kg"]
        m["mass_after_event_kg"] = _last(mass)
        m["z_err_after_event_peak_m"] = _max(z_err[after])
        if traj is not None:
            m["path_err_after_event_peak_m"] = _max(path[after])
        m["speed_before_event_mps"] = _mean(speed[before])
        m["speed_after_event_mps"] = _mean(speed[fin & after])
        m["att_err_before_event_max_rad"] = _max(att[before])
        m["att_err_after_event_max_rad"] = _max(att[just_after])
    if "est_position_ned_m" in run_log.columns:
        m.update(estimator_metrics(run_log.columns, t))
    return m
