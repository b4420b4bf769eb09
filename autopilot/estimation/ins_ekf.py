"""An error-state (multiplicative) extended Kalman filter for a quadrotor: attitude on SO(3),
gyro and accelerometer biases, position and velocity, propagated with the IMU and corrected by
GPS (with latency compensation), the barometer, the magnetometer and, at rest, the accelerometer's
tilt. Pure: no sockets, no clocks, times are arguments.

Nominal state (frames and units of the project): ``p`` position NED [m], ``v`` velocity NED
[m/s], ``q`` attitude body FRD -> NED [w, x, y, z], ``bg`` gyro bias FRD [rad/s], ``ba``
accelerometer bias FRD [m/s^2].

Error state (15): ``dp, dv`` (true = nominal + error), ``dth`` [rad] in the body frame
(``R_true = R exp([dth]x)``: the multiplicative error, kept small, re-injected after each update
so that the quaternion stays on SO(3)), ``dbg``, ``dba``. ``P`` is its covariance, so the
NEES of any block is ``e^T P_block^-1 e`` against the truth (:func:`attitude_error_rad`).

Model (IMU readings ``w_m`` [rad/s], ``f_m`` [m/s^2] specific force, FRD)::

    w = w_m - bg,  f = f_m - ba,  a_ned = R f + [0, 0, g]
    p' = v,  v' = a_ned,  R' = R [w]x,  bg' = n_bg,  ba' = n_ba
    error: dp' = dv,  dv' = -R [f]x dth - R dba - R n_a,  dth' = -[w]x dth - dbg - n_g

Discretised with ``Phi = I + F dt`` and ``Qd = diag(0, N_a^2 dt, N_g^2 dt, N_bg^2 dt, N_ba^2 dt)``
where the N are noise densities (white noise [unit/sqrt(Hz)], random walks [unit/s/sqrt(Hz)]):
a sample of standard deviation sigma at rate f_s has density sigma / sqrt(f_s).

Measurements (residual r = z - h(x), Jacobian H on the error state):
- GPS position NED [m] (H = [I 0 0 0 0]) and velocity NED [m/s] (H = [0 I 0 0 0]), applied at
  their time of validity ``t - delay``: a short history of (state, covariance, input) is kept,
  the filter is rewound to the stored state at that time, updated, and the stored inputs are
  replayed up to now (exact for a linearised filter, cost: the replay of ``delay`` of IMU steps
  once per GPS sample);
- barometer: z NED [m] (H = e_3);
- magnetometer: the field in FRD [gauss], ``h = R^T m_ned`` (``m_ned`` learnt at alignment),
  ``H_dth = [h]x``;
- accelerometer tilt, at rest only (disarmed on the ground: ``a_ned`` = 0), ``h = -R^T [0,0,g]
  + ba``, ``H_dth = [-R^T g]x``, ``H_dba = I``.
Each update is gated: its normalised innovation ``r^T S^-1 r`` divided by the gate (chi-square,
:data:`GATE_SIGMA` sigma) is its test ratio (ESTIMATOR_STATUS); above 1 it is rejected.
The covariance update is Joseph's form (stays symmetric positive definite in float64).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from autopilot.estimation import kernels
from sitl_common.rotation import unit_quat_rotation

N_ERR = 15
P_, V_, TH_, BG_, BA_ = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)
GATE_SIGMA = 5.0  # innovation gate [sigma] of every update
HISTORY_S = 1.0  # how far back a delayed measurement can be applied [s]
_I3 = np.eye(3)


def skew(u) -> np.ndarray:
    """[u]x: skew(u) @ w == cross(u, w)."""
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product a * b, scalar first."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_exp(rotvec) -> np.ndarray:
    """The unit quaternion of the rotation vector ``rotvec`` [rad]."""
    a = math.sqrt(rotvec[0] ** 2 + rotvec[1] ** 2 + rotvec[2] ** 2)
    if a < 1e-9:
        return np.array([1.0, 0.5 * rotvec[0], 0.5 * rotvec[1], 0.5 * rotvec[2]])
    s = math.sin(0.5 * a) / a
    return np.array([math.cos(0.5 * a), s * rotvec[0], s * rotvec[1], s * rotvec[2]])


def attitude_error_rad(R_est, R_true) -> np.ndarray:
    """The body-frame rotation vector ``dth`` with ``R_true = R_est exp([dth]x)`` [rad]."""
    E = R_est.T @ R_true
    c = max(-1.0, min(1.0, 0.5 * (np.trace(E) - 1.0)))
    ang = math.acos(c)
    v = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    s = math.sin(ang)
    if s < 1e-9:
        return 0.5 * v
    return v * (ang / (2.0 * s))


def tilt_yaw_alignment(accel_frd_m_s2, mag_frd, declination_rad: float = 0.0) -> np.ndarray:
    """Coarse alignment at rest: roll and pitch from the specific force (which points up, -g),
    yaw from the tilt-compensated magnetometer (None: yaw 0); the quaternion body -> NED."""
    fx, fy, fz = accel_frd_m_s2
    roll = math.atan2(-fy, -fz)
    pitch = math.atan2(fx, math.hypot(fy, fz))
    yaw = 0.0
    if mag_frd is not None:
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        mx, my, mz = mag_frd
        # the field rotated by roll and pitch into the level frame
        hx = cp * mx + sp * sr * my + sp * cr * mz
        hy = cr * my - sr * mz
        yaw = math.atan2(-hy, hx) + declination_rad
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    cp2, sp2 = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cr2, sr2 = math.cos(0.5 * roll), math.sin(0.5 * roll)
    return np.array(
        [
            cr2 * cp2 * cy + sr2 * sp2 * sy,
            sr2 * cp2 * cy - cr2 * sp2 * sy,
            cr2 * sp2 * cy + sr2 * cp2 * sy,
            cr2 * cp2 * sy - sr2 * sp2 * cy,
        ]
    )


class InsEkf:
    """The filter (module docstring). Noise densities and initial standard deviations are
    arguments (the :class:`~autopilot.estimation.estimator.Estimator` takes them from EST_*).
    The arithmetic is :mod:`autopilot.estimation.kernels` (compiled).

    Args:
        gyro_noise: N_g [rad/s/sqrt(Hz)]; accel_noise: N_a [m/s^2/sqrt(Hz)];
        gyro_bias_rw: N_bg [rad/s^2/sqrt(Hz)]; accel_bias_rw: N_ba [m/s^3/sqrt(Hz)];
        gravity_m_s2: g.
    """

    def __init__(
        self,
        gyro_noise: float,
        accel_noise: float,
        gyro_bias_rw: float,
        accel_bias_rw: float,
        gravity_m_s2: float = 9.81,
    ) -> None:
        self.g = float(gravity_m_s2)
        self.q_diag = np.array(
            [0.0] * 3 + [accel_noise**2] * 3 + [gyro_noise**2] * 3 + [gyro_bias_rw**2] * 3 + [accel_bias_rw**2] * 3
        )
        self.x = np.zeros(16)
        self.x[6] = 1.0
        self.P = np.eye(N_ERR)
        self.R = np.eye(3)
        self.t_s = 0.0
        self.m_ned: np.ndarray | None = None  # the Earth's field in NED [gauss]
        self.initialised = False
        self.history: deque = deque()  # (t_s, (x, P), event) in time order
        self.keep_history = True  # False: no delayed measurement will come (saves a copy per event)
        self.test_ratios: dict[str, float] = {}
        self.rejected: dict[str, int] = {}
        self.fused: dict[str, int] = {}

    # views of the nominal state (arrays into x: writing through them changes the filter)
    p = property(lambda self: self.x[0:3], lambda self, v: self.x.__setitem__(slice(0, 3), v))
    v = property(lambda self: self.x[3:6], lambda self, v: self.x.__setitem__(slice(3, 6), v))
    q = property(lambda self: self.x[6:10])
    bg = property(lambda self: self.x[10:13])
    ba = property(lambda self: self.x[13:16])

    # ------------------------------------------------------------------ set-up
    def initialise(self, t_s, q_wxyz, p_ned_m, v_ned_m_s, std_p_m, std_v_m_s, std_att_rad, std_bg, std_ba, m_ned=None):
        """Start from a state and its (diagonal) uncertainty; forgets the history."""
        self.t_s = float(t_s)
        x = np.zeros(16)
        x[0:3] = p_ned_m
        x[3:6] = v_ned_m_s
        x[6:10] = np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)
        self.x = x
        self.R = unit_quat_rotation(x[6:10])
        d = [std_p_m**2] * 3 + [std_v_m_s**2] * 3 + [std_att_rad**2] * 3 + [std_bg**2] * 3 + [std_ba**2] * 3
        self.P = np.diag(np.array(d, dtype=float))
        self.m_ned = None if m_ned is None else np.array(m_ned, dtype=float)
        self.history.clear()
        self.initialised = True

    # ------------------------------------------------------------------ events
    def _record(self, t_s: float, event: tuple) -> None:
        if not self.keep_history:  # no latency to compensate: nothing will ever be replayed
            return
        h = self.history
        h.append((t_s, (self.x.copy(), self.P.copy()), event))
        while h[0][0] < t_s - HISTORY_S:
            h.popleft()

    def propagate(self, t_s: float, gyro_frd_rad_s, accel_frd_m_s2) -> None:
        """The IMU sample at ``t_s`` (held since the last one) moves the filter to ``t_s``."""
        if not t_s > self.t_s:
            return
        gyro = np.array(gyro_frd_rad_s, dtype=float)
        acc = np.array(accel_frd_m_s2, dtype=float)
        self._record(self.t_s, ("imu", t_s, gyro, acc))
        self._propagate(t_s, gyro, acc)

    def _propagate(self, t_s, gyro, acc) -> None:
        kernels.propagate(self.x, self.P, self.R, gyro, acc, t_s - self.t_s, self.g, self.q_diag)
        self.t_s = t_s

    def update_baro(self, t_s: float, z_ned_m: float, std_m: float) -> bool:
        """Barometric height as z NED [m] at (about) now."""
        self._record(self.t_s, ("baro", z_ned_m, std_m))
        return self._baro(z_ned_m, std_m)

    def _baro(self, z, std) -> bool:
        H = np.zeros((1, N_ERR))
        H[0, 2] = 1.0
        return self._update("baro", np.array([z - self.x[2]]), H, np.array([std * std]))

    def update_mag(self, t_s: float, mag_frd, std: float) -> bool:
        """The magnetometer [gauss, FRD] at (about) now (needs ``m_ned``)."""
        if self.m_ned is None:
            return False
        mag = np.array(mag_frd, dtype=float)
        self._record(self.t_s, ("mag", mag, std))
        return self._mag(mag, std)

    def _mag(self, mag, std) -> bool:
        m_ned = self.m_ned
        if m_ned is None:  # not learnt yet (update_mag checks it; a replay comes after it)
            return False
        h = self.R.T @ m_ned
        H = np.zeros((3, N_ERR))
        H[:, TH_] = skew(h)
        return self._update("mag", mag - h, H, np.full(3, std * std))

    def update_tilt(self, t_s: float, accel_frd_m_s2, std_m_s2: float) -> bool:
        """The specific force of a vehicle at rest (no acceleration): a tilt measurement."""
        acc = np.array(accel_frd_m_s2, dtype=float)
        self._record(self.t_s, ("tilt", acc, std_m_s2))
        return self._tilt(acc, std_m_s2)

    def _tilt(self, acc, std) -> bool:
        u = self.R[2, :] * -self.g  # -R^T [0, 0, g]
        H = np.zeros((3, N_ERR))
        H[:, TH_] = skew(u)
        H[:, BA_] = _I3
        return self._update("tilt", acc - (u + self.x[13:16]), H, np.full(3, std * std))

    def update_gps(self, t_meas_s: float, p_ned_m, v_ned_m_s, std_p_m, std_v_m_s) -> bool:
        """A GPS fix valid at ``t_meas_s`` (now minus its latency): position NED [m] and
        velocity NED [m/s] (None: position only), std_p_m = (horizontal, vertical)."""
        ev = ("gps", np.array(p_ned_m, dtype=float), None if v_ned_m_s is None else np.array(v_ned_m_s, dtype=float),
              tuple(std_p_m), float(std_v_m_s))  # fmt: skip
        hist = self.history
        k = None
        if t_meas_s < self.t_s and hist:
            # the last recorded state at or before the measurement's time (else the oldest)
            k = 0
            for i in range(len(hist) - 1, -1, -1):
                if hist[i][0] <= t_meas_s:
                    k = i
                    break
        if k is None:
            self._record(self.t_s, ev)
            return self._gps(*ev[1:])
        replay = [hist[i] for i in range(k, len(hist))]
        for _ in range(len(hist) - k):
            hist.pop()
        t0, (x, P), _ = replay[0]
        self.x, self.P = x.copy(), P.copy()
        self.R = unit_quat_rotation(self.x[6:10])
        self.t_s = t0
        self._record(self.t_s, ev)
        ok = self._gps(*ev[1:])
        for _, _, e in replay:
            self._record(self.t_s, e)
            self._apply(e)
        return ok

    def _apply(self, ev) -> None:
        kind = ev[0]
        if kind == "imu":
            self._propagate(ev[1], ev[2], ev[3])
        elif kind == "baro":
            self._baro(ev[1], ev[2])
        elif kind == "mag":
            self._mag(ev[1], ev[2])
        elif kind == "tilt":
            self._tilt(ev[1], ev[2])
        elif kind == "gps":
            self._gps(*ev[1:])

    def _gps(self, p, v, std_p, std_v) -> bool:
        sh, sv = std_p
        H = np.zeros((3, N_ERR))
        H[:, P_] = _I3
        ok = self._update("gps_pos", p - self.x[0:3], H, np.array([sh * sh, sh * sh, sv * sv]))
        if v is not None:
            H = np.zeros((3, N_ERR))
            H[:, V_] = _I3
            ok = self._update("gps_vel", v - self.x[3:6], H, np.full(3, std_v * std_v)) and ok
        return ok

    # ------------------------------------------------------------------ the update
    def _update(self, name: str, r: np.ndarray, H: np.ndarray, var: np.ndarray) -> bool:
        try:
            ratio = float(kernels.update(self.x, self.P, self.R, H, r, var, GATE_SIGMA))
        except (np.linalg.LinAlgError, ZeroDivisionError):
            ratio = math.nan
        self.test_ratios[name] = ratio
        if not ratio <= 1.0:  # NaN too
            self.rejected[name] = self.rejected.get(name, 0) + 1
            return False
        self.fused[name] = self.fused.get(name, 0) + 1
        return True

    # ------------------------------------------------------------------ consistency
    def nees(self, p_true, v_true, R_true) -> tuple[float, float]:
        """(NEES of position and velocity (6 dof), NEES of attitude (3 dof)) against the truth."""
        e = np.concatenate([np.asarray(p_true) - self.x[0:3], np.asarray(v_true) - self.x[3:6]])
        e_th = attitude_error_rad(self.R, np.asarray(R_true))
        return float(e @ np.linalg.solve(self.P[:6, :6], e)), float(e_th @ np.linalg.solve(self.P[TH_, TH_], e_th))


def chi2_bounds(dof: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Two-sided ``level`` bounds of the mean of ``n`` independent chi-square(``dof``) values
    (Wilson-Hilferty's approximation of the chi-square quantiles of ``n * dof`` degrees)."""
    k = dof * n
    z = {0.95: 1.959964, 0.99: 2.575829}[level]
    c = 2.0 / (9.0 * k)
    lo = k * (1.0 - c - z * math.sqrt(c)) ** 3
    hi = k * (1.0 - c + z * math.sqrt(c)) ** 3
    return lo / n, hi / n
