"""Control allocation, eq. (8): rotor speeds from the wrench (f, tau), with saturation handling.

The unconstrained solution is ``u = A [f, tau_x, tau_y, tau_z]`` with ``u_i = w_i^2`` and
``A = Airframe.allocation()``, the inverse of eq. (7)'s ``Airframe.effectiveness()`` (declared
once in :mod:`sitl_common.airframe`). Real rotors need ``w_min^2 <= u_i <= w_max^2``. When ``u``
breaks a limit, the wrench is degraded in a fixed priority order (as PX4's mixers do), because
roll/pitch torque is what keeps the vehicle upright and yaw torque on a quadrotor is weak and
expensive (paper-notes: plain clipping let yaw demand eat roll authority and broke the Lee law).

The request is first tried as is. If some ``u_i`` breaks a limit, with ``s`` in [0, 1] the
fraction of the requested yaw torque that is kept (yaw is only ever scaled down, never invented
or reversed) and ``f'`` the thrust allocated:

1. roll/pitch torque is kept exactly;
2. thrust: if some ``s`` makes ``u = A_f f + A_rp tau_rp + s A_z tau_z`` fit the box, the
   thrust stays as requested (yaw is given up first); otherwise it is shifted to the nearest
   thrust ``f'`` for which some ``s`` fits. That feasible thrust range is the projection of a
   2-D convex polygon in (f', s) and is found exactly by evaluating the few candidate ``s``
   where its piecewise-linear bounds can be extreme (:func:`_feasible_thrust_range`);
3. yaw: the largest ``s`` that fits at the chosen thrust. The yaw column produces no thrust
   and no roll/pitch torque (B A = I), so scaling it changes nothing else.

Only if roll/pitch alone do not fit at any thrust (their spread of ``u`` exceeds the box) are
they scaled by the largest ``alpha`` in [0, 1] for which some thrust fits with yaw given up
(direction of the roll/pitch torque kept); then steps 2-3 run on the scaled request.

A request within the envelope is therefore reproduced exactly; a request of hover thrust with a
huge yaw torque keeps thrust and roll/pitch and gives up yaw; thrust above the maximum keeps
roll/pitch and lowers the thrust; a negative thrust request with zero torque puts every rotor
at its minimum (with roll/pitch torque, the least thrust that still makes it without inventing
yaw torque).
"""

from __future__ import annotations

import math

import numpy as np

from sitl_common.airframe import Airframe
from sitl_common.jit import njit


@njit
def _thrust_bounds(A, u_min, u_max, alpha, tx, ty, tz, s):
    """[F_lo(s), F_hi(s)]: thrusts for which roll/pitch (scaled by alpha) plus s * yaw fit the box."""
    f_lo = -math.inf
    f_hi = math.inf
    for i in range(A.shape[0]):
        rest = alpha * (A[i, 1] * tx + A[i, 2] * ty) + s * A[i, 3] * tz
        f_lo = max(f_lo, (u_min - rest) / A[i, 0])
        f_hi = min(f_hi, (u_max - rest) / A[i, 0])
    return f_lo, f_hi


