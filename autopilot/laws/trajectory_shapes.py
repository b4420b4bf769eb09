"""Trajectories beyond the paper's circle and hold point, with analytic derivatives (NED, SI).

Each builder returns a :class:`~autopilot.laws.trajectory.Trajectory` sampled at most
``sample_dt_s`` apart over [0, duration] with position [m], velocity [m/s], acceleration [m/s^2]
and jerk [m/s^3] from closed forms: jerk is the highest order any law here consumes (Lee's
A' feed-forward, ``autopilot/laws/controllers/lee.py``; eq. (9) and eq. (20) use position and
velocity, paper-adaptive's feed-forward the velocity's derivative, i.e. acceleration). Yaw is
constant (b_1d of eq. (11)).

- :func:`figure_eight`: the lemniscate of Gerono, x = c + a [sin wt, sin(wt) cos(wt), 0];
- :func:`lissajous`: per axis x_k = c_k + A_k sin(w_k t + phi_k);
- :func:`min_snap`: the minimum-snap polynomial through waypoints at given times, at rest at both
  ends (piecewise degree 7; for fixed waypoint times the optimum of int |x''''|^2 dt is the
  septic spline with continuous derivatives up to the 6th at the interior waypoints, a square
  linear system: 8 coefficients per segment, 2 positions per segment, 3 + 3 end derivatives,
  6 per interior waypoint).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.laws.trajectory import Trajectory

_DEGREE = 7  # minimum snap: p^(8) = 0 on each segment (Euler-Lagrange of int (p'''')^2)


def _grid(duration_s: float, sample_dt_s: float, what: str) -> np.ndarray:
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError(f"{what}: duration_s must be finite and > 0, got {duration_s}")
    if not (math.isfinite(sample_dt_s) and sample_dt_s > 0.0):
        raise ValueError(f"{what}: sample_dt_s must be finite and > 0, got {sample_dt_s}")
    return np.linspace(0.0, duration_s, max(2, int(math.ceil(duration_s / sample_dt_s - 1e-9)) + 1))


def figure_eight(
    amplitude_m: float,
    omega_rad_s: float,
    center_ned_m=(0.0, 0.0, 0.0),
    duration_s: float | None = None,
    sample_dt_s: float = 1e-3,
    yaw_rad: float = 0.0,
) -> Trajectory:
    """Horizontal figure-eight (lemniscate of Gerono) ``c + a [sin wt, sin wt cos wt, 0]``.

    a = ``amplitude_m`` [m] is the half-length along north (the east half-width is a / 2), one
    loop takes 2 pi / |w| [s] (default duration: one loop). It starts at the crossing point c with
    velocity a w [1, 1, 0] (its fastest point, |v| = sqrt(2) a |w|)."""
    if not (math.isfinite(amplitude_m) and amplitude_m > 0.0):
        raise ValueError(f"figure_eight: amplitude_m must be > 0, got {amplitude_m}")
    if not (math.isfinite(omega_rad_s) and omega_rad_s != 0.0):
        raise ValueError(f"figure_eight: omega_rad_s must be finite and non-zero, got {omega_rad_s}")
    t = _grid(2.0 * math.pi / abs(omega_rad_s) if duration_s is None else duration_s, sample_dt_s, "figure_eight")
    a, w = float(amplitude_m), float(omega_rad_s)
    s1, c1, s2, c2 = np.sin(w * t), np.cos(w * t), np.sin(2 * w * t), np.cos(2 * w * t)
    z = np.zeros(len(t))
    c = np.asarray(center_ned_m, dtype=float).reshape(3)
    # y = a sin cos = (a / 2) sin 2wt: its derivatives carry powers of 2w
    pos = c + np.stack([a * s1, 0.5 * a * s2, z], axis=1)
    vel = np.stack([a * w * c1, a * w * c2, z], axis=1)
    acc = np.stack([-a * w**2 * s1, -2.0 * a * w**2 * s2, z], axis=1)
    jerk = np.stack([-a * w**3 * c1, -4.0 * a * w**3 * c2, z], axis=1)
    return Trajectory.from_arrays(t, pos, vel, acc, jerk, np.full(len(t), float(yaw_rad)))


def lissajous(
    amplitude_ned_m,
    omega_ned_rad_s,
    phase_ned_rad=(0.0, 0.0, 0.0),
    center_ned_m=(0.0, 0.0, 0.0),
    duration_s: float = 10.0,
    sample_dt_s: float = 1e-3,
    yaw_rad: float = 0.0,
) -> Trajectory:
    """Lissajous curve, per NED axis k: ``c_k + A_k sin(w_k t + phi_k)`` [m], A_k >= 0."""
    amp, om, ph, c = (np.asarray(v, dtype=float).reshape(3) for v in (amplitude_ned_m, omega_ned_rad_s,
                                                                       phase_ned_rad, center_ned_m))  # fmt: skip
    if not all(np.all(np.isfinite(v)) for v in (amp, om, ph, c)):
        raise ValueError("lissajous: every value must be finite")
    if np.any(amp < 0.0):
        raise ValueError(f"lissajous: amplitudes must be >= 0, got {amp}")
    t = _grid(duration_s, sample_dt_s, "lissajous")[:, None]
    arg = om * t + ph
    sn, cs = np.sin(arg), np.cos(arg)
    pos = c + amp * sn
    vel = amp * om * cs
    acc = -amp * om**2 * sn
    jerk = -amp * om**3 * cs
    return Trajectory.from_arrays(t[:, 0], pos, vel, acc, jerk, np.full(len(t), float(yaw_rad)))


def _derivative_row(s: float, order: int) -> np.ndarray:
    """d^order/ds^order of [1, s, s^2, ..., s^7] at s."""
    s_arr = np.array(float(s))  # 0-d: the vector form at one point
    return np.array([_derivative_row_vec(s_arr, order, i) for i in range(_DEGREE + 1)])


def min_snap_coefficients(waypoints_ned_m, waypoint_t_s) -> np.ndarray:
    """Coefficients (segments, 8, 3) of the minimum-snap polynomial in the segment's normalised
    time s = (t - t_k) / T_k in [0, 1]: x(t) = sum_i coef[k, i] s^i on segment k.

    Passes through every waypoint at its time, at rest (velocity, acceleration, jerk zero) at the
    first and the last; derivatives 1..6 continuous at the interior waypoints."""
    w = np.asarray(waypoints_ned_m, dtype=float)
    tk = np.asarray(waypoint_t_s, dtype=float).reshape(-1)
    if w.ndim != 2 or w.shape[1] != 3 or len(w) < 2:
        raise ValueError(f"min_snap: waypoints must be (m >= 2, 3), got shape {w.shape}")
    if tk.shape != (len(w),) or not np.all(np.isfinite(tk)) or not np.all(np.isfinite(w)):
        raise ValueError("min_snap: one finite time per waypoint and finite waypoints are required")
    if not np.all(np.diff(tk) > 0.0):
        raise ValueError("min_snap: waypoint times must be strictly increasing")
    n, size = len(w) - 1, _DEGREE + 1
    seg = np.diff(tk)
    a = np.zeros((size * n, size * n))
    b = np.zeros((size * n, 3))
    row = 0

    def put(k, s, order, scale=1.0):
        # d^order x / dt^order on segment k at s, times T_k^order (the row is then O(1))
        a[row, size * k : size * (k + 1)] += scale * _derivative_row(s, order)

    for k in range(n):  # positions at both ends of each segment
        for s, p in ((0.0, w[k]), (1.0, w[k + 1])):
            put(k, s, 0)
            b[row] = p
            row += 1
    for order in (1, 2, 3):  # at rest at both ends
        put(0, 0.0, order)
        row += 1
        put(n - 1, 1.0, order)
        row += 1
    for k in range(n - 1):  # continuity of derivatives 1..6 in t at the interior waypoints
        for order in range(1, 7):
            put(k, 1.0, order)
            put(k + 1, 0.0, order, -((seg[k] / seg[k + 1]) ** order))
            row += 1
    assert row == size * n
    return np.linalg.solve(a, b).reshape(n, size, 3)


def min_snap(
    waypoints_ned_m,
    waypoint_t_s,
    duration_s: float | None = None,
    sample_dt_s: float = 1e-3,
    yaw_rad: float = 0.0,
) -> Trajectory:
    """The minimum-snap trajectory through ``waypoints_ned_m`` [m] (m, 3) at ``waypoint_t_s`` [s]
    (see :func:`min_snap_coefficients`), sampled over [t_0, duration] (default: the last
    waypoint's time); after the last waypoint it rests there."""
    tk = np.asarray(waypoint_t_s, dtype=float).reshape(-1)
    coef = min_snap_coefficients(waypoints_ned_m, tk)
    end = float(tk[-1]) if duration_s is None else float(duration_s)
    t = tk[0] + _grid(end - tk[0], sample_dt_s, "min_snap")
    k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(coef) - 1)
    seg = np.diff(tk)[k]
    s = np.clip((t - tk[k]) / seg, 0.0, 1.0)
    out = np.zeros((4, len(t), 3))
    for order in range(4):
        powers = np.stack([_derivative_row_vec(s, order, i) for i in range(_DEGREE + 1)], axis=1)  # (m, 8)
        out[order] = np.einsum("mi,mid->md", powers, coef[k]) / seg[:, None] ** order
    beyond = t > tk[-1]
    out[1:, beyond] = 0.0  # at rest after the last waypoint (the polynomial's end derivatives are 0)
    return Trajectory.from_arrays(t, out[0], out[1], out[2], out[3], np.full(len(t), float(yaw_rad)))


def _derivative_row_vec(s: np.ndarray, order: int, i: int) -> np.ndarray:
    """d^order/ds^order of s^i at each s."""
    if i < order:
        return np.zeros_like(s)
    return math.factorial(i) / math.factorial(i - order) * s ** (i - order)
