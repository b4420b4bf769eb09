"""The EKF's per-sample arithmetic (:mod:`autopilot.estimation.ins_ekf`), as kernels over
float64 arrays (``sitl_common.jit.njit``: compiled with numba, plain numpy with
``DIFFTRAJ_NO_JIT=1``). In place on the nominal state ``x`` (16: p NED [m], v NED [m/s],
q body -> NED [w, x, y, z], gyro bias FRD [rad/s], accel bias FRD [m/s^2]), the error-state
covariance ``P`` (15 x 15) and ``R`` (3 x 3, body -> NED, kept equal to q's matrix)."""

from __future__ import annotations

import math

import numpy as np

from sitl_common.jit import njit
from sitl_common.rotation import fill_rotation


@njit
def propagate(x, P, R, gyro, acc, dt, g, qd):
    """One IMU sample held over ``dt`` [s]: x, P, R in place (ins_ekf's model)."""
    wx, wy, wz = gyro[0] - x[10], gyro[1] - x[11], gyro[2] - x[12]
    fx, fy, fz = acc[0] - x[13], acc[1] - x[14], acc[2] - x[15]
    ax = R[0, 0] * fx + R[0, 1] * fy + R[0, 2] * fz
    ay = R[1, 0] * fx + R[1, 1] * fy + R[1, 2] * fz
    az = R[2, 0] * fx + R[2, 1] * fy + R[2, 2] * fz + g
    h = 0.5 * dt * dt
    x[0] += x[3] * dt + h * ax
    x[1] += x[4] * dt + h * ay
    x[2] += x[5] * dt + h * az
    x[3] += ax * dt
    x[4] += ay * dt
    x[5] += az * dt
    Phi = np.eye(15)
    for i in range(3):
        Phi[i, 3 + i] = dt
    # -R [f]x dt
    Phi[3:6, 6] = -(R[:, 1] * fz - R[:, 2] * fy) * dt
    Phi[3:6, 7] = -(R[:, 2] * fx - R[:, 0] * fz) * dt
    Phi[3:6, 8] = -(R[:, 0] * fy - R[:, 1] * fx) * dt
    Phi[3:6, 12:15] = -R * dt
    # exp(-[w]x dt), first order plus second (exact enough at IMU rates)
    Phi[6, 7] = wz * dt
    Phi[6, 8] = -wy * dt
    Phi[7, 6] = -wz * dt
    Phi[7, 8] = wx * dt
    Phi[8, 6] = wy * dt
    Phi[8, 7] = -wx * dt
    for i in range(3):
        Phi[6 + i, 9 + i] = -dt
    Pn = Phi @ P @ Phi.T
    for i in range(15):
        Pn[i, i] += qd[i] * dt
    P[:, :] = 0.5 * (Pn + Pn.T)
    _rotate_q_only(x, wx * dt, wy * dt, wz * dt)
    fill_rotation(x[6], x[7], x[8], x[9], R)  # the state's attitude quaternion, kept unit


@njit
def _rotate_q_only(x, rx, ry, rz):
    ang = math.sqrt(rx * rx + ry * ry + rz * rz)
    if ang < 1e-9:
        dw, s = 1.0, 0.5
    else:
        dw, s = math.cos(0.5 * ang), math.sin(0.5 * ang) / ang
    dx, dy, dz = s * rx, s * ry, s * rz
    w, a, b, c = x[6], x[7], x[8], x[9]
    nw = w * dw - a * dx - b * dy - c * dz
    na = w * dx + a * dw + b * dz - c * dy
    nb = w * dy - a * dz + b * dw + c * dx
    nc = w * dz + a * dy - b * dx + c * dw
    n = math.sqrt(nw * nw + na * na + nb * nb + nc * nc)
    x[6] = nw / n
    x[7] = na / n
    x[8] = nb / n
    x[9] = nc / n


@njit
def update(x, P, R, H, r, var, gate):
    """One measurement (residual ``r``, Jacobian ``H`` (m, 15), variances ``var`` (m,)): the
    test ratio r^T S^-1 r / (m gate^2); above 1 (or NaN) nothing changes, else x, P, R are
    updated in place (Joseph form) and the error re-injected."""
    m = r.shape[0]
    PHt = P @ H.T
    S = H @ PHt
    for i in range(m):
        S[i, i] += var[i]
    Sinv = np.linalg.inv(S)
    ratio = (r @ (Sinv @ r)) / (m * gate * gate)
    if not ratio <= 1.0:
        return ratio
    K = PHt @ Sinv
    dx = K @ r
    IKH = np.eye(15) - K @ H
    KR = K.copy()
    for j in range(m):
        KR[:, j] *= var[j]
    Pn = IKH @ P @ IKH.T + KR @ K.T
    P[:, :] = 0.5 * (Pn + Pn.T)
    for i in range(6):
        x[i] += dx[i]
    for i in range(6):
        x[10 + i] += dx[9 + i]
    _rotate_q_only(x, dx[6], dx[7], dx[8])
    fill_rotation(x[6], x[7], x[8], x[9], R)  # the state's attitude quaternion, kept unit
    return ratio
