"""Frames and attitude helpers shared by both processes.

Convention (fixed for the whole project): inertial frame NED, body frame FRD; the unit
quaternion ``q_wxyz`` is scalar-first and rotates body FRD -> NED, as MAVLink's; ``R`` is the
matching rotation matrix, ``v_ned = R v_frd``.
"""

from __future__ import annotations

import math

import numpy as np

from sitl_common.jit import njit


@njit
def rotation_entries(w, x, y, z):
    """The nine entries (row major: r00, r01, r02, r10, .., r22) of the rotation body -> NED of
    the unit quaternion [w, x, y, z] (not normalised here). The one place the formula is written:
    every kernel that needs R of a quaternion (physics, HIL adapter, estimator, laws) calls it."""
    return (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )


@njit
def fill_rotation(w, x, y, z, R):
    """``R`` (3, 3) in place: the rotation body -> NED of the unit quaternion [w, x, y, z]
    (not normalised here: for callers that keep it unit, without an allocation)."""
    r = rotation_entries(w, x, y, z)
    R[0, 0] = r[0]
    R[0, 1] = r[1]
    R[0, 2] = r[2]
    R[1, 0] = r[3]
    R[1, 1] = r[4]
    R[1, 2] = r[5]
    R[2, 0] = r[6]
    R[2, 1] = r[7]
    R[2, 2] = r[8]


@njit
def unit_quat_rotation(q_wxyz):
    """Rotation matrix body -> NED, shape (3, 3), of a float64 quaternion the caller keeps unit."""
    R = np.empty((3, 3))
    fill_rotation(q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3], R)
    return R


@njit
def rotation_of_quat(q_wxyz):
    """Rotation matrix body -> NED of a float64 scalar-first quaternion (normalised here), shape (3, 3).

    Raises ValueError when the quaternion has zero or non-finite norm.
    """
    nrm = math.sqrt(q_wxyz[0] ** 2 + q_wxyz[1] ** 2 + q_wxyz[2] ** 2 + q_wxyz[3] ** 2)
    if not (nrm > 0.0 and nrm < math.inf):
        raise ValueError("quaternion has zero or non-finite norm")
    R = np.empty((3, 3))
    fill_rotation(q_wxyz[0] / nrm, q_wxyz[1] / nrm, q_wxyz[2] / nrm, q_wxyz[3] / nrm, R)
    return R


def quat_to_rotation(q_wxyz) -> np.ndarray:
    """Rotation matrix body -> NED, shape (3, 3), of a scalar-first quaternion given as any
    sequence of four numbers (normalised here; ValueError for zero or non-finite norm)."""
    return rotation_of_quat(np.asarray(q_wxyz, dtype=np.float64))


def yaw_of(q_wxyz) -> float:
    """Heading psi [rad] of a body -> NED quaternion (ZYX Euler yaw), in (-pi, pi]."""
    w, x, y, z = (float(c) for c in q_wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def euler_zyx(q_wxyz) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad], ZYX Euler angles of a body -> NED quaternion (MAVLink ATTITUDE)."""
    w, x, y, z = (float(c) for c in q_wxyz)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def ned_to_frd(qw, qx, qy, qz, ux, uy, uz) -> tuple[float, float, float]:
    """R^T u for the unit quaternion q (body -> NED): the NED vector u in body FRD, plain floats."""
    # t = 2 (q_v x u); R^T u = u - qw t + q_v x t  (the conjugate rotation)
    tx = 2.0 * (qy * uz - qz * uy)
    ty = 2.0 * (qz * ux - qx * uz)
    tz = 2.0 * (qx * uy - qy * ux)
    return (
        ux - qw * tx + (qy * tz - qz * ty),
        uy - qw * ty + (qz * tx - qx * tz),
        uz - qw * tz + (qx * ty - qy * tx),
    )
