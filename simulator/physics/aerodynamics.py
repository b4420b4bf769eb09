"""Aerodynamic drag, eq. (4): f_a = -(mu1 |va| + mu2 |va|^2) va / |va|.

va = v - wind is the airspeed (NED); the paper writes eq. (4) with the ground velocity v, which
is the same thing in still air. The wind is a constant NED vector set by the scenario. The force
is zero at va = 0 (the direction is undefined there but the magnitude vanishes).
mu1 [N s/m], mu2 [N s^2/m^2]; the paper's eq. (31) values are in ``VehicleConfig``.

Rotational aerodynamic damping (not in the paper; issue 20): ``tau_d = -diag(c_x, c_y, c_z) omega``,
body FRD [N m], c in N m s/rad (``layout.P_ROT_DAMP``, ``SIM_ROT_DAMP_XY`` / ``SIM_ROT_DAMP_Z``;
0 = off, the default). It is what makes a vehicle that lost a rotor reach a steady spin rate
(Mueller & D'Andrea, ICRA 2014: the yaw rate at which the propellers' reaction torque is balanced
by tau_d) instead of spinning up for ever. The value the rotor-loss scenarios use and where it
comes from are in docs/rotor-loss.md (yaw: mu1 d^2, eq. (31)'s linear rotor drag carried at each hub).
"""

from __future__ import annotations

import math

from simulator.physics.layout import P_DRAG_MU1, P_DRAG_MU2, P_ROT_DAMP, P_WIND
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


@njit
def rotational_damping(wx, wy, wz, params):
    """-diag(c) omega, body FRD [N m], for omega in body FRD [rad/s] (module docstring)."""
    return -params[P_ROT_DAMP + 0] * wx, -params[P_ROT_DAMP + 1] * wy, -params[P_ROT_DAMP + 2] * wz
