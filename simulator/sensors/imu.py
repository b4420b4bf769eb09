"""The IMU's two triads, gyroscope and accelerometer: white noise, bias random walk, scale error.

Pure: no sockets, no clocks; the noise comes from the caller's numpy ``Generator``. Body FRD.
A reading of the truth u sampled every dt [s] is ``(1 + scale) u + b + n``, with n white and
Gaussian, std ``density / sqrt(dt)`` (density per sqrt(Hz): std = density * sqrt(rate)), and the
bias b a random walk, ``b += bias_rw * sqrt(dt) * N(0, 1)`` per sample (b(t) has the standard
deviation ``bias_rw * sqrt(t)``), starting at zero.
"""

from __future__ import annotations

import math

GYRO_FULL_SCALE_RAD_S = 2000.0 * math.pi / 180.0  # 2000 deg/s, the usual largest range
ACCEL_FULL_SCALE_M_S2 = 16.0 * 9.80665  # 16 g
GYRO_WRONG_OFFSET_RAD_S = 0.1  # FAILURE_TYPE_WRONG: a constant 0.1 rad/s (5.7 deg/s) on each axis
ACCEL_WRONG_OFFSET_M_S2 = 1.0  # FAILURE_TYPE_WRONG: a constant 1 m/s^2 on each axis


class Triad:
    """One three-axis inertial sensor (see the module docstring).

    Args:
        full_scale: the range [unit] garbage is drawn from (uniform in +-full_scale).
        wrong_offset: what FAILURE_TYPE_WRONG adds to each axis [unit].
    """

    def __init__(self, full_scale: float, wrong_offset: float):
        self.full_scale = float(full_scale)
        self.wrong_offset = float(wrong_offset)
        self.density = self.bias_rw = self.scale = 0.0
        self.bias = [0.0, 0.0, 0.0]

    def configure(self, density: float, bias_rw: float, scale: float) -> None:
        self.density, self.bias_rw, self.scale = float(density), float(bias_rw), float(scale)

    @property
    def ideal(self) -> bool:
        return self.density == 0.0 and self.bias_rw == 0.0 and self.scale == 0.0 and self.bias == [0.0, 0.0, 0.0]

    def measure(self, truth, dt_s: float, rng) -> tuple:
        """The reading of ``truth`` (3 floats) sampled ``dt_s`` after the previous one."""
        if self.ideal:
            return tuple(truth)
        k = 1.0 + self.scale
        b = self.bias
        if self.bias_rw > 0.0:
            step = self.bias_rw * math.sqrt(dt_s)
            w = rng.standard_normal(3).tolist()
            b[0] += step * w[0]
            b[1] += step * w[1]
            b[2] += step * w[2]
        if self.density > 0.0:
            sigma = self.density / math.sqrt(dt_s)
            n = rng.standard_normal(3).tolist()
            return (
                k * truth[0] + b[0] + sigma * n[0],
                k * truth[1] + b[1] + sigma * n[1],
                k * truth[2] + b[2] + sigma * n[2],
            )
        return (k * truth[0] + b[0], k * truth[1] + b[1], k * truth[2] + b[2])

    def garbage(self, rng) -> tuple:
        return tuple(rng.uniform(-self.full_scale, self.full_scale, 3).tolist())

    def wrong(self, value) -> tuple:
        o = self.wrong_offset
        return (value[0] + o, value[1] + o, value[2] + o)


def gyroscope() -> Triad:
    return Triad(GYRO_FULL_SCALE_RAD_S, GYRO_WRONG_OFFSET_RAD_S)


def accelerometer() -> Triad:
    return Triad(ACCEL_FULL_SCALE_M_S2, ACCEL_WRONG_OFFSET_M_S2)
