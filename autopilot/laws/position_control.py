"""Position control, eq. (19)-(20), and the desired attitude, eq. (10)-(11), of the paper.

Frames: inertial NED (e3 = [0, 0, 1] points down), body FRD. The rotor thrust f acts along
-b3 (the body z axis points down), so the translational dynamics are
``m v' = m g e3 - f R e3 + f_a + F_t`` and a thrust vector ``f b3 = m (g e3 - a_d)`` makes
``v' = a_d`` in the absence of disturbances. At hover (``a_d = 0``) this gives ``f = m g`` and
``b3 = e3``: level, body z down.

All functions are :func:`sitl_common.jit.njit` kernels over float64 arrays of shape (3,) or (3, 3).
"""

from __future__ import annotations

import math

import numpy as np

from sitl_common.jit import njit

# Below this thrust-vector norm [N] the direction b3d is meaningless (free-fall demand).
_MIN_FORCE_N = 1e-9
# Below this |b3d x b1d| the heading cannot fix b2d (thrust axis horizontal along the heading).
_MIN_CROSS = 1e-6


@njit
def thrust_vector(v1_ned_m_s, velocity_ned_m_s, mass_kg, gravity_m_s2, k_v, accel_bias_ned_m_s2):
    """Eq. (19)-(20): the force the rotors should produce, ``m (g e3 - a_d)`` [N] in NED.

    ``e_v = v1 - v`` (eq. 19, ``v1`` is the differential trajectory's desired velocity of eq. 9),
    ``a_d = k_v e_v + accel_bias`` [m/s^2]. ``accel_bias`` is zero for the paper's law; the
    adaptive extension feeds its integral term through it.

    Returns:
        (force_ned_n (3,), a_d_ned_m_s2 (3,)).
    """
    a_d = np.empty(3)
    force = np.empty(3)
    for i in range(3):
        a_d[i] = k_v * (v1_ned_m_s[i] - velocity_ned_m_s[i]) + accel_bias_ned_m_s2[i]
    force[0] = -mass_kg * a_d[0]
    force[1] = -mass_kg * a_d[1]
    force[2] = mass_kg * (gravity_m_s2 - a_d[2])
    return force, a_d


@njit
def thrust_and_axis(force_ned_n, R):
    """Eq. (20): ``f_d = ||F||``, ``b3d = F / ||F||`` [N, unit vector in NED].

    When ``F`` vanishes (a free-fall demand) no thrust is wanted and no axis is implied: the
    current body axis ``R e3`` is returned so that the attitude loop asks for nothing.
    """
    f_d = math.sqrt(force_ned_n[0] ** 2 + force_ned_n[1] ** 2 + force_ned_n[2] ** 2)
    b3d = np.empty(3)
    if f_d < _MIN_FORCE_N:
        for i in range(3):
            b3d[i] = R[i, 2]
        return 0.0, b3d
    for i in range(3):
        b3d[i] = force_ned_n[i] / f_d
    return f_d, b3d


@njit
def projected_thrust(force_ned_n, R):
    """Thrust option: the demand projected on the current thrust axis, ``F . (R e3)`` [N], >= 0.

    The paper uses ``f_d = ||F||`` whatever the attitude; the projection gives no thrust while
    the body axis is far from ``b3d`` (e.g. upside down) and equals ``f_d`` when aligned.
    """
    f = force_ned_n[0] * R[0, 2] + force_ned_n[1] * R[1, 2] + force_ned_n[2] * R[2, 2]
    return f if f > 0.0 else 0.0


@njit
def desired_attitude(b3d, yaw_rad):
    """Eq. (10)-(11): ``R_d = [b1d', b2d, b3d]`` from the thrust axis and the desired yaw.

    ``b1d = [cos psi, sin psi, 0]``, ``b2d = b3d x b1d / ||.||``, ``b1d' = b2d x b3d``.
    If ``b3d`` is parallel to ``b1d`` (thrust axis horizontal along the heading) the cross
    product carries no direction; ``b2d`` is then taken horizontal, ``e3 x b1d``, which is the
    limit of the regular case approached from the upright side (a vehicle pitching nose up or
    nose down towards 90 deg about its body y axis).

    Returns:
        R_d (3, 3), body FRD -> NED, a proper rotation.
    """
    c = math.cos(yaw_rad)
    s = math.sin(yaw_rad)
    # b2d = b3d x b1d with b1d = (c, s, 0)
    b2x = -b3d[2] * s
    b2y = b3d[2] * c
    b2z = b3d[0] * s - b3d[1] * c
    n = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    if n < _MIN_CROSS:
        b2x, b2y, b2z, n = -s, c, 0.0, 1.0
    b2x /= n
    b2y /= n
    b2z /= n
    R_d = np.empty((3, 3))
    # b1d' = b2d x b3d
    R_d[0, 0] = b2y * b3d[2] - b2z * b3d[1]
    R_d[1, 0] = b2z * b3d[0] - b2x * b3d[2]
    R_d[2, 0] = b2x * b3d[1] - b2y * b3d[0]
    R_d[0, 1] = b2x
    R_d[1, 1] = b2y
    R_d[2, 1] = b2z
    for i in range(3):
        R_d[i, 2] = b3d[i]
    return R_d


@njit
def position_control(
    v1_ned_m_s, velocity_ned_m_s, R, yaw_rad, mass_kg, gravity_m_s2, k_v, accel_bias_ned_m_s2, project_thrust
):
    """Eq. (19)-(20) and (10)-(11) in one call.

    Args:
        v1_ned_m_s: desired velocity of eq. (9) [m/s], NED.
        velocity_ned_m_s: measured velocity [m/s], NED.
        R: current attitude, body FRD -> NED (used by the thrust projection and the
            free-fall fallback only).
        yaw_rad: psi_d [rad] (eq. 11).
        mass_kg, gravity_m_s2: the model the controller assumes.
        k_v: velocity gain [1/s].
        accel_bias_ned_m_s2: added to ``a_d`` (zeros for the paper's law).
        project_thrust: False: ``f = f_d`` (paper); True: ``f = max(0, F . R e3)``.

    Returns:
        (thrust_n, R_d (3, 3), a_d_ned_m_s2 (3,)).
    """
    force, a_d = thrust_vector(v1_ned_m_s, velocity_ned_m_s, mass_kg, gravity_m_s2, k_v, accel_bias_ned_m_s2)
    f_d, b3d = thrust_and_axis(force, R)
    R_d = desired_attitude(b3d, yaw_rad)
    f = projected_thrust(force, R) if project_thrust else f_d
    return f, R_d, a_d
