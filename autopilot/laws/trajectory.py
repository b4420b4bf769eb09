"""The desired trajectory x_d(t), t in [a, b] (section 3.1): time-indexed samples + interpolation.

A :class:`Trajectory` holds strictly increasing sample times with, per sample, position [m],
velocity [m/s], acceleration [m/s^2], jerk [m/s^3] (all NED) and yaw psi [rad] (eq. 11:
``b_1d = [cos psi, sin psi, 0]``). Samples live in preallocated float64 buffers that grow by
doubling, so streamed setpoints are appended in amortised O(1) and njit kernels (the nearest-point
search of :mod:`autopilot.laws.differential_trajectory`) read the arrays in place, without copies.

Interpolation (:meth:`Trajectory.sample`): cubic Hermite on position using the sample
velocities, linear on velocity, acceleration and jerk, linear on yaw along the shorter arc.
Outside [t_start, t_end] the trajectory is at rest at its nearest end: the end (or start)
position and yaw with zero velocity, acceleration and jerk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl_common.jit import njit

_INITIAL_CAPACITY = 64
# Segments per bounding sphere of the nearest-point search (see :func:`update_blocks`).
BLOCK_SEGMENTS = 32


@dataclass(frozen=True)
class TrajectorySample:
    """x_d and its derivatives at one time.

    Attributes:
        t_s: trajectory time [s] the values belong to, clamped to [t_start, t_end].
        position_ned_m: x_d [m], shape (3,).
        velocity_ned_m_s: x_d' [m/s], shape (3,).
        acceleration_ned_m_s2: x_d'' [m/s^2], shape (3,).
        jerk_ned_m_s3: x_d''' [m/s^3], shape (3,).
        yaw_rad: psi_d [rad], wrapped to (-pi, pi].
    """

    t_s: float
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray
    acceleration_ned_m_s2: np.ndarray
    jerk_ned_m_s3: np.ndarray
    yaw_rad: float

    @property
    def b1d_ned(self) -> np.ndarray:
        """Eq. (11): desired heading ``[cos psi, sin psi, 0]`` (unit, NED)."""
        return np.array([math.cos(self.yaw_rad), math.sin(self.yaw_rad), 0.0])


@njit
def wrap_angle(a):
    """Angle [rad] wrapped to (-pi, pi]."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit
def find_segment(t, n, tq):
    """Index i in [0, n-2] with ``t[i] <= tq <= t[i+1]`` (binary search over ``t[:n]``, n >= 2).

    Times outside the range give the first or last segment."""
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if t[mid] <= tq:
            lo = mid
        else:
            hi = mid
    return lo


@njit
def interpolate_into(t, pos, vel, acc, jerk, yaw, n, tq, out):
    """Evaluate the trajectory at ``tq`` into ``out`` (shape (14,)) and return the clamped time.

    ``out = [x(3), v(3), a(3), j(3), yaw, inside]`` where ``inside`` is 1.0 when
    ``t[0] <= tq <= t[n-1]`` and 0.0 when the trajectory is at rest beyond an end (derivatives
    zero). Hermite on position, linear elsewhere (module docstring).
    """
    if n == 1 or tq <= t[0] or tq >= t[n - 1]:
        k = 0 if (n == 1 or tq <= t[0]) else n - 1
        inside = 1.0 if (n > 1 and (tq == t[0] or tq == t[n - 1])) else 0.0
        for d in range(3):
            out[d] = pos[k, d]
            if inside == 1.0:
                out[3 + d] = vel[k, d]
                out[6 + d] = acc[k, d]
                out[9 + d] = jerk[k, d]
            else:
                out[3 + d] = 0.0
                out[6 + d] = 0.0
                out[9 + d] = 0.0
        out[12] = wrap_angle(yaw[k])
        out[13] = inside
        return t[k]
    i = find_segment(t, n, tq)
    h = t[i + 1] - t[i]
    s = (tq - t[i]) / h
    s2 = s * s
    s3 = s2 * s
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = s3 - 2.0 * s2 + s
    h01 = -2.0 * s3 + 3.0 * s2
    h11 = s3 - s2
    for d in range(3):
        out[d] = h00 * pos[i, d] + h10 * h * vel[i, d] + h01 * pos[i + 1, d] + h11 * h * vel[i + 1, d]
        out[3 + d] = vel[i, d] + s * (vel[i + 1, d] - vel[i, d])
        out[6 + d] = acc[i, d] + s * (acc[i + 1, d] - acc[i, d])
        out[9 + d] = jerk[i, d] + s * (jerk[i + 1, d] - jerk[i, d])
    out[12] = wrap_angle(yaw[i] + s * wrap_angle(yaw[i + 1] - yaw[i]))
    out[13] = 1.0
    return tq


@njit
def update_blocks(pos, n, blk, b_from):
    """Recompute the bounding spheres ``blk[b] = [c_x, c_y, c_z, radius]`` of blocks ``b >= b_from``.

    Block b covers segments ``b*B .. b*B + B - 1`` (B = :data:`BLOCK_SEGMENTS`), i.e. vertices
    ``b*B .. min(b*B + B, n - 1)``; the sphere (centroid of the vertices, largest vertex distance)
    contains the segments, so ``|x - c| - radius`` bounds the distance of x to any of them from
    below and the search can skip whole blocks.
    """
    n_blocks = (n - 2) // BLOCK_SEGMENTS + 1 if n > 1 else 0
    for b in range(b_from, n_blocks):
        i0 = b * BLOCK_SEGMENTS
        i1 = min(i0 + BLOCK_SEGMENTS, n - 1)
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for i in range(i0, i1 + 1):
            cx += pos[i, 0]
            cy += pos[i, 1]
            cz += pos[i, 2]
        m = i1 - i0 + 1
        cx /= m
        cy /= m
        cz /= m
        r2 = 0.0
        for i in range(i0, i1 + 1):
            dx = pos[i, 0] - cx
            dy = pos[i, 1] - cy
            dz = pos[i, 2] - cz
            r2 = max(r2, dx * dx + dy * dy + dz * dz)
        blk[b, 0] = cx
        blk[b, 1] = cy
        blk[b, 2] = cz
        # a hair more than the largest distance, so rounding never prunes a block that holds the answer
        blk[b, 3] = math.sqrt(r2) * (1.0 + 1e-12) + 1e-12
    return n_blocks


def _fd_velocity(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """First derivative of samples ``p`` (m, 3) at times ``t`` (m,): the three-point
    non-uniform central difference inside (exact for quadratics), one-sided at both ends."""
    m = len(t)
    v = np.zeros_like(p)
    if m < 2:
        return v
    h = np.diff(t)[:, None]
    dp = np.diff(p, axis=0)
    v[0] = dp[0] / h[0]
    v[-1] = dp[-1] / h[-1]
    if m > 2:
        h1, h2 = h[:-1], h[1:]
        v[1:-1] = (h1 / h2 * dp[1:] + h2 / h1 * dp[:-1]) / (h1 + h2)
    return v


def _fd_acceleration(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Second derivative of samples ``p`` at ``t``: the three-point non-uniform second difference
    inside; each end copies its neighbour's value; zero with fewer than three samples."""
    m = len(t)
    a = np.zeros_like(p)
    if m < 3:
        return a
    h = np.diff(t)[:, None]
    slope = np.diff(p, axis=0) / h
    a[1:-1] = 2.0 * (slope[1:] - slope[:-1]) / (h[:-1] + h[1:])
    a[0] = a[1]
    a[-1] = a[-2]
    return a


def _as_vectors(name: str, value, m: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape == (3,) and m == 1:
        arr = arr.reshape(1, 3)
    if arr.shape != (m, 3):
        raise ValueError(f"{name} must have shape ({m}, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} is not finite")
    return arr


def _as_scalars(name: str, value, m: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and m == 1:
        arr = arr.reshape(1)
    if arr.shape != (m,):
        raise ValueError(f"{name} must have shape ({m},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} is not finite")
    return arr


class Trajectory:
    """Samples of x_d(t) with strictly increasing times; build with :meth:`circle`, :meth:`hold`,
    :meth:`from_arrays`, or stream with :meth:`append`.

    The public arrays (``t_s``, ``position_ned_m``, ``velocity_ned_m_s``,
    ``acceleration_ned_m_s2``, ``jerk_ned_m_s3``, ``yaw_rad``) are read-only views of the filled
    part; ``version`` increases by one at every :meth:`append`.
    """

    def __init__(self, capacity: int = _INITIAL_CAPACITY):
        cap = max(int(capacity), 1)
        self._t = np.empty(cap)
        self._pos = np.empty((cap, 3))
        self._vel = np.empty((cap, 3))
        self._acc = np.empty((cap, 3))
        self._jerk = np.empty((cap, 3))
        self._yaw = np.empty(cap)
        # Row k: the polyline segment from sample k to k+1, [e_x, e_y, e_z, 1/|e|^2] (0 for a
        # zero-length segment); kept so the nearest-point search needs no division per segment.
        self._seg = np.zeros((cap, 4))
        self._blk = np.zeros((cap // BLOCK_SEGMENTS + 2, 4))
        # True where velocity / acceleration were estimated by finite differences, so that a
        # later append may refine them with the new neighbour.
        self._vel_est = np.zeros(cap, dtype=bool)
        self._acc_est = np.zeros(cap, dtype=bool)
        self._n = 0
        self.version = 0
        self._out = np.empty(14)

    # ----------------------------------------------------------------- constructors
    @classmethod
    def circle(
        cls,
        radius_m: float,
        omega_rad_s: float,
        center_ned_m=(0.0, 0.0, 0.0),
        duration_s: float | None = None,
        sample_dt_s: float = 1e-3,
        yaw_rad: float = 0.0,
    ) -> Trajectory:
        """Horizontal circle ``x_d(t) = center + r [cos wt, sin wt, 0]`` for t in [0, duration].

        Derivatives are analytic (velocity ``r w [-sin, cos, 0]``, acceleration ``-w^2 (x - c)``,
        jerk ``r w^3 [sin, -cos, 0]``); yaw is constant. Samples are equally spaced, at most
        ``sample_dt_s`` apart, first at 0 and last exactly at ``duration_s`` (default: one
        revolution, ``2 pi / |w|``). ``omega_rad_s > 0`` runs clockwise seen from above
        (north -> east in NED).
        """
        for name, v in (
            ("radius_m", radius_m),
            ("omega_rad_s", omega_rad_s),
            ("sample_dt_s", sample_dt_s),
            ("yaw_rad", yaw_rad),
        ):
            if not math.isfinite(v):
                raise ValueError(f"circle: {name} is not finite")
        if radius_m <= 0.0:
            raise ValueError(f"circle: radius_m must be > 0, got {radius_m}")
        if omega_rad_s == 0.0:
            raise ValueError("circle: omega_rad_s must be non-zero (use hold() for a fixed point)")
        if sample_dt_s <= 0.0:
            raise ValueError(f"circle: sample_dt_s must be > 0, got {sample_dt_s}")
        if duration_s is None:
            duration_s = 2.0 * math.pi / abs(omega_rad_s)
        if not (math.isfinite(duration_s) and duration_s > 0.0):
            raise ValueError(f"circle: duration_s must be finite and > 0, got {duration_s}")
        c = _as_vectors("circle: center_ned_m", center_ned_m, 1)[0]
        m = max(2, int(math.ceil(duration_s / sample_dt_s - 1e-9)) + 1)
        t = np.linspace(0.0, duration_s, m)
        wt = omega_rad_s * t
        cs, sn, z = np.cos(wt), np.sin(wt), np.zeros(m)
        r, w = radius_m, omega_rad_s
        pos = c + r * np.stack([cs, sn, z], axis=1)
        vel = r * w * np.stack([-sn, cs, z], axis=1)
        acc = -r * w * w * np.stack([cs, sn, z], axis=1)
        jerk = r * w**3 * np.stack([sn, -cs, z], axis=1)
        return cls._from_validated(t, pos, vel, acc, jerk, np.full(m, float(yaw_rad)))

    @classmethod
    def hold(cls, position_ned_m, yaw_rad: float = 0.0, t_s: float = 0.0) -> Trajectory:
        """One sample: hold ``position_ned_m`` at ``yaw_rad``. Its only time is both a and b,
        so eq. (9) always takes its ``t_1 = b`` branch."""
        p = _as_vectors("hold: position_ned_m", position_ned_m, 1)
        if not (math.isfinite(yaw_rad) and math.isfinite(t_s)):
            raise ValueError("hold: yaw_rad and t_s must be finite")
        zero = np.zeros((1, 3))
        return cls._from_validated(np.array([float(t_s)]), p, zero, zero, zero, np.array([float(yaw_rad)]))

    @classmethod
    def from_arrays(
        cls,
        t_s,
        position_ned_m,
        velocity_ned_m_s=None,
        acceleration_ned_m_s2=None,
        jerk_ned_m_s3=None,
        yaw_rad=None,
    ) -> Trajectory:
        """Build from arrays (m samples). Missing velocity / acceleration are estimated from the
        positions by finite differences (as :meth:`append` does), missing jerk and yaw are zero."""
        t = np.asarray(t_s, dtype=float).reshape(-1)
        m = len(t)
        if m == 0:
            raise ValueError("from_arrays: t_s is empty")
        t = _as_scalars("from_arrays: t_s", t, m)
        if m > 1 and not np.all(np.diff(t) > 0.0):
            raise ValueError("from_arrays: t_s must be strictly increasing")
        pos = _as_vectors("from_arrays: position_ned_m", position_ned_m, m)
        vel_est = velocity_ned_m_s is None
        acc_est = acceleration_ned_m_s2 is None
        vel = _fd_velocity(t, pos) if vel_est else _as_vectors("from_arrays: velocity_ned_m_s", velocity_ned_m_s, m)
        acc = (
            _fd_acceleration(t, pos)
            if acc_est
            else _as_vectors("from_arrays: acceleration_ned_m_s2", acceleration_ned_m_s2, m)
        )
        jerk = (
            np.zeros((m, 3)) if jerk_ned_m_s3 is None else _as_vectors("from_arrays: jerk_ned_m_s3", jerk_ned_m_s3, m)
        )
        yaw = np.zeros(m) if yaw_rad is None else _as_scalars("from_arrays: yaw_rad", yaw_rad, m)
        traj = cls._from_validated(t, pos, vel, acc, jerk, yaw)
        traj._vel_est[:m] = vel_est
        traj._acc_est[:m] = acc_est
        return traj

    @classmethod
    def _from_validated(cls, t, pos, vel, acc, jerk, yaw) -> Trajectory:
        m = len(t)
        traj = cls(capacity=max(m, _INITIAL_CAPACITY))
        traj._t[:m] = t
        traj._pos[:m] = pos
        traj._vel[:m] = vel
        traj._acc[:m] = acc
        traj._jerk[:m] = jerk
        traj._yaw[:m] = yaw
        traj._n = m
        if m > 1:
            e = np.diff(pos, axis=0)
            l2 = np.einsum("ij,ij->i", e, e)
            traj._seg[: m - 1, :3] = e
            traj._seg[: m - 1, 3] = np.divide(1.0, l2, out=np.zeros_like(l2), where=l2 > 0.0)
            update_blocks(traj._pos, m, traj._blk, 0)
        return traj

    # ----------------------------------------------------------------- streaming
    def append(
        self, t_s, position_ned_m, velocity_ned_m_s=None, acceleration_ned_m_s2=None, yaw_rad=None, jerk_ned_m_s3=None
    ) -> None:
        """Append one streamed setpoint at time ``t_s`` > :attr:`t_end_s`.

        Missing velocity / acceleration are estimated from the neighbouring positions (one-sided
        at the newest sample; the previous sample's estimates are refined to the central
        difference now that it has a successor). Missing yaw repeats the previous yaw (0 for the
        first sample); missing jerk is zero. Raises ValueError (and changes nothing) on
        non-finite values, wrong shapes, or a time not after the last one.
        """
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError("append: t_s is not finite")
        n = self._n
        if n > 0 and not t > self._t[n - 1]:
            raise ValueError(f"append: t_s={t} is not after the last sample time {self._t[n - 1]}")
        p = _as_vectors("append: position_ned_m", position_ned_m, 1)[0]
        v = None if velocity_ned_m_s is None else _as_vectors("append: velocity_ned_m_s", velocity_ned_m_s, 1)[0]
        a = (
            None
            if acceleration_ned_m_s2 is None
            else _as_vectors("append: acceleration_ned_m_s2", acceleration_ned_m_s2, 1)[0]
        )
        j = np.zeros(3) if jerk_ned_m_s3 is None else _as_vectors("append: jerk_ned_m_s3", jerk_ned_m_s3, 1)[0]
        if yaw_rad is None:
            y = float(self._yaw[n - 1]) if n > 0 else 0.0
        else:
            y = float(yaw_rad)
            if not math.isfinite(y):
                raise ValueError("append: yaw_rad is not finite")
        if n == len(self._t):
            self._grow(2 * n)
        self._t[n] = t
        self._pos[n] = p
        self._jerk[n] = j
        self._yaw[n] = y
        self._vel_est[n] = v is None
        self._acc_est[n] = a is None
        self._vel[n] = 0.0 if v is None else v
        self._acc[n] = 0.0 if a is None else a
        self._n = n + 1
        if n > 0:
            e = p - self._pos[n - 1]
            l2 = float(e @ e)
            self._seg[n - 1, :3] = e
            self._seg[n - 1, 3] = 1.0 / l2 if l2 > 0.0 else 0.0
            update_blocks(self._pos, n + 1, self._blk, (n - 1) // BLOCK_SEGMENTS)
        self._refine_estimates()
        self.version += 1

    def _refine_estimates(self) -> None:
        # Only the last two samples' finite differences depend on the newest position.
        n = self._n
        lo = max(0, n - 3)
        t, p = self._t[lo:n], self._pos[lo:n]
        v_fd, a_fd = _fd_velocity(t, p), _fd_acceleration(t, p)
        for k in range(max(0, n - 2), n):
            if self._vel_est[k]:
                self._vel[k] = v_fd[k - lo]
            if self._acc_est[k]:
                self._acc[k] = a_fd[k - lo]
        if n == 3 and self._acc_est[0]:
            self._acc[0] = a_fd[0]  # the first sample copies its neighbour once one exists

    def _grow(self, capacity: int) -> None:
        blk = np.zeros((capacity // BLOCK_SEGMENTS + 2, 4))
        blk[: len(self._blk)] = self._blk
        self._blk = blk
        for name in ("_t", "_pos", "_vel", "_acc", "_jerk", "_yaw", "_seg", "_vel_est", "_acc_est"):
            old = getattr(self, name)
            new = np.zeros((capacity,) + old.shape[1:], dtype=old.dtype)
            new[: self._n] = old[: self._n]
            setattr(self, name, new)

    # ----------------------------------------------------------------- queries
    def __len__(self) -> int:
        return self._n

    def _require_samples(self) -> None:
        if self._n == 0:
            raise ValueError("trajectory has no samples")

    @property
    def t_start_s(self) -> float:
        """a [s], the first sample time."""
        self._require_samples()
        return float(self._t[0])

    @property
    def t_end_s(self) -> float:
        """b [s], the last sample time."""
        self._require_samples()
        return float(self._t[self._n - 1])

    def _view(self, arr: np.ndarray) -> np.ndarray:
        v = arr[: self._n]
        v.flags.writeable = False
        return v

    @property
    def t_s(self) -> np.ndarray:
        return self._view(self._t)

    @property
    def position_ned_m(self) -> np.ndarray:
        return self._view(self._pos)

    @property
    def velocity_ned_m_s(self) -> np.ndarray:
        return self._view(self._vel)

    @property
    def acceleration_ned_m_s2(self) -> np.ndarray:
        return self._view(self._acc)

    @property
    def jerk_ned_m_s3(self) -> np.ndarray:
        return self._view(self._jerk)

    @property
    def yaw_rad(self) -> np.ndarray:
        return self._view(self._yaw)

    def buffers(self):
        """``(t, pos, vel, acc, jerk, yaw, n)``: the raw buffers (only the first n rows are
        valid) for njit kernels. Do not write to them; they are replaced when the trajectory grows."""
        return self._t, self._pos, self._vel, self._acc, self._jerk, self._yaw, self._n

    def segments(self) -> np.ndarray:
        """Raw (capacity, 4) buffer of polyline segments ``[e_x, e_y, e_z, 1/|e|^2]``, row k from
        sample k to k+1 (rows < n-1 valid), for the nearest-point kernel. Do not write to it."""
        return self._seg

    def blocks(self) -> np.ndarray:
        """Raw buffer of the segment blocks' bounding spheres (see :func:`update_blocks`)."""
        return self._blk

    def sample(self, t_s: float) -> TrajectorySample:
        """x_d and derivatives at ``t_s`` [s] (module docstring for interpolation and clamping)."""
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError("sample: t_s is not finite")
        self._require_samples()
        out = self._out
        tc = interpolate_into(self._t, self._pos, self._vel, self._acc, self._jerk, self._yaw, self._n, t, out)
        return TrajectorySample(
            t_s=float(tc),
            position_ned_m=out[0:3].copy(),
            velocity_ned_m_s=out[3:6].copy(),
            acceleration_ned_m_s2=out[6:9].copy(),
            jerk_ned_m_s3=out[9:12].copy(),
            yaw_rad=float(out[12]),
        )

    def __repr__(self) -> str:
        if self._n == 0:
            return "Trajectory(empty)"
        return f"Trajectory({self._n} samples, t in [{self.t_start_s:g}, {self.t_end_s:g}] s, version {self.version})"
