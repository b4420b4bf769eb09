"""Rigid-body pieces of eq. (1): attitude kinematics and Euler's rotation equation.

Eq. (1), NED inertial, FRD body, R body -> NED::

    x' = v
    R' = R hat(omega)                                   (attitude kept as a quaternion)
    m v' = m g e3 - f R e3 + f_a + F_t                  (forces: simulator.physics.integrator)
    J omega' + omega x J omega = tau

Attitude representation: a unit quaternion q = [w, x, y, z] (scalar first, body -> NED) whose
derivative q' = 1/2 q (x) [0, omega] is integrated *inside* RK4 together with x, v, omega, and
renormalised after every step. Why this and not an exponential-map update: omega changes within
a step (gyroscopic coupling, torque), and integrating q with the same RK4 stages as omega keeps
the whole step fourth-order; an exponential update with a single omega would be first-order in
the coupling unless replaced by a commutator-free Lie-group scheme, which is more code for no
measurable gain at 1 kHz. The norm error RK4 introduces per step is O(dt^5) and the
renormalisation removes it, so the attitude stays orthonormal to round-off (tested over 100 s
of tumbling). The derivative also normalises the stage quaternion before building R, so forces
are never computed with a non-orthonormal R.

All functions are scalar kernels (numba-compiled via ``sitl_common.jit.njit``) returning tuples,
so the integrator composes them without allocating.
"""

from __future__ import annotations

import math

from simulator.physics.layout import P_INERTIA, P_INERTIA_INV
from sitl_common.jit import njit
from sitl_common.rotation import rotation_entries


@njit
def normalised_quaternion(qw, qx, qy, qz):
    """q / |q|; the identity for a zero quaternion (which only a corrupted state produces)."""
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if n == 0.0:
        return 1.0, 0.0, 0.0, 0.0
    return qw / n, qx / n, qy / n, qz / n


@njit
def rotate_body_to_ned(qw, qx, qy, qz, ux, uy, uz):
    """R u for the unit quaternion q (body -> NED)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(qw, qx, qy, qz)
    return (
        r00 * ux + r01 * uy + r02 * uz,
        r10 * ux + r11 * uy + r12 * uz,
        r20 * ux + r21 * uy + r22 * uz,
    )


@njit
def rotate_ned_to_body(qw, qx, qy, qz, ux, uy, uz):
    """R^T u for the unit quaternion q (body -> NED)."""
    return rotate_body_to_ned(qw, -qx, -qy, -qz, ux, uy, uz)


@njit
def body_z_axis_ned(qw, qx, qy, qz):
    """R e3: the body z axis (down in FRD) expressed in NED; thrust acts along its negative."""
    return (
        2.0 * (qx * qz + qw * qy),
        2.0 * (qy * qz - qw * qx),
        1.0 - 2.0 * (qx * qx + qy * qy),
    )


@njit
def quaternion_derivative(qw, qx, qy, qz, wx, wy, wz):
    """q' = 1/2 q (x) [0, omega], omega in body FRD: the quaternion form of R' = R hat(omega)."""
    return (
        0.5 * (-qx * wx - qy * wy - qz * wz),
        0.5 * (qw * wx + qy * wz - qz * wy),
        0.5 * (qw * wy - qx * wz + qz * wx),
        0.5 * (qw * wz + qx * wy - qy * wx),
    )


@njit
def angular_acceleration(wx, wy, wz, tx, ty, tz, params):
    """Eq. (1), last row: omega' = J^-1 (tau - omega x J omega), body FRD [rad/s^2].

    J and J^-1 are read from ``params`` (row major at P_INERTIA and P_INERTIA_INV).
    """
    j = P_INERTIA
    hx = params[j + 0] * wx + params[j + 1] * wy + params[j + 2] * wz
    hy = params[j + 3] * wx + params[j + 4] * wy + params[j + 5] * wz
    hz = params[j + 6] * wx + params[j + 7] * wy + params[j + 8] * wz
    # tau - omega x (J omega)
    rx = tx - (wy * hz - wz * hy)
    ry = ty - (wz * hx - wx * hz)
    rz = tz - (wx * hy - wy * hx)
    k = P_INERTIA_INV
    return (
        params[k + 0] * rx + params[k + 1] * ry + params[k + 2] * rz,
        params[k + 3] * rx + params[k + 4] * ry + params[k + 5] * rz,
        params[k + 6] * rx + params[k + 7] * ry + params[k + 8] * rz,
    )
