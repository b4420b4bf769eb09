"""Frames and attitude helpers shared by both processes.

Convention (fixed for the whole project): inertial frame NED, body frame FRD; the unit
quaternion ``q_wxyz`` is scalar-first and rotates body FRD -> NED, as MAVLink's; ``R`` is the
matching rotation matrix, ``v_ned = R v_frd``.
"""

from __future__ import annotations

import math

import numpy as np


def quat_to_rotation(q_wxyz) -> np.ndarray:
    """Rotation matrix body -> NED, shape (3, 3), of a scalar-first quaternion (normalised here)."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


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
