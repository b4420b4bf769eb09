"""Trajectory differentiation, eq. (9) with the sign corrected (paper-notes erratum 1).

For the vehicle position x, t_1 is the time of the point of x_d closest to x, and

    v_1 = k (x_d(t_1) - x) + x_d'(t_1)     if t_1 != b
    v_1 = k (x_d(b) - x)                   if t_1 == b

The paper prints ``(x - x_d(t_1)) / dt``: with that sign the position error obeys e' = +e/dt and
diverges. Here the gain k [1/s] is a constructor argument: the controller passes the
paper-literal 1/dt or a finite gain (paper-notes: 1/dt is a barely damped stiff spring; 1-4 1/s
was stable). ``correction_limit_m_s`` optionally saturates the norm of k (x_d(t_1) - x).

Nearest point. t_1 is searched on the polyline through the samples (projection onto each
segment, so t_1 has sub-sample resolution; time is linear along a segment). Then x_d(t_1) and
x_d'(t_1) are the trajectory's own interpolation at t_1 (:func:`autopilot.laws.trajectory.interpolate_into`),
so ``x_ref`` equals ``trajectory.sample(t1).position_ned_m``.

* First call after :meth:`DifferentialTrajectory.reset` (or on a different trajectory object),
  with a time hint (the controllers pass the current time ``state.t_s``): local search around
  the hint clamped to [t_start, t_end]; only when that answer is farther than ``far_m``, the
  global exact search below. So on a repeating path t_1 starts on the loop being flown *now*:
  an upload that begins a few ms after the current time (uploads must lie > 2 periods ahead)
  and whose x_d(t_start) is not exactly where the vehicle is would otherwise be matched one
  lap later by the global search's earliest exact tie.
* First call without a hint: global exact search over all segments; among the points within a
  small tolerance of the minimum distance the *earliest* is taken (on a multi-loop circle every
  loop has the same point: flying starts on the first loop), then refined by a local search
  around it.
* Every later call: local search over the segments within ``search_window_s`` of the previous
  t_1, both directions (capped at :data:`MAX_LOCAL_SEGMENTS` per side). This warm start is what
  keeps t_1 advancing loop after loop instead of jumping to another loop that passes through the
  same point. The window must be shorter than the period of any repetition in the path.
* Global fallback: only when the local answer is farther than ``far_m``, a coarse scan (at most
  :data:`MAX_COARSE_SEGMENTS` chords through every s-th sample) finds a candidate region (the one
  nearest in time to the previous t_1 among those nearly as close as the best), refined by a
  local search there; it replaces the local answer only when at most half as far. So the cost
  per step is bounded whatever the trajectory's length.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from autopilot.laws.trajectory import BLOCK_SEGMENTS, Trajectory, find_segment, interpolate_into
from sitl_common.jit import njit

MAX_LOCAL_SEGMENTS = 4096  # per side of the previous t_1: bounds a step on densely sampled input
MAX_COARSE_SEGMENTS = 1024  # chords of the coarse global scan
_TIE_ABS_M = 1e-4  # first call: points this close to the best count as ties (earliest wins)
_TIE_REL = 1e-3  # ... plus this fraction of the best distance
_FALLBACK_TIE_FRACTION = 0.1  # coarse candidates within far_m * this of the best count as ties
_FALLBACK_RATIO = 0.5  # the global candidate must be at most this fraction of the local distance


class DiffTrajOutput(NamedTuple):
    """Result of one eq. (9) evaluation (an immutable record).

    Attributes:
        v1_ned_m_s: v_1, desired velocity in NED [m/s], shape (3,).
        t1_s: t_1, trajectory time of the reference point [s].
        x_ref_ned_m: x_d(t_1) [m], shape (3,).
        at_end: True when t_1 == b (the velocity feed-forward is dropped).
        distance_m: |x_d(t_1) - x| [m].
        yaw_rad: psi_d(t_1) [rad], the trajectory's yaw at the reference point (eq. 11).
    """

    v1_ned_m_s: np.ndarray
    t1_s: float
    x_ref_ned_m: np.ndarray
    at_end: bool
    distance_m: float
    yaw_rad: float = 0.0


@njit
def _scan_segments(pos, t, lo, hi, x0, x1, x2, stride, n):
    """Nearest point of x on the chords (k, min(k+stride, n-1)) for k = lo, lo+stride, ... < hi.

    Returns ``(d2_min, t_at_min, chords_examined)``; times are linear along each chord.
    """
    best_d2 = math.inf
    best_t = t[lo]
    count = 0
    k = lo
    while k < hi:
        j = min(k + stride, n - 1)
        ax = pos[k, 0]
        ay = pos[k, 1]
        az = pos[k, 2]
        ex = pos[j, 0] - ax
        ey = pos[j, 1] - ay
        ez = pos[j, 2] - az
        l2 = ex * ex + ey * ey + ez * ez
        u = 0.0
        if l2 > 0.0:
            u = ((x0 - ax) * ex + (x1 - ay) * ey + (x2 - az) * ez) / l2
            u = min(1.0, max(0.0, u))
        dx = ax + u * ex - x0
        dy = ay + u * ey - x1
        dz = az + u * ez - x2
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < best_d2:
            best_d2 = d2
            best_t = t[k] + u * (t[j] - t[k])
        count += 1
        k += stride
    return best_d2, best_t, count


@njit
def _scan_fine(t, pos, seg, lo, hi, x0, x1, x2):
    """:func:`_scan_segments` with stride 1 over segments [lo, hi), using the trajectory's
    precomputed edges and inverse squared lengths (the hot loop: no division)."""
    best_d2 = math.inf
    best_k = lo
    best_u = 0.0
    for k in range(lo, hi):
        wx = x0 - pos[k, 0]
        wy = x1 - pos[k, 1]
        wz = x2 - pos[k, 2]
        ex = seg[k, 0]
        ey = seg[k, 1]
        ez = seg[k, 2]
        u = (wx * ex + wy * ey + wz * ez) * seg[k, 3]
        u = min(1.0, max(0.0, u))
        dx = wx - u * ex
        dy = wy - u * ey
        dz = wz - u * ez
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < best_d2:
            best_d2 = d2
            best_k = k
            best_u = u
    return best_d2, t[best_k] + best_u * (t[best_k + 1] - t[best_k]), hi - lo


@njit
def _local_search(t, pos, seg, blk, n, x0, x1, x2, t_center, window_s):
    """Exact nearest point on the segments within ``window_s`` of ``t_center`` (capped).

    The block holding ``t_center`` is scanned first; every other block of the window is scanned
    only if its bounding sphere could hold a nearer point, so near the path a step costs a few
    dozen sphere tests and a couple of blocks, not the whole window.
    """
    ic = find_segment(t, n, t_center)
    lo = max(find_segment(t, n, t_center - window_s), ic - MAX_LOCAL_SEGMENTS)
    hi = min(find_segment(t, n, t_center + window_s), ic + MAX_LOCAL_SEGMENTS) + 1
    bc = ic // BLOCK_SEGMENTS
    best_d2, best_t, count = _scan_fine(
        t, pos, seg, max(lo, bc * BLOCK_SEGMENTS), min(hi, (bc + 1) * BLOCK_SEGMENTS), x0, x1, x2
    )
    for b in range(lo // BLOCK_SEGMENTS, (hi - 1) // BLOCK_SEGMENTS + 1):
        if b == bc:
            continue
        count += 1
        dx = x0 - blk[b, 0]
        dy = x1 - blk[b, 1]
        dz = x2 - blk[b, 2]
        lb = math.sqrt(dx * dx + dy * dy + dz * dz) - blk[b, 3]
        if lb > 0.0 and lb * lb >= best_d2:
            continue
        d2, tb, c = _scan_fine(t, pos, seg, max(lo, b * BLOCK_SEGMENTS), min(hi, (b + 1) * BLOCK_SEGMENTS), x0, x1, x2)
        count += c
        # equal distances: keep the earlier time (the order blocks are visited must not matter)
        if d2 < best_d2 or (d2 == best_d2 and tb < best_t):
            best_d2 = d2
            best_t = tb
    return best_d2, best_t, count


@njit
def _first_search(t, pos, seg, blk, n, x0, x1, x2, window_s):
    """Global exact search: the earliest of the (near-)nearest points, refined locally."""
    d2_min, _, count = _scan_fine(t, pos, seg, 0, n - 1, x0, x1, x2)
    d_tie = math.sqrt(d2_min) * (1.0 + _TIE_REL) + _TIE_ABS_M
    d2_tie = d_tie * d_tie
    t_seed = t[0]
    for k in range(n - 1):
        d2, tk, _ = _scan_fine(t, pos, seg, k, k + 1, x0, x1, x2)
        count += 1
        if d2 <= d2_tie:
            t_seed = tk
            break
    d2, t1, c = _local_search(t, pos, seg, blk, n, x0, x1, x2, t_seed, window_s)
    return d2, t1, count + c


@njit
def _coarse_search(t, pos, seg, blk, n, x0, x1, x2, t_prev, window_s, far_m):
    """Bounded global scan on coarse chords, then a local search in the chosen region."""
    stride = max(1, (n - 2) // MAX_COARSE_SEGMENTS + 1)
    d2_min, _, count = _scan_segments(pos, t, 0, n - 1, x0, x1, x2, stride, n)
    d_tie = math.sqrt(d2_min) + _FALLBACK_TIE_FRACTION * far_m
    d2_tie = d_tie * d_tie
    best_dt = math.inf
    t_seed = t[0]
    k = 0
    while k < n - 1:
        d2, tc, _ = _scan_segments(pos, t, k, k + 1, x0, x1, x2, stride, n)
        count += 1
        if d2 <= d2_tie and abs(tc - t_prev) < best_dt:
            best_dt = abs(tc - t_prev)
            t_seed = tc
        k += stride
    d2, t1, c = _local_search(t, pos, seg, blk, n, x0, x1, x2, t_seed, window_s)
    return d2, t1, count + c


@njit
def difftraj_kernel(
    t,
    pos,
    vel,
    acc,
    jerk,
    yaw,
    seg,
    blk,
    n,
    x,
    t_prev,
    have_prev,
    t_hint,
    have_hint,
    window_s,
    far_m,
    gain_1_s,
    limit_m_s,
    ref_out,
    v1_out,
):
    """One eq. (9) step. Fills ``ref_out`` (14, see ``interpolate_into``) at t_1 and ``v1_out``
    (3,); returns ``(t1, distance_m, at_end, segments_examined, used_global)``.

    Without a previous t_1 (``have_prev`` False) and with ``have_hint``, the search starts
    locally at ``t_hint`` clamped to the trajectory (module docstring)."""
    x0 = x[0]
    x1 = x[1]
    x2 = x[2]
    used_global = False
    count = 0
    if n == 1:
        t1 = t[0]
    elif not have_prev:
        d2 = math.inf
        t1 = t[0]
        if have_hint:
            th = min(max(t_hint, t[0]), t[n - 1])
            d2, t1, count = _local_search(t, pos, seg, blk, n, x0, x1, x2, th, window_s)
        if d2 > far_m * far_m:
            _, t1, cg = _first_search(t, pos, seg, blk, n, x0, x1, x2, window_s)
            count += cg
            used_global = True
    else:
        d2, t1, count = _local_search(t, pos, seg, blk, n, x0, x1, x2, t_prev, window_s)
        if d2 > far_m * far_m:
            d2g, t1g, cg = _coarse_search(t, pos, seg, blk, n, x0, x1, x2, t_prev, window_s, far_m)
            count += cg
            if d2g < _FALLBACK_RATIO * _FALLBACK_RATIO * d2:
                t1 = t1g
                used_global = True
    interpolate_into(t, pos, vel, acc, jerk, yaw, n, t1, ref_out)
    at_end = t1 >= t[n - 1]
    cx = gain_1_s * (ref_out[0] - x0)
    cy = gain_1_s * (ref_out[1] - x1)
    cz = gain_1_s * (ref_out[2] - x2)
    cn = math.sqrt(cx * cx + cy * cy + cz * cz)
    if cn > limit_m_s:
        s = limit_m_s / cn
        cx *= s
        cy *= s
        cz *= s
    if at_end:
        v1_out[0] = cx
        v1_out[1] = cy
        v1_out[2] = cz
    else:
        v1_out[0] = cx + ref_out[3]
        v1_out[1] = cy + ref_out[4]
        v1_out[2] = cz + ref_out[5]
    dx = ref_out[0] - x0
    dy = ref_out[1] - x1
    dz = ref_out[2] - x2
    return t1, math.sqrt(dx * dx + dy * dy + dz * dz), at_end, count, used_global


class DifferentialTrajectory:
    """Eq. (9), sign corrected, with a warm-started nearest-point search (module docstring).

    Args:
        gain_1_s: k [1/s], the position gain (paper-literal: 1/dt).
        correction_limit_m_s: saturation of |k (x_d(t_1) - x)| [m/s]; ``math.inf`` = none.
        search_window_s: half-width [s] of the local search around the previous t_1; shorter
            than the period of any loop of the path.
        far_m: local answers farther than this [m] trigger the bounded global fallback.

    Diagnostics of the last :meth:`update`: ``samples_examined`` (segments projected),
    ``used_global_search``; ``global_searches`` counts global searches since construction.
    """

    def __init__(
        self, gain_1_s: float, correction_limit_m_s: float = math.inf, search_window_s: float = 0.5, far_m: float = 1.0
    ):
        for name, v in (("gain_1_s", gain_1_s), ("search_window_s", search_window_s), ("far_m", far_m)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"DifferentialTrajectory: {name} must be finite and > 0, got {v}")
        if not (correction_limit_m_s > 0.0):  # also rejects NaN; inf allowed
            raise ValueError(f"DifferentialTrajectory: correction_limit_m_s must be > 0, got {correction_limit_m_s}")
        self.gain_1_s = float(gain_1_s)
        self.correction_limit_m_s = float(correction_limit_m_s)
        self.search_window_s = float(search_window_s)
        self.far_m = float(far_m)
        self._ref = np.empty(14)
        self._v1 = np.empty(3)
        self.global_searches = 0
        self.reset()

    def reset(self) -> None:
        """Forget the previous t_1: the next update starts at its time hint, or searches globally."""
        self._trajectory: Trajectory | None = None
        self._t1_prev = 0.0
        self.samples_examined = 0
        self.used_global_search = False

    def update(self, position_ned_m, trajectory: Trajectory, t_hint_s: float | None = None) -> DiffTrajOutput:
        """v_1 for the vehicle at ``position_ned_m`` (NED [m]) on ``trajectory``.

        ``t_hint_s`` [s]: where to start looking when there is no previous t_1 on this
        trajectory (after :meth:`reset` or on a new trajectory object), normally the current
        time; ignored otherwise. None (or non-finite) = the global search (module docstring).

        Raises ValueError on an empty trajectory (the warm start is then unchanged). The position
        is the validated state's (``VehicleState``), not checked again here.
        """
        x = position_ned_m
        t, pos, vel, acc, jerk, yaw, n = trajectory.buffers()
        if n == 0:
            raise ValueError("trajectory has no samples")
        have_prev = trajectory is self._trajectory
        have_hint = t_hint_s is not None and math.isfinite(t_hint_s)
        t1, dist, at_end, count, used_global = difftraj_kernel(
            t,
            pos,
            vel,
            acc,
            jerk,
            yaw,
            trajectory.segments(),
            trajectory.blocks(),
            n,
            x,
            self._t1_prev,
            have_prev,
            float(t_hint_s) if have_hint and t_hint_s is not None else 0.0,
            have_hint,
            self.search_window_s,
            self.far_m,
            self.gain_1_s,
            self.correction_limit_m_s,
            self._ref,
            self._v1,
        )
        self._trajectory = trajectory
        self._t1_prev = t1
        self.samples_examined = count
        self.used_global_search = used_global
        if used_global:
            self.global_searches += 1
        return DiffTrajOutput(
            v1_ned_m_s=self._v1.copy(),
            t1_s=float(t1),
            x_ref_ned_m=self._ref[0:3].copy(),
            at_end=bool(at_end),
            distance_m=float(dist),
            yaw_rad=float(self._ref[12]),
        )
