"""Straight legs between two points as time-parametrised trajectories: a speed profile along
the line (accelerate, cruise, decelerate to rest at the end) continuous in position, velocity
and acceleration (raised-cosine ramps: a trapezoid whose corners are rounded), with the
acceleration and the jerk as feed-forward. Pure.

The limits are per axis group, as PX4 states them: a horizontal speed and acceleration, and
vertical ones that differ up and down. On a line with horizontal share h = |u_xy| and vertical
share u_z (NED, down > 0) the speed along the line is the largest whose horizontal part is
within the horizontal limit and whose vertical part is within the vertical limit; the same for
the acceleration.

The profile does not start from rest: it starts at the vehicle's speed along the line, but at
least :data:`LEG_START_SPEED_M_S`. The paper's law (eq. 9) follows the path point *nearest* the
vehicle, and a path at rest where the vehicle is gives v_1 = 0 there: the vehicle would never
set off (the same reason :func:`autopilot.vehicle.paths.ramp_path` flies at constant speed).
A small start speed costs the time-tracking laws (Lee, PID) a step of that size in the
reference velocity, nothing more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.laws.trajectory import Trajectory, wrap_angle

LEG_START_SPEED_M_S = 0.3  # see the module docstring
LEG_SAMPLE_S = 0.02  # sample spacing of a leg [s] (cruise is linear: coarser there is still exact)
LEG_MAX_SAMPLES = 5000  # a long leg gets a coarser spacing instead of more samples


@dataclass(frozen=True)
class LegLimits:
    """Speeds [m/s] and accelerations [m/s^2] a leg stays within (all > 0)."""

    speed_h: float
    speed_up: float
    speed_down: float
    acc_h: float
    acc_up: float
    acc_down: float

    def along(self, u_ned) -> tuple[float, float]:
        """(speed [m/s], acceleration [m/s^2]) along the unit direction ``u_ned``."""
        h = math.hypot(float(u_ned[0]), float(u_ned[1]))
        uz = float(u_ned[2])
        v, a = math.inf, math.inf
        if h > 1e-9:
            v, a = self.speed_h / h, self.acc_h / h
        if abs(uz) > 1e-9:
            vz, az = (self.speed_down, self.acc_down) if uz > 0 else (self.speed_up, self.acc_up)
            v, a = min(v, vz / abs(uz)), min(a, az / abs(uz))
        return v, a


def _ramp(tau, T: float, va: float, vb: float):
    """A speed change va -> vb over T [s] with the acceleration (vb - va) / T (1 - cos(2 pi tau / T)):
    zero at both ends (continuous across phases and legs), at most 2 (vb - va) / T; returns
    (distance, speed, acceleration, jerk) at ``tau`` in [0, T]."""
    if T <= 0.0:
        z = np.zeros_like(tau)
        return z, z + va, z, z
    w = 2.0 * math.pi / T
    dv = vb - va
    s = va * tau + dv * (tau * tau / (2.0 * T) + (np.cos(w * tau) - 1.0) / (w * w * T))
    v = va + dv * (tau / T - np.sin(w * tau) / (w * T))
    a = dv / T * (1.0 - np.cos(w * tau))
    j = dv / T * w * np.sin(w * tau)
    return s, v, a, j


@dataclass(frozen=True)
class Profile:
    """A speed profile over the distance ``d`` [m]: from ``v0`` up to ``vp`` (a raised-cosine
    acceleration peaking at ``a``), cruise, then down to rest the same way; phase durations
    t1, t2, t3 [s]. Continuous in acceleration, with bounded jerk (the laws that feed the
    acceleration forward turn the thrust smoothly; a step in it is a step in the attitude)."""

    d: float
    v0: float
    vp: float
    a: float
    t1: float
    t2: float
    t3: float

    @property
    def duration_s(self) -> float:
        return self.t1 + self.t2 + self.t3

    def at(self, t: np.ndarray):
        """(distance [m], speed [m/s], acceleration [m/s^2], jerk [m/s^3]) at times ``t`` [s]
        since the start."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration_s)
        t1, t2, t3 = self.t1, self.t2, self.t3
        s1, v1, a1, j1 = _ramp(np.minimum(t, t1), t1, self.v0, self.vp)
        d1 = (self.v0 + self.vp) * 0.5 * t1
        tc = np.clip(t - t1, 0.0, t2)
        td = np.clip(t - t1 - t2, 0.0, t3)
        s3, v3, a3, j3 = _ramp(td, t3, self.vp, 0.0)
        up, cruise = t <= t1, t <= t1 + t2
        s = np.where(up, s1, np.where(cruise, d1 + self.vp * tc, d1 + self.vp * t2 + s3))
        v = np.where(up, v1, np.where(cruise, self.vp, v3))
        a = np.where(up, a1, np.where(cruise, 0.0, a3))
        j = np.where(up, j1, np.where(cruise, 0.0, j3))
        return np.minimum(s, self.d), np.maximum(v, 0.0), a, j


