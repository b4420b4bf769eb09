"""The path ``sitl-gcs circle`` flies: a ramp-in from the vehicle onto the circle, the circle,
then a run-out that stops on it smoothly.

When the vehicle's position ``x_0`` is given (``start_ned_m``), the path begins there, at rest,
so that a law that tracks x_d(t) by time (Lee, PID) does not start with a step of r at full speed
(issue 26: Lee flipped on the 2 m step of a circle centred on the vehicle):

- approach ``[0, T_a]``: a straight line from ``x_0`` to the circle's point nearest to it,
  ``c + r e(theta_0)``, along the minimum-jerk profile ``d (10 u^3 - 15 u^4 + 6 u^5)``,
  ``u = t / T_a``, from rest to rest; its peak acceleration ``10 d / (sqrt(3) T_a^2)`` is held to
  :data:`RUNOUT_DECEL_M_S2` (``T_a`` at least :data:`MIN_RUNOUT_S`; skipped when ``x_0`` is on
  the circle, within :data:`ON_CIRCLE_M`);
- spin-up ``[T_a, T_a + T_r]``: the angular rate rises from 0 to ``w`` along a half cosine,
  the mirror of the run-out below (same ``T_r``, same peak tangential acceleration);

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
ON_CIRCLE_M = 0.01  # a start this close to the circle needs no approach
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


def _ramp_in(start, c, r: float, w: float, t_r: float, sample_dt_s: float):
    """(t, pos, vel, acc, theta at the circle's start, its time T_0 [s]) of the approach and the
    spin-up (module docstring); the last sample (the circle's start) excluded."""
    rel = np.asarray(start, dtype=float) - c
    theta0 = math.atan2(rel[1], rel[0]) if math.hypot(rel[0], rel[1]) > 1e-9 else 0.0
    p_on = c + r * np.array([math.cos(theta0), math.sin(theta0), 0.0])
    seg = p_on - np.asarray(start, dtype=float)
    d = float(np.linalg.norm(seg))
    parts = []
    t_a = 0.0
    if d > ON_CIRCLE_M:
        t_a = max(MIN_RUNOUT_S, math.sqrt(_MIN_JERK_PEAK * d / RUNOUT_DECEL_M_S2))
        u = _grid(t_a, sample_dt_s)[:-1] / t_a
        s_u = 10 * u**3 - 15 * u**4 + 6 * u**5
        ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / t_a
        dds = (60 * u - 180 * u**2 + 120 * u**3) / t_a**2
        parts.append((u * t_a, start + s_u[:, None] * seg, ds[:, None] * seg, dds[:, None] * seg))
    s = _grid(t_r, sample_dt_s)[:-1]
    theta = theta0 + 0.5 * w * (s - t_r / math.pi * np.sin(math.pi * s / t_r))
    rate = 0.5 * w * (1.0 - np.cos(math.pi * s / t_r))
    rate_dot = 0.5 * w * math.pi / t_r * np.sin(math.pi * s / t_r)
    parts.append((t_a + s, *_on_circle(c, r, theta, rate, rate_dot)))
    t, pos, vel, acc = (np.concatenate([p[k] for p in parts]) for k in range(4))
    return t, pos, vel, acc, theta0 + 0.5 * w * t_r, t_a + t_r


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
