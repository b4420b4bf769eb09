"""The path ``sitl-gcs circle`` flies: the circle, then a run-out that stops on it smoothly.

``x_d(t) = c + r [cos theta(t), sin theta(t), 0]`` (NED [m]), ``theta = w t`` for ``t`` in
``[0, T]``. Then, so that the end is not a jump to a point the lagging vehicle has not reached
(the autopilot holds at an upload's last sample once its clock passes it):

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

RUNOUT_DECEL_M_S2 = 1.0  # peak tangential deceleration of the run-out [m/s^2]
MIN_RUNOUT_S = 1.0
DWELL_S = 2.0


@dataclass(frozen=True)
class CirclePath:
    """Samples of the whole path (module docstring) and its phases' times [s from its start]."""

    t_s: np.ndarray
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray
    acceleration_ned_m_s2: np.ndarray
    yaw_rad: np.ndarray
    circle_end_s: float  # T
    stop_s: float  # T + T_r: at rest on the circle from here
    end_s: float  # T + T_r + T_d: the last sample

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


def circle_path(
    radius_m: float,
    omega_rad_s: float,
    center_ned_m,
    duration_s: float,
    sample_dt_s: float = 0.005,
    yaw_rad: float = 0.0,
    dwell_s: float = DWELL_S,
) -> CirclePath:
    """The circle of ``duration_s`` [s] with its run-out and dwell, samples at most
    ``sample_dt_s`` apart (the circle's last sample exactly at ``duration_s``)."""
    if not (radius_m > 0 and math.isfinite(radius_m)):
        raise ValueError(f"circle: radius must be > 0, got {radius_m}")
    if omega_rad_s == 0 or not math.isfinite(omega_rad_s):
        raise ValueError("circle: omega must be finite and non-zero")
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise ValueError(f"circle: duration must be > 0, got {duration_s}")
    w, r = float(omega_rad_s), float(radius_m)
    t_r = runout_s(r, w)
    n_c = max(2, int(math.ceil(duration_s / sample_dt_s - 1e-9)) + 1)
    n_r = max(2, int(math.ceil(t_r / sample_dt_s - 1e-9)) + 1)
    n_d = max(1, int(math.ceil(dwell_s / sample_dt_s - 1e-9)))
    t_c = np.linspace(0.0, duration_s, n_c)
    s = np.linspace(0.0, t_r, n_r)[1:]
    theta = np.concatenate([w * t_c, w * duration_s + 0.5 * w * (s + t_r / math.pi * np.sin(math.pi * s / t_r))])
    rate = np.concatenate([np.full(n_c, w), 0.5 * w * (1.0 + np.cos(math.pi * s / t_r))])
    rate_dot = np.concatenate([np.zeros(n_c), -0.5 * w * math.pi / t_r * np.sin(math.pi * s / t_r)])
    rate[-1], rate_dot[-1] = 0.0, 0.0  # exactly at rest (cos(pi) and sin(pi) round-off)
    t = np.concatenate([t_c, duration_s + s])
    cs, sn, zero = np.cos(theta), np.sin(theta), np.zeros(len(theta))
    c = np.asarray(center_ned_m, dtype=float).reshape(3)
    pos = c + r * np.stack([cs, sn, zero], axis=1)
    tangent = np.stack([-sn, cs, zero], axis=1)
    radial = np.stack([cs, sn, zero], axis=1)
    vel = r * rate[:, None] * tangent
    acc = r * rate_dot[:, None] * tangent - r * (rate**2)[:, None] * radial
    stop = duration_s + t_r
    t_d = stop + dwell_s * np.arange(1, n_d + 1) / n_d
    pos = np.vstack([pos, np.repeat(pos[-1:], n_d, axis=0)])
    vel = np.vstack([vel, np.zeros((n_d, 3))])
    acc = np.vstack([acc, np.zeros((n_d, 3))])
    t = np.concatenate([t, t_d])
    return CirclePath(t, pos, vel, acc, np.full(len(t), float(yaw_rad)), float(duration_s), stop, float(t[-1]))


__all__ = ["CirclePath", "circle_path", "runout_s", "RUNOUT_DECEL_M_S2", "DWELL_S", "MIN_RUNOUT_S"]
