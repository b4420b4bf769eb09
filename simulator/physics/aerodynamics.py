"""Aerodynamic drag, eq. (4): f_a = -(mu1 |va| + mu2 |va|^2) va / |va|.

va = v - wind is the airspeed (NED); the paper writes eq. (4) with the ground velocity v, which
is the same thing in still air. The wind is a constant NED vector set by the scenario. The force
is zero at va = 0 (the direction is undefined there but the magnitude vanishes).
mu1 [N s/m], mu2 [N s^2/m^2]; the paper's eq. (31) values are in ``VehicleConfig``.
"""

from __future__ import annotations

import math

from simulator.physics.layout import P_DRAG_MU1, P_DRAG_MU2, P_WIND
from sitl_common.jit import njit


@njit
def drag_force(vx, vy, vz, params):
    """Eq. (4) drag force, NED [N], for ground velocity v (NED, m/s) and the wind in ``params``."""
    ax = vx - params[P_WIND + 0]
    ay = vy - params[P_WIND + 1]
    az = vz - params[P_WIND + 2]
    speed = math.sqrt(ax * ax + ay * ay + az * az)
    if speed == 0.0:
        return 0.0, 0.0, 0.0
    # -(mu1 s + mu2 s^2) va / s = -(mu1 + mu2 s) va
    k = -(params[P_DRAG_MU1] + params[P_DRAG_MU2] * speed)
    return k * ax, k * ay, k * az
