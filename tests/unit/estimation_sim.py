"""Synthetic sensors on a known trajectory for the estimator's tests (pure, seeded).

The trajectory: at rest for ``rest_s`` (level, yaw 0.3 rad, at z = 0), then a smooth flight: a
horizontal circle-like loop with climbs, rolling and pitching up to ~0.15 rad and turning in
yaw. Position and attitude are analytic; velocity, acceleration and body rate come from central
differences (h = 1e-4 s, errors ~1e-7). Sensors: specific force f = R^T (a - g e3) + bias +
noise, gyro = omega + bias + noise (white, density * sqrt(rate)), GPS position / velocity at
``gps_hz`` delayed by ``gps_lag_s``, baro z at every sample, magnetometer R^T m_ned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.estimation.samples import GpsSample, ImuSample
from sitl_common.rotation import unit_quat_rotation

G = 9.81
M_NED = np.array([0.21, 0.0, 0.42])


def _ramp(t, rest_s):
    u = max(0.0, t - rest_s)
    return 1.0 - math.exp(-0.5 * u * u)


def position(t, rest_s):
    r = _ramp(t, rest_s)
    w = 0.6
    return np.array(
        [3.0 * math.sin(w * t) * r, 3.0 * (1.0 - math.cos(w * t)) * r, -2.0 * r - 0.5 * math.sin(0.4 * t) * r]
    )


def euler(t, rest_s):
    r = _ramp(t, rest_s)
    return 0.15 * math.sin(1.3 * t) * r, 0.12 * math.cos(0.9 * t) * r, 0.3 + 0.4 * math.sin(0.25 * t) * r


def quat(t, rest_s):
    roll, pitch, yaw = euler(t, rest_s)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


@dataclass
class Truth:
    t_s: float
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    R: np.ndarray
    omega: np.ndarray


def truth(t, rest_s, h=1e-4):
    p0, pp, pm = position(t, rest_s), position(t + h, rest_s), position(t - h, rest_s)
    v = (pp - pm) / (2 * h)
    a = (pp - 2 * p0 + pm) / (h * h)
    R = unit_quat_rotation(quat(t, rest_s))
    Rd = (unit_quat_rotation(quat(t + h, rest_s)) - unit_quat_rotation(quat(t - h, rest_s))) / (2 * h)
    W = R.T @ Rd
    omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
    return Truth(t, p0, v, a, R, omega)


@dataclass
class SensorSpec:
    rate_hz: float = 200.0
    gyro_noise: float = 0.003  # rad/s/sqrt(Hz)
    accel_noise: float = 0.03  # m/s^2/sqrt(Hz)
    gyro_bias: tuple = (0.01, -0.008, 0.005)
    accel_bias: tuple = (0.05, -0.04, 0.08)
    mag_noise: float = 0.005
    baro_noise: float = 0.2
    gps_hz: float = 10.0
    gps_noise_h: float = 0.3
    gps_noise_v: float = 0.5
    gps_vel_noise: float = 0.1
    gps_lag_s: float = 0.0


def run(estimator, duration_s, spec: SensorSpec, seed: int, rest_s=2.0, home_alt=0.0, every=10, gps_jump=None):
    """Feed ``estimator`` (an :class:`autopilot.estimation.estimator.Estimator`) for
    ``duration_s``; returns [(truth, estimator.ekf snapshot (p, v, R, P))] every ``every`` samples
    after the first GPS fix. ``gps_jump`` = (t_s, offset NED [m]): every fix from t_s on is off by it."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / spec.rate_hz
    sg, sa = spec.gyro_noise * math.sqrt(spec.rate_hz), spec.accel_noise * math.sqrt(spec.rate_hz)
    gps_every = int(round(spec.rate_hz / spec.gps_hz))
    lag_n = int(round(spec.gps_lag_s * spec.rate_hz))
    pending = []
    out = []
    n = int(round(duration_s * spec.rate_hz))
    for k in range(n + 1):
        t = k * dt
        tr = truth(t, rest_s)
        f = tr.R.T @ (tr.a - np.array([0.0, 0.0, G])) + spec.accel_bias + sa * rng.standard_normal(3)
        w = tr.omega + spec.gyro_bias + sg * rng.standard_normal(3)
        mag = tr.R.T @ M_NED + spec.mag_noise * rng.standard_normal(3)
        alt = home_alt - tr.p[2] + spec.baro_noise * rng.standard_normal()
        s = ImuSample(int(round(t * 1e6)), tuple(f), tuple(w), tuple(mag), float(alt))
        estimator.on_imu(t, s, at_rest=t < rest_s)
        if k % gps_every == 0:
            noise = np.array([spec.gps_noise_h, spec.gps_noise_h, spec.gps_noise_v]) * rng.standard_normal(3)
            pos = tr.p + noise
            if gps_jump is not None and t >= gps_jump[0]:
                pos = pos + np.asarray(gps_jump[1])
            vel = tr.v + spec.gps_vel_noise * rng.standard_normal(3)
            g = GpsSample(s.time_usec, tuple(pos), tuple(vel), spec.gps_noise_h, spec.gps_noise_v, True)
            pending.append((k + lag_n, g))
        while pending and pending[0][0] <= k:
            estimator.on_gps(t, pending.pop(0)[1])
        if estimator.gps_init and k % every == 0:
            e = estimator.ekf
            out.append((tr, (e.p.copy(), e.v.copy(), e.R.copy(), e.P.copy())))
    return out
