"""Distance to a sampled path and the lag behind its schedule, for paths without a closed form
(figure-eight, Lissajous, minimum snap: :mod:`autopilot.laws.trajectory_shapes`). Pure numpy/scipy.

- :func:`polyline_distance_m`: distance [m] from each point to the polyline through the path's
  samples (the nearest sample by a k-d tree, then the two segments beside it; with samples 1 ms
  apart this is the distance to the curve within a few micrometres on the paths flown here);
- :func:`schedule_lag_s`: t - tau(t) [s], where tau is the time of the path point nearest the
  vehicle, followed continuously (each row searches within ``window_s`` of the previous tau), so
  a figure-eight's crossing does not make the nearest point jump to the other lobe; among samples
  within :data:`TIE_M` of the nearest (a schedule at rest) the one nearest in time to t.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

TIE_M = 1e-3  # [m] nearest-point candidates closer than this to the nearest count as equally near


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each row of p to the segment a-b of the same row."""
    e = b - a
    l2 = np.einsum("ij,ij->i", e, e)
    s = np.clip(np.einsum("ij,ij->i", p - a, e) / np.where(l2 > 0.0, l2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * e), axis=1)


def polyline_distance_m(points_ned_m: np.ndarray, path_ned_m: np.ndarray) -> np.ndarray:
    """Distance [m] from each point (m, 3) to the polyline through ``path_ned_m`` (k, 3); NaN for
    non-finite points."""
    x = np.asarray(points_ned_m, dtype=float)
    path = np.asarray(path_ned_m, dtype=float)
    out = np.full(len(x), np.nan)
    ok = np.all(np.isfinite(x), axis=1)
    if not ok.any():
        return out
    d, i = cKDTree(path).query(x[ok])
    if len(path) > 1:
        lo, hi = np.maximum(i - 1, 0), np.minimum(i + 1, len(path) - 1)
        d = np.minimum(d, np.minimum(_segment_distance(x[ok], path[lo], path[i]),
                                     _segment_distance(x[ok], path[i], path[hi])))  # fmt: skip
    out[ok] = d
    return out


def schedule_lag_s(t_s: np.ndarray, position_ned_m: np.ndarray, path_t_s: np.ndarray, path_ned_m: np.ndarray,
                   window_s: float = 1.0) -> np.ndarray:  # fmt: skip
    """Lag [s] of the vehicle behind the schedule: t - tau, tau the time of the nearest path sample
    followed continuously from the path's start (module docstring). Rows in time order; NaN for
    non-finite positions (tau carries over)."""
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(position_ned_m, dtype=float)
    pt = np.asarray(path_t_s, dtype=float)
    path = np.asarray(path_ned_m, dtype=float)
    out = np.full(len(t), np.nan)
    tau = pt[0]
    prev_t = t[0] if len(t) else 0.0
    for k in range(len(t)):
        if not np.all(np.isfinite(x[k])):
            continue
        lo = np.searchsorted(pt, tau - window_s)
        hi = np.searchsorted(pt, tau + window_s + max(t[k] - prev_t, 0.0), side="right")
        d2 = np.sum((path[lo:hi] - x[k]) ** 2, axis=1)
        # Points within TIE_M of the nearest are indistinguishable: take the one nearest in time
        # to now. Where the schedule rests (or creeps up to a rest, x_d - x_end ~ (t_end - t)^4
        # for minimum snap) resting on the end point is then no lag; elsewhere the bias is at
        # most TIE_M / speed (1 ms at 1 m/s).
        ties = np.flatnonzero(np.sqrt(d2) <= np.sqrt(d2.min()) + TIE_M)
        tau = pt[lo + ties[np.argmin(np.abs(pt[lo + ties] - t[k]))]]
        prev_t = t[k]
        out[k] = t[k] - tau
    return out
