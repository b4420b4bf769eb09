"""Angular-rate feed-forward for the paper's attitude law (beyond the paper, issue 19; derivation in
docs/torque-rejection.md section 6).

Eq. (15) sets ``w_d = k_R e_R``: to turn at a rate ``Omega`` the body needs a standing attitude error
``|e_R| = |Omega| / k_R`` (and behind it a lagging thrust vector). Lee's geometric law tracks the
desired attitude's own rate ``Omega_d`` (``R_d' = R_d hat(Omega_d)``); here it is added to eq. (15):

    w_d = k_R e_R + R_e Omega_d,      R_e = R^T R_d                                     (RF-1)

(``R_e Omega_d`` is ``Omega_d`` expressed in the body frame). ``Omega_d`` is the finite difference of
a reference attitude ``R_ref`` over one control period, low-passed at ``w_f``:

    Omega_raw = log(R_ref,prev^T R_ref)^vee / dt,   Omega_d += (1 - exp(-w_f dt)) (Omega_raw - Omega_d)  (RF-2)

with its norm bounded by ``w_max`` [rad/s]. The caller chooses ``R_ref`` (paper-adaptive: the attitude
of a_d's feed-forward part, docs/torque-rejection.md section 6) and passes it as ``R_d`` here.
Pure functions on arrays (no state besides the caller's memory slices); frames: ``R``, ``R_d`` body
FRD -> NED, ``Omega_d`` in the frame of ``R_d``.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.laws.so3 import log_so3
from sitl_common.jit import njit


@njit
def desired_rate_update(rd_prev, wd, ready, R_d, dt_s, alpha, w_max_rad_s):
    """(RF-2) in place: ``rd_prev`` (9,) the previous R_d row-major, ``wd`` (3,) the low-passed
    Omega_d [rad/s]; ``ready`` > 0 once ``rd_prev`` holds a previous R_d. Stores this R_d.

    Returns 1.0 (the new value of ``ready``).
    """
    if ready > 0.0:
        D = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                D[i, j] = rd_prev[i] * R_d[0, j] + rd_prev[3 + i] * R_d[1, j] + rd_prev[6 + i] * R_d[2, j]
        step = log_so3(D)
        for i in range(3):
            wd[i] += alpha * (step[i] / dt_s - wd[i])
        n = math.sqrt(wd[0] ** 2 + wd[1] ** 2 + wd[2] ** 2)
        if n > w_max_rad_s:
            for i in range(3):
                wd[i] *= w_max_rad_s / n
    for i in range(3):
        for j in range(3):
            rd_prev[3 * i + j] = R_d[i, j]
    return 1.0


@njit
def rate_feedforward_torque(R, R_d, wd, inertia_kg_m2, k_w, scale, tau_frd_nm):
    """Add (RF-1)'s extra term to eq. (16)'s torque in place: ``tau += scale J k_w R_e Omega_d``
    [N m], body FRD (eq. (15) is linear in w_d, so the term adds). ``scale`` in [0, 1]."""
    w_b = np.empty(3)
    for i in range(3):
        # (R^T R_d Omega_d)_i
        s = 0.0
        for j in range(3):
            s += (R[0, i] * R_d[0, j] + R[1, i] * R_d[1, j] + R[2, i] * R_d[2, j]) * wd[j]
        w_b[i] = s
    J = inertia_kg_m2
    for i in range(3):
        tau_frd_nm[i] += scale * k_w * (J[i, 0] * w_b[0] + J[i, 1] * w_b[1] + J[i, 2] * w_b[2])
