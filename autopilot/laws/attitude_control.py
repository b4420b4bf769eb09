"""Attitude control of the paper, eq. (12)-(17).

``R_e = R^T R_d`` (eq. 12, ``R_c^{-1} = R^T``), ``e_R = log(R_e)^vee`` (eq. 14, axis * angle,
angle in [0, pi]), ``w_d = k_R e_R``, ``e_w = w_d - w`` (eq. 15), ``w_d' = k_w e_w`` and
``tau = J w_d' + w x J w`` (eq. 16), i.e. eq. (17). ``e_R``, ``w`` and ``tau`` are in body FRD.

Unlike the geometric controller of Lee et al. (``1/2 (R_d^T R - R^T R_d)^vee``, which vanishes
again at 180 deg), the logarithm keeps the full angle, so the restoring rate grows up to pi k_R.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.laws.so3 import log_so3
from sitl_common.jit import njit


@njit
def attitude_control(R, omega_frd_rad_s, R_d, inertia_kg_m2, k_R, k_w):
    """Eq. (12)-(17).

    Args:
        R: current attitude, body FRD -> NED, (3, 3).
        omega_frd_rad_s: body rate [rad/s], (3,).
        R_d: desired attitude, body FRD -> NED, (3, 3).
        inertia_kg_m2: J [kg m^2], (3, 3), body FRD.
        k_R: attitude gain [1/s]; k_w: rate gain [1/s].

    Returns:
        (torque_frd_nm (3,), e_R (3,) [rad], attitude error angle [rad] in [0, pi]).
    """
    R_e = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R_e[i, j] = R[0, i] * R_d[0, j] + R[1, i] * R_d[1, j] + R[2, i] * R_d[2, j]  # eq. (12)
    e_R = log_so3(R_e)  # eq. (14)
    angle = math.sqrt(e_R[0] ** 2 + e_R[1] ** 2 + e_R[2] ** 2)
    w = omega_frd_rad_s
    w_dot_d = np.empty(3)
    for i in range(3):
        w_dot_d[i] = k_w * (k_R * e_R[i] - w[i])  # eq. (15), w_d = k_R e_R
    J = inertia_kg_m2
    Jw = np.empty(3)
    tau = np.empty(3)
    for i in range(3):
        Jw[i] = J[i, 0] * w[0] + J[i, 1] * w[1] + J[i, 2] * w[2]
        tau[i] = J[i, 0] * w_dot_d[0] + J[i, 1] * w_dot_d[1] + J[i, 2] * w_dot_d[2]  # eq. (16)
    tau[0] += w[1] * Jw[2] - w[2] * Jw[1]
    tau[1] += w[2] * Jw[0] - w[0] * Jw[2]
    tau[2] += w[0] * Jw[1] - w[1] * Jw[0]
    return tau, e_R, angle
