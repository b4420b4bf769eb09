"""The path ``sitl-gcs circle`` flies: a ramp-in from the vehicle onto the circle, the circle,
then a run-out that stops on it smoothly.

When the vehicle's position ``x_0`` is given (``start_ned_m``), the path begins there, so that a
law that tracks x_d(t) by time (Lee, PID) does not start with a step of r at full speed (issue
26: Lee flipped on the 2 m step of a circle centred on the vehicle). The ramp-in ``[0, T_0]`` is a
spiral in the circle's polar coordinates about its centre: the radius goes from the vehicle's
``rho_0`` to r and the height to the circle's along quintics that arrive at rest
(``g(0) = 0, g(1) = 1``, ``g'(1) = g''(1) = 0``), while the angular rate rises from ``w_min`` to ``w``
along a half cosine (the mirror of the run-out). The path never stands still: it leaves the
vehicle at ``v_0`` = :data:`START_SPEED_FRACTION` x ``r |w|`` (at most
:data:`START_SPEED_MAX_M_S`; radially, and ``w_min = v_0 / r``), a small step, because a
path at rest is a fixed point of the paper's law (eq. (9) follows the path by its nearest point,
whose velocity would be 0: the vehicle would never leave). ``T_0`` is the run-out's ``T_r`` or,
for a longer way in, what keeps the radial minimum-jerk peak acceleration
``10 d / (sqrt(3) T_0^2)`` within :data:`RUNOUT_DECEL_M_S2`.

then the circle proper over ``[T_0, T_0 + T]`` (``T_0 = T_a + T_r``; without ``x_0``, ``T_0 = 0``
and theta starts at 0). ``x_d(t) = c + r [cos theta(t), sin theta(t), 0]`` (NED [m]),
``theta' = w`` there. Then, so that the end is not a jump to a point the lagging vehicle has not
reached (the autopilot holds at an upload's last sample once its clock passes it):

- run-out ``[T, T + T_r]``: the angular rate falls from ``w`` to 0 along a half cosine,
  ``theta' = w (1 + cos(pi s / T_r)) / 2`` with ``s = t - T``, so speed and acceleration stay
  continuous and the tangential deceleration is at most ``pi r |w| / (2 T_r)`` =
  :data:`RUNOUT_DECEL_M_S2` (``T_r`` at least :data:`MIN_RUNOUT_S`); the vehicle stops on the
  circle, ``r w T_r / 2`` [m] of arc further on;
- dwell ``[T + T_r, T + T_r + T_d]``: the end point at rest, :data:`DWELL_S`, so that a vehicle
  that lags (the paper's law follows the path, not the schedule) arrives there before the
  autopilot's hold takes over at the same point.

Velocity and acceleration are analytic (the feed-forward the upload carries).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RUNOUT_DECEL_M_S2 = 1.0  # peak tangential deceleration of the run-out (and of the ramp-in) [m/s^2]
MIN_RUNOUT_S = 1.0
DWELL_S = 2.0
ON_CIRCLE_M = 0.01  # a start this close to the circle needs no radial approach
START_SPEED_FRACTION = 0.1  # the ramp-in leaves the vehicle at this fraction of r |w| ...
START_SPEED_MAX_M_S = 0.2  # ... at most this [m/s]
_MIN_JERK_PEAK = 10.0 / math.sqrt(3.0)  # peak of d^2/du^2 (10 u^3 - 15 u^4 + 6 u^5)


@dataclass(frozen=True)
class CirclePath:
    """Samples of the whole path (module docstring) and its phases' times [s from its start]."""

    t_s: np.ndarray
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray
    acceleration_ned_m_s2: np.ndarray
    yaw_rad: np.ndarray
    circle_end_s: float  # T_0 + T
    stop_s: float  # T_0 + T + T_r: at rest on the circle from here
    end_s: float  # T_0 + T + T_r + T_d: the last sample
    circle_start_s: float = 0.0  # T_0: on the circle at the rate w from here

    @property
    def end_point_ned_m(self) -> np.ndarray:
        return self.position_ned_m[-1]

    def trajectory(self):
        from autopilot.laws.trajectory import Trajectory

        return Trajectory.from_arrays(
            self.t_s, self.position_ned_m, self.velocity_ned_m_s, self.acceleration_ned_m_s2, None, self.yaw_rad
        )


