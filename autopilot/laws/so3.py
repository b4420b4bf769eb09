"""Rotations: hat/vee (eq. 2, corrected), exponential and logarithm maps (eq. 13-14), quaternions.

Every function is an njit kernel over float64 numpy arrays (see :mod:`sitl_common.jit`); pass
``np.ndarray`` arguments, not lists or tuples. Conventions: a rotation matrix ``R`` maps body FRD
to NED (``v_ned = R v_frd``); quaternions are scalar first ``[w, x, y, z]`` (MAVLink's order; note
that ``scipy.spatial.transform.Rotation`` is scalar last); a rotation vector ``phi = axis * angle``
[rad]. Quaternion -> matrix: :mod:`sitl_common.rotation` (one kernel for both processes).

Paper erratum 2: the printed hat map of eq. (2) has ``w1`` in entry (2, 1); the skew-symmetric
matrix with ``hat(a) b = a x b`` has ``w3`` there. This module implements the standard one.
"""

from __future__ import annotations

import math

import numpy as np

from sitl_common.jit import njit

# Below this angle [rad] the exp/log coefficients use their Taylor series: the closed forms
# divide by theta (or theta^2) and lose digits; the series' first omitted term is ~theta^6.
_SMALL_ANGLE_RAD = 1e-4
# Above pi minus this margin the rotation axis comes from the symmetric part of R: the
# antisymmetric part is sin(theta) * hat(axis) and vanishes at pi. Either way is accurate in
# between; a wide margin keeps the symmetric branch far from its own degeneracy at theta = 0.
_NEAR_PI_COS = -0.5  # cos(theta) below this (theta > 120 deg): symmetric-part branch


@njit
def hat(w):
    """Eq. (2) (corrected): the skew matrix with ``hat(w) @ b == cross(w, b)``, shape (3, 3)."""
    out = np.empty((3, 3))
    out[0, 0] = 0.0
    out[0, 1] = -w[2]
    out[0, 2] = w[1]
    out[1, 0] = w[2]
    out[1, 1] = 0.0
    out[1, 2] = -w[0]
    out[2, 0] = -w[1]
    out[2, 1] = w[0]
    out[2, 2] = 0.0
    return out


@njit
def vee(W):
    """Inverse of :func:`hat` for a skew matrix: ``[W[2,1], W[0,2], W[1,0]]``, shape (3,).

    No skew check is made (hot path); to extract the skew part of a general matrix, pass
    ``0.5 * (W - W.T)``."""
    out = np.empty(3)
    out[0] = W[2, 1]
    out[1] = W[0, 2]
    out[2] = W[1, 0]
    return out


@njit
def exp_so3(phi):
    """Eq. (13), Rodrigues: ``R = I + sin(t) K + (1 - cos t) K^2`` with ``K = hat(phi / t)``,
    ``t = |phi|`` [rad]. Written as ``I + A hat(phi) + B hat(phi)^2`` so that theta -> 0 is
    handled by the series of A = sin t / t and B = (1 - cos t) / t^2. Shape (3, 3)."""
    x = phi[0]
    y = phi[1]
    z = phi[2]
    t2 = x * x + y * y + z * z
    t = math.sqrt(t2)
    if t < _SMALL_ANGLE_RAD:
        a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    else:
        a = math.sin(t) / t
        s = math.sin(0.5 * t)
        b = 2.0 * s * s / t2  # (1 - cos t) without the cancellation near small t
    R = np.empty((3, 3))
    # hat(phi)^2 = phi phi^T - t^2 I
    R[0, 0] = 1.0 + b * (x * x - t2)
    R[1, 1] = 1.0 + b * (y * y - t2)
    R[2, 2] = 1.0 + b * (z * z - t2)
    R[0, 1] = -a * z + b * x * y
    R[1, 0] = a * z + b * x * y
    R[0, 2] = a * y + b * x * z
    R[2, 0] = -a * y + b * x * z
    R[1, 2] = -a * x + b * y * z
    R[2, 1] = a * x + b * y * z
    return R