def profile(d: float, v0: float, v_max: float, a: float) -> Profile:
    """The fastest :class:`Profile` over ``d`` [m] > 0 from speed ``v0`` to rest within
    ``v_max`` and the acceleration ``a``; ``v0`` is first cut to what can still stop within
    ``d`` and to ``v_max``. A raised-cosine ramp of dv at peak a takes 2 dv / a and covers the
    mean speed times that."""
    v0 = min(max(v0, 0.0), v_max, math.sqrt(a * d))
    vp = max(v0, min(v_max, math.sqrt(0.5 * (a * d + v0 * v0))))
    t1 = 2.0 * (vp - v0) / a
    t3 = 2.0 * vp / a
    d13 = 0.5 * (v0 + vp) * t1 + 0.5 * vp * t3
    t2 = max(0.0, d - d13) / vp if vp > 0 else 0.0
    return Profile(d, v0, vp, a, t1, t2, t3)


def straight_leg(
    p0_ned_m,
    p1_ned_m,
    limits: LegLimits,
    t0_s: float,
    yaw0_rad: float,
    yaw1_rad: float | None = None,
    v0_ned_m_s=None,
) -> Trajectory:
    """The leg p0 -> p1 [m, NED] from ``t0_s`` [s] within ``limits``, at rest at p1 at its end.

    ``v0_ned_m_s``: the vehicle's velocity now [m/s]; its part along the line (at least
    :data:`LEG_START_SPEED_M_S`) is the start speed. Yaw turns from ``yaw0_rad`` to
    ``yaw1_rad`` (None: keep yaw0) along the shorter arc in proportion to the distance flown,
    so the law that follows the nearest point and the laws that follow the time agree. A leg
    shorter than 1 mm is a hold at p1 with yaw1.
    """
    p0 = np.asarray(p0_ned_m, dtype=float)
    p1 = np.asarray(p1_ned_m, dtype=float)
    yaw1 = float(yaw0_rad if yaw1_rad is None else yaw1_rad)
    delta = p1 - p0
    d = float(np.linalg.norm(delta))
    if d < 1e-3:
        return Trajectory.hold(p1, wrap_angle(yaw1), t0_s)
    u = delta / d
    v_max, a = limits.along(u)
    v_along = 0.0 if v0_ned_m_s is None else float(np.dot(np.asarray(v0_ned_m_s, dtype=float), u))
    prof = profile(d, max(v_along, min(LEG_START_SPEED_M_S, v_max)), v_max, a)
    T = prof.duration_s
    dt = max(LEG_SAMPLE_S, T / LEG_MAX_SAMPLES)
    m = max(2, int(math.ceil(T / dt)) + 1)
    tau = np.linspace(0.0, T, m)
    s, v, acc, jerk = prof.at(tau)
    dyaw = wrap_angle(yaw1 - float(yaw0_rad))
    yaw = float(yaw0_rad) + dyaw * (s / d)
    pos = p0 + s[:, None] * u
    pos[-1] = p1  # exactly: the next leg starts here
    return Trajectory.from_arrays(t0_s + tau, pos, v[:, None] * u, acc[:, None] * u, jerk[:, None] * u, yaw)