def runout_s(radius_m: float, omega_rad_s: float) -> float:
    """``T_r`` [s]: the run-out that decelerates at :data:`RUNOUT_DECEL_M_S2` at most."""
    return max(MIN_RUNOUT_S, math.pi * radius_m * abs(omega_rad_s) / (2.0 * RUNOUT_DECEL_M_S2))


def _grid(t_end_s: float, sample_dt_s: float) -> np.ndarray:
    """[0, t_end] in equal steps of at most ``sample_dt_s``, both ends included."""
    return np.linspace(0.0, t_end_s, max(2, int(math.ceil(t_end_s / sample_dt_s - 1e-9)) + 1))


def _blend(alpha: float) -> np.ndarray:
    """Coefficients (ascending powers of u) of the quintic g on [0, 1] with g(0) = 0, g'(0) =
    ``alpha``, g''(0) = 0, g(1) = 1, g'(1) = g''(1) = 0."""
    m = np.array(
        [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
            [0, 0, 2, 0, 0, 0],
            [1, 1, 1, 1, 1, 1],
            [0, 1, 2, 3, 4, 5],
            [0, 0, 2, 6, 12, 20],
        ],
        dtype=float,
    )
    return np.linalg.solve(m, np.array([0.0, alpha, 0.0, 1.0, 0.0, 0.0]))


def _poly(coef, u, t_s: float):
    """g(u), dg/dt, d2g/dt2 for u = t / t_s."""
    k = np.arange(len(coef))
    g = sum(coef[i] * u**i for i in k)
    dg = sum(i * coef[i] * u ** max(i - 1, 0) for i in k[1:]) / t_s
    ddg = sum(i * (i - 1) * coef[i] * u ** max(i - 2, 0) for i in k[2:]) / t_s**2
    return g, dg, ddg


def _ramp_in(start, c, r: float, w: float, t_r: float, sample_dt_s: float):
    """(t, pos, vel, acc, theta at the circle's start, its time T_0 [s]) of the ramp-in (module
    docstring), the last sample (the circle's start) excluded."""
    p0 = np.asarray(start, dtype=float)
    rel = p0 - c
    rho0 = math.hypot(rel[0], rel[1])
    theta0 = math.atan2(rel[1], rel[0]) if rho0 > 1e-9 else 0.0
    d = math.hypot(r - rho0, rel[2])
    t_in = max(t_r, math.sqrt(_MIN_JERK_PEAK * d / RUNOUT_DECEL_M_S2) if d > ON_CIRCLE_M else 0.0)
    v0 = min(START_SPEED_FRACTION * r * abs(w), START_SPEED_MAX_M_S)
    u = _grid(t_in, sample_dt_s)[:-1] / t_in
    # radius: from rho0 to r, leaving at v0 (outwards or inwards), arriving at rest radially
    alpha = 0.0 if abs(r - rho0) <= ON_CIRCLE_M else min(1.0, v0 * t_in / abs(r - rho0))
    g, dg, ddg = _poly(_blend(alpha), u, t_in)
    rho, rho_d, rho_dd = rho0 + (r - rho0) * g, (r - rho0) * dg, (r - rho0) * ddg
    # height: rest to rest (minimum jerk)
    h, dh, ddh = _poly(_blend(0.0), u, t_in)
    z, z_d, z_dd = p0[2] + (c[2] - p0[2]) * h, (c[2] - p0[2]) * dh, (c[2] - p0[2]) * ddh
    # angle: its rate from w_min (v0 on the circle) up to w along a half cosine
    w_min = math.copysign(min(abs(w), v0 / r), w)
    tt = u * t_in
    rate = w_min + (w - w_min) * 0.5 * (1.0 - np.cos(math.pi * u))
    rate_d = (w - w_min) * 0.5 * math.pi / t_in * np.sin(math.pi * u)
    theta = theta0 + w_min * tt + (w - w_min) * 0.5 * (tt - t_in / math.pi * np.sin(math.pi * u))
    cs, sn = np.cos(theta), np.sin(theta)
    radial = np.stack([cs, sn, np.zeros(len(u))], axis=1)
    tangent = np.stack([-sn, cs, np.zeros(len(u))], axis=1)
    e3 = np.array([0.0, 0.0, 1.0])
    pos = c * np.array([1.0, 1.0, 0.0]) + rho[:, None] * radial + z[:, None] * e3
    vel = rho_d[:, None] * radial + (rho * rate)[:, None] * tangent + z_d[:, None] * e3
    acc = (
        (rho_dd - rho * rate**2)[:, None] * radial
        + (2.0 * rho_d * rate + rho * rate_d)[:, None] * tangent
        + z_dd[:, None] * e3
    )
    theta_end = theta0 + w_min * t_in + (w - w_min) * 0.5 * t_in
    return tt, pos, vel, acc, theta_end, t_in