@njit
def _cos_sin_parts(R):
    """``(cos t, sin(t) axis_x, _y, _z, sin t)`` of the rotation ``R``: cos from the trace
    (clipped to [-1, 1]), ``sin(t) axis`` from the antisymmetric part."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    c = min(1.0, max(-1.0, c))
    sx = 0.5 * (R[2, 1] - R[1, 2])
    sy = 0.5 * (R[0, 2] - R[2, 0])
    sz = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(sx * sx + sy * sy + sz * sz)
    return c, sx, sy, sz, s


@njit
def rotation_angle(R):
    """Angle [rad] in [0, pi] of the rotation ``R``.

    ``atan2(sin, cos)`` with ``sin`` from the antisymmetric part and ``cos = (tr R - 1) / 2``
    clipped to [-1, 1]: accurate at both ends, where ``arccos`` alone loses half the digits.
    """
    c, sx, sy, sz, s = _cos_sin_parts(R)
    return math.atan2(s, c)


@njit
def log_so3(R):
    """Eq. (14): ``log(R)^vee = axis * angle`` [rad], angle in [0, pi], shape (3,).

    * angle near 0: ``vee(R - R^T) / 2 = sin(t) axis``, scaled by ``t / sin t`` (series below
      1e-4 rad);
    * angle above 120 deg: ``sin t`` -> 0 near pi, so the axis comes from the symmetric part,
      ``(R + R^T) / 2 - cos(t) I = (1 - cos t) axis axis^T``: the column with the largest
      diagonal entry (the axis' largest component, >= 1/sqrt(3)) gives the axis up to sign, and
      the sign is that of ``sin(t) axis`` from the antisymmetric part. At exactly pi both signs
      are the same rotation; the one with the largest component positive is returned.
    """
    c, sx, sy, sz, s = _cos_sin_parts(R)
    t = math.atan2(s, c)
    out = np.empty(3)
    if c > _NEAR_PI_COS:
        if t < _SMALL_ANGLE_RAD:
            k = 1.0 + t * t / 6.0 + 7.0 * t * t * t * t / 360.0  # t / sin t
        else:
            k = t / s
        out[0] = k * sx
        out[1] = k * sy
        out[2] = k * sz
        return out
    # (S - c I) / (1 - c) = axis axis^T, S the symmetric part of R
    one_minus_c = 1.0 - c
    d0 = (R[0, 0] - c) / one_minus_c
    d1 = (R[1, 1] - c) / one_minus_c
    d2 = (R[2, 2] - c) / one_minus_c
    if d0 >= d1 and d0 >= d2:
        a0 = math.sqrt(max(d0, 0.0))
        a1 = 0.5 * (R[0, 1] + R[1, 0]) / one_minus_c / a0
        a2 = 0.5 * (R[0, 2] + R[2, 0]) / one_minus_c / a0
    elif d1 >= d2:
        a1 = math.sqrt(max(d1, 0.0))
        a0 = 0.5 * (R[0, 1] + R[1, 0]) / one_minus_c / a1
        a2 = 0.5 * (R[1, 2] + R[2, 1]) / one_minus_c / a1
    else:
        a2 = math.sqrt(max(d2, 0.0))
        a0 = 0.5 * (R[0, 2] + R[2, 0]) / one_minus_c / a2
        a1 = 0.5 * (R[1, 2] + R[2, 1]) / one_minus_c / a2
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if a0 * sx + a1 * sy + a2 * sz < 0.0:
        n = -n
    out[0] = t * a0 / n
    out[1] = t * a1 / n
    out[2] = t * a2 / n
    return out


@njit
def rotation_to_quat(R):
    """Scalar-first unit quaternion ``[w, x, y, z]`` of the rotation ``R``, with ``w >= 0``.

    Shepperd's method: the square root is taken of the largest of the four candidates
    (``1 + tr R``, ``1 + 2 R_ii - tr R``), so no division by a small number happens.
    """
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    q = np.empty(4)
    if tr >= R[0, 0] and tr >= R[1, 1] and tr >= R[2, 2]:
        r = math.sqrt(max(1.0 + tr, 0.0))
        q[0] = 0.5 * r
        f = 0.5 / r
        q[1] = (R[2, 1] - R[1, 2]) * f
        q[2] = (R[0, 2] - R[2, 0]) * f
        q[3] = (R[1, 0] - R[0, 1]) * f
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        r = math.sqrt(max(1.0 + 2.0 * R[0, 0] - tr, 0.0))
        q[1] = 0.5 * r
        f = 0.5 / r
        q[0] = (R[2, 1] - R[1, 2]) * f
        q[2] = (R[0, 1] + R[1, 0]) * f
        q[3] = (R[0, 2] + R[2, 0]) * f
    elif R[1, 1] >= R[2, 2]:
        r = math.sqrt(max(1.0 + 2.0 * R[1, 1] - tr, 0.0))
        q[2] = 0.5 * r
        f = 0.5 / r
        q[0] = (R[0, 2] - R[2, 0]) * f
        q[1] = (R[0, 1] + R[1, 0]) * f
        q[3] = (R[1, 2] + R[2, 1]) * f
    else:
        r = math.sqrt(max(1.0 + 2.0 * R[2, 2] - tr, 0.0))
        q[3] = 0.5 * r
        f = 0.5 / r
        q[0] = (R[1, 0] - R[0, 1]) * f
        q[1] = (R[0, 2] + R[2, 0]) * f
        q[2] = (R[1, 2] + R[2, 1]) * f
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[0] < 0.0:
        n = -n
    for i in range(4):
        q[i] /= n
    return q
