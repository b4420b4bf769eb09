"""The paths the commander flies by itself (takeoff, landing): straight lines at constant speed."""

from __future__ import annotations

import math

import numpy as np

from autopilot.laws.trajectory import Trajectory

PATH_SAMPLE_S = 0.05


def ramp_path(p0, p1, speed_m_s: float, t0_s: float, yaw_rad: float) -> Trajectory:
    """Straight path p0 -> p1 [m, NED] at constant speed [m/s] from t0 [s]; at rest at the end.

    Constant speed from the first sample on, not a smooth start: the paper's reference is the
    path point nearest the vehicle (eq. 9), and a path that starts at rest where the vehicle is
    gives v_1 = 0 there, so the vehicle would never set off.
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    d_vec = p1 - p0
    d = float(np.linalg.norm(d_vec))
    if d < 1e-6:
        return Trajectory.hold(p1, yaw_rad, t0_s)
    T = d / speed_m_s
    m = max(2, int(math.ceil(T / PATH_SAMPLE_S)) + 1)
    tau = np.linspace(0.0, T, m)
    pos = p0 + (tau / T)[:, None] * d_vec
    vel = np.repeat((d_vec * (speed_m_s / d))[None, :], m, axis=0)
    vel[-1] = 0.0
    return Trajectory.from_arrays(t0_s + tau, pos, vel, np.zeros((m, 3)), None, np.full(m, yaw_rad))