def _on_circle(c, r: float, theta, rate, rate_dot):
    """Position, velocity, acceleration (n, 3) on the circle at angles ``theta`` moving at ``rate``
    [rad/s] changing at ``rate_dot`` [rad/s^2]."""
    cs, sn, zero = np.cos(theta), np.sin(theta), np.zeros(len(theta))
    tangent = np.stack([-sn, cs, zero], axis=1)
    radial = np.stack([cs, sn, zero], axis=1)
    pos = c + r * radial
    vel = r * rate[:, None] * tangent
    acc = r * rate_dot[:, None] * tangent - r * (rate**2)[:, None] * radial
    return pos, vel, acc


def circle_path(
    radius_m: float,
    omega_rad_s: float,
    center_ned_m,
    duration_s: float,
    sample_dt_s: float = 0.005,
    yaw_rad: float = 0.0,
    dwell_s: float = DWELL_S,
    start_ned_m=None,
) -> CirclePath:
    """The circle of ``duration_s`` [s] with its run-out and dwell, samples at most
    ``sample_dt_s`` apart (the circle's last sample exactly at its end); with ``start_ned_m``
    (the vehicle's position [m, NED]) the ramp-in from there first (module docstring)."""
    if not (radius_m > 0 and math.isfinite(radius_m)):
        raise ValueError(f"circle: radius must be > 0, got {radius_m}")
    if omega_rad_s == 0 or not math.isfinite(omega_rad_s):
        raise ValueError("circle: omega must be finite and non-zero")
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise ValueError(f"circle: duration must be > 0, got {duration_s}")
    w, r = float(omega_rad_s), float(radius_m)
    t_r = runout_s(r, w)
    c = np.asarray(center_ned_m, dtype=float).reshape(3)
    if start_ned_m is not None:
        t_in, pos_in, vel_in, acc_in, theta0, t_start = _ramp_in(start_ned_m, c, r, w, t_r, sample_dt_s)
    else:
        t_in = pos_in = vel_in = acc_in = None
        theta0, t_start = 0.0, 0.0
    n_d = max(1, int(math.ceil(dwell_s / sample_dt_s - 1e-9)))
    t_c = _grid(duration_s, sample_dt_s)
    s = _grid(t_r, sample_dt_s)[1:]
    theta = theta0 + np.concatenate(
        [w * t_c, w * duration_s + 0.5 * w * (s + t_r / math.pi * np.sin(math.pi * s / t_r))]
    )
    rate = np.concatenate([np.full(len(t_c), w), 0.5 * w * (1.0 + np.cos(math.pi * s / t_r))])
    rate_dot = np.concatenate([np.zeros(len(t_c)), -0.5 * w * math.pi / t_r * np.sin(math.pi * s / t_r)])
    rate[-1], rate_dot[-1] = 0.0, 0.0  # exactly at rest (cos(pi) and sin(pi) round-off)
    t = t_start + np.concatenate([t_c, duration_s + s])
    pos, vel, acc = _on_circle(c, r, theta, rate, rate_dot)
    stop = t_start + duration_s + t_r
    t_d = stop + dwell_s * np.arange(1, n_d + 1) / n_d
    pos = np.vstack([pos, np.repeat(pos[-1:], n_d, axis=0)])
    vel = np.vstack([vel, np.zeros((n_d, 3))])
    acc = np.vstack([acc, np.zeros((n_d, 3))])
    t = np.concatenate([t, t_d])
    if t_in is not None:
        t, pos, vel, acc = (np.concatenate([a, b]) for a, b in ((t_in, t), (pos_in, pos), (vel_in, vel), (acc_in, acc)))
    return CirclePath(
        t, pos, vel, acc, np.full(len(t), float(yaw_rad)), t_start + float(duration_s), stop, float(t[-1]), t_start
    )


__all__ = ["CirclePath", "circle_path", "runout_s", "RUNOUT_DECEL_M_S2", "DWELL_S", "MIN_RUNOUT_S", "ON_CIRCLE_M"]