@njit
def _feasible_thrust_range(A, u_min, u_max, alpha, tx, ty, tz, tol):
    """Projection on the thrust axis of the feasible set {(f, s): s in [0, 1], u inside the box}.

    F_lo(s) is convex and F_hi(s) concave piecewise linear in s (max / min of lines), so their
    extremes over the interval where F_lo <= F_hi lie at s = 0, s = 1 or where two of the 2n lines
    cross: evaluating those few candidates is exact. Returns
    (ok, f_min, f_max); ok is False when no (f, s) fits.
    """
    n = A.shape[0]
    p = np.empty(2 * n)
    q = np.empty(2 * n)
    for i in range(n):
        rp = alpha * (A[i, 1] * tx + A[i, 2] * ty)
        p[i] = (u_min - rp) / A[i, 0]
        p[n + i] = (u_max - rp) / A[i, 0]
        q[i] = -A[i, 3] * tz / A[i, 0]
        q[n + i] = q[i]
    m = 2 * n
    cand = np.empty(2 + m * (m - 1) // 2)
    cand[0] = 0.0
    cand[1] = 1.0
    k = 2
    for a in range(m):
        for b in range(a + 1, m):
            dq = q[a] - q[b]
            if dq != 0.0:
                cand[k] = (p[b] - p[a]) / dq
                k += 1
    ok = False
    f_min = math.inf
    f_max = -math.inf
    for c in range(k):
        s = cand[c]
        if not (0.0 <= s <= 1.0):
            continue
        f_lo, f_hi = _thrust_bounds(A, u_min, u_max, alpha, tx, ty, tz, s)
        if f_lo > f_hi + tol:
            continue
        ok = True
        f_min = min(f_min, f_lo)
        f_max = max(f_max, f_hi)
    return ok, f_min, f_max


@njit
def allocate_kernel(A, u_min, u_max, f, tx, ty, tz, speeds_out, info_out):
    """Eq. (8) with the saturation policy of the module docstring.

    Args:
        A: (n, 4) allocation matrix, columns thrust, tau_x, tau_y, tau_z.
        u_min, u_max: bounds of the squared rotor speeds [(rad/s)^2].
        f, tx, ty, tz: requested thrust [N] and body FRD torque [N m].
        speeds_out: (n,) rotor speeds [rad/s], written.
        info_out: (3,) written with [thrust actually allocated [N], roll/pitch scale alpha,
            yaw scale s].
    """
    n = A.shape[0]
    a_min = math.inf
    for i in range(n):
        a_min = min(a_min, A[i, 0])
    tol = 1e-12 * u_max / a_min  # rounding allowance on thrusts [N]
    alpha = 1.0
    s = 1.0
    f_star = f
    exact = True
    for i in range(n):
        u = A[i, 0] * f + A[i, 1] * tx + A[i, 2] * ty + A[i, 3] * tz
        if u < u_min or u > u_max:
            exact = False
    if not exact:
        ok, f_min, f_max = _feasible_thrust_range(A, u_min, u_max, 1.0, tx, ty, tz, tol)
        if not ok:
            # Last resort, with yaw given up: the largest alpha with
            # max_i (u_min - alpha w_i) / a_i <= min_j (u_max - alpha w_j) / a_j, i.e.
            # alpha (w_j/a_j - w_i/a_i) <= u_max/a_j - u_min/a_i for all pairs (i, j).
            for i in range(n):
                wi = (A[i, 1] * tx + A[i, 2] * ty) / A[i, 0]
                for j in range(n):
                    wj = (A[j, 1] * tx + A[j, 2] * ty) / A[j, 0]
                    dw = wj - wi
                    if dw > 0.0:
                        alpha = min(alpha, (u_max / A[j, 0] - u_min / A[i, 0]) / dw)
            alpha = max(alpha, 0.0)
            ok, f_min, f_max = _feasible_thrust_range(A, u_min, u_max, alpha, tx, ty, tz, tol)
            if not ok:  # alpha sits exactly on the limit and rounding lost the single point
                f_lo, f_hi = _thrust_bounds(A, u_min, u_max, alpha, tx, ty, tz, 0.0)
                f_min = 0.5 * (f_lo + f_hi)
                f_max = f_min
        # thrust: as requested if some yaw fraction makes it fit, else the nearest that fits
        if f < f_min:
            f_star = f_min
        elif f > f_max:
            f_star = f_max
        # yaw: the largest s in [0, 1] keeping u inside the box at f_star
        s_lo = 0.0
        s = 1.0
        for i in range(n):
            base = A[i, 0] * f_star + alpha * (A[i, 1] * tx + A[i, 2] * ty)
            uz = A[i, 3] * tz
            if uz > 0.0:
                s = min(s, (u_max - base) / uz)
                s_lo = max(s_lo, (u_min - base) / uz)
            elif uz < 0.0:
                s = min(s, (u_min - base) / uz)
                s_lo = max(s_lo, (u_max - base) / uz)
        if s < s_lo:
            # empty only by rounding, where the feasible set is a vertex or a sliver (roll/pitch
            # at the limit of what fits): the two bounds are the same point up to rounding
            s = 0.5 * (s + s_lo)
        s = min(max(s, 0.0), 1.0)
    for i in range(n):
        u = A[i, 0] * f_star + alpha * (A[i, 1] * tx + A[i, 2] * ty) + s * A[i, 3] * tz
        u = min(max(u, u_min), u_max)  # rounding only: u is inside by construction
        speeds_out[i] = math.sqrt(u)
    info_out[0] = f_star
    info_out[1] = alpha
    info_out[2] = s


@njit
def allocate_realised_kernel(A, B, u_min, u_max, f, tx, ty, tz, speeds_out, info_out, wrench_out):
    """:func:`allocate_kernel`, then eq. (7) on the allocated speeds: ``wrench_out`` (4,) = [f,
    tau_x, tau_y, tau_z], the wrench actually realised (one compiled call per control period)."""
    allocate_kernel(A, u_min, u_max, f, tx, ty, tz, speeds_out, info_out)
    n = A.shape[0]
    for r in range(4):
        acc = 0.0
        for i in range(n):
            acc += B[r, i] * speeds_out[i] * speeds_out[i]
        wrench_out[r] = acc


class Allocator:
    """Wrench -> rotor speeds (eq. 8) and rotor speeds -> wrench (eq. 7) for one airframe.

    Args:
        airframe: rotor geometry; its effectiveness matrix B (eq. 7) and inverse are used as is.
        max_speed_rad_s, min_speed_rad_s: rotor speed limits [rad/s], 0 <= min < max.

    After each :meth:`allocate`, ``last_thrust_n`` (thrust allocated), ``last_roll_pitch_scale``
    and ``last_yaw_scale`` (in [0, 1]; 1 = kept) tell how much the request was degraded.
    """

    def __init__(self, airframe: Airframe, max_speed_rad_s: float, min_speed_rad_s: float = 0.0):
        if not (
            math.isfinite(max_speed_rad_s)
            and math.isfinite(min_speed_rad_s)
            and 0.0 <= min_speed_rad_s < max_speed_rad_s
        ):
            raise ValueError(
                f"Allocator: need 0 <= min_speed_rad_s < max_speed_rad_s, got {min_speed_rad_s}, {max_speed_rad_s}"
            )
        self.airframe = airframe
        self.max_speed_rad_s = float(max_speed_rad_s)
        self.min_speed_rad_s = float(min_speed_rad_s)
        self._B = np.ascontiguousarray(airframe.effectiveness(), dtype=np.float64)
        self._A = np.ascontiguousarray(airframe.allocation(), dtype=np.float64)
        if not np.all(self._A[:, 0] > 0.0):
            raise ValueError("Allocator: every rotor must take a positive share of the thrust (A[:, 0] > 0)")
        if not np.allclose(self._B @ self._A, np.eye(4), atol=1e-9):
            raise ValueError("Allocator: the airframe's effectiveness matrix cannot realise every wrench")
        self._u_min = self.min_speed_rad_s**2
        self._u_max = self.max_speed_rad_s**2
        self._info = np.zeros(3)

    @property
    def n_motors(self) -> int:
        return self._A.shape[0]

    @property
    def last_thrust_n(self) -> float:
        return float(self._info[0])

    @property
    def last_roll_pitch_scale(self) -> float:
        return float(self._info[1])

    @property
    def last_yaw_scale(self) -> float:
        return float(self._info[2])

    def allocate(self, thrust_n, torque_frd_nm) -> np.ndarray:
        """Rotor speeds [rad/s], shape (n,), paper numbering, each in [min, max].

        ``thrust_n`` is f [N] along -z body, ``torque_frd_nm`` tau [N m] in body FRD, shape (3,):
        a controller's output, finite because its input was (validated where it entered).
        """
        speeds = np.empty(self._A.shape[0])
        allocate_kernel(
            self._A,
            self._u_min,
            self._u_max,
            float(thrust_n),
            float(torque_frd_nm[0]),
            float(torque_frd_nm[1]),
            float(torque_frd_nm[2]),
            speeds,
            self._info,
        )
        return speeds

    def allocate_realised(self, thrust_n, torque_frd_nm) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`allocate`, and the wrench [f, tau_x, tau_y, tau_z] (4,) the speeds realise (eq. 7)."""
        speeds = np.empty(self._A.shape[0])
        wrench = np.empty(4)
        allocate_realised_kernel(
            self._A, self._B, self._u_min, self._u_max, float(thrust_n),
            float(torque_frd_nm[0]), float(torque_frd_nm[1]), float(torque_frd_nm[2]), speeds, self._info, wrench,
        )  # fmt: skip
        return speeds, wrench

    def realised_wrench(self, motor_speeds_rad_s) -> tuple[float, np.ndarray]:
        """Eq. (7): ``(thrust_n, torque_frd_nm)`` produced by the rotor speeds [rad/s]."""
        w = np.asarray(motor_speeds_rad_s, dtype=np.float64)
        if w.shape != (self._B.shape[1],):
            raise ValueError(
                f"realised_wrench: motor_speeds_rad_s must have shape ({self._B.shape[1]},), got {w.shape}"
            )
        if not np.all(np.isfinite(w)):
            raise ValueError("realised_wrench: motor_speeds_rad_s is not finite")
        wrench = self._B @ (w * w)
        return float(wrench[0]), wrench[1:4].copy()
