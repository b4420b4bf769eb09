"""The figure-eight, Lissajous and minimum-snap trajectories (autopilot/laws/trajectory_shapes.py):
the derivatives are those of the positions (to jerk, what Lee consumes), the minimum-snap
polynomial passes its waypoints at rest at both ends with derivatives continuous to the 6th, and
it is the minimum: adding any admissible perturbation increases the snap cost. And the path
geometry the metrics use on them (gcs_tools/path_geometry.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.laws.trajectory_shapes import (
    _derivative_row,
    figure_eight,
    lissajous,
    min_snap,
    min_snap_coefficients,
)
from gcs_tools.path_geometry import polyline_distance_m, schedule_lag_s

WAYPOINTS = [[0, 0, 0], [4, 0, -1], [4, 4, 0], [0, 4, -1], [0, 0, 0]]
TIMES = [0.0, 4.0, 8.0, 12.0, 16.0]


def _fd(traj):
    """Central differences of position, velocity, acceleration vs the stored next derivative."""
    t = traj.t_s
    out = []
    for lo, hi in ((traj.position_ned_m, traj.velocity_ned_m_s), (traj.velocity_ned_m_s, traj.acceleration_ned_m_s2),
                   (traj.acceleration_ned_m_s2, traj.jerk_ned_m_s3)):  # fmt: skip
        d = np.gradient(lo, t, axis=0)
        out.append(np.max(np.abs(d[2:-2] - hi[2:-2])) / max(1e-9, np.max(np.abs(hi))))
    return out


@pytest.mark.parametrize(
    "build",
    [
        lambda: figure_eight(2.0, 0.5, duration_s=13.0),
        lambda: lissajous([2.0, 2.0, 0.5], [0.6, 0.9, 0.3], [0.3, 0.0, 1.0], duration_s=21.0),
        lambda: min_snap(WAYPOINTS, TIMES, duration_s=15.9),
    ],
    ids=["figure8", "lissajous", "min_snap"],
)
def test_derivatives_are_those_of_the_positions(build):
    for rel in _fd(build()):  # 1 ms samples: the central difference's error is ~1e-6 of the scale
        assert rel < 1e-4


def test_figure_eight_is_gerono_and_starts_at_the_crossing_at_top_speed():
    tr = figure_eight(2.0, 0.5, center_ned_m=(1.0, -1.0, -3.0))
    s = tr.sample(0.0)
    np.testing.assert_allclose(s.position_ned_m, [1.0, -1.0, -3.0])
    np.testing.assert_allclose(s.velocity_ned_m_s, [1.0, 1.0, 0.0])
    p = tr.position_ned_m - [1.0, -1.0, -3.0]
    # Gerono: x^4 = a^2 (x^2 - y^2) with x = north / a ... in the form y^2 = x^2 (a^2 - x^2) / a^2
    np.testing.assert_allclose(p[:, 1] ** 2, p[:, 0] ** 2 * (4.0 - p[:, 0] ** 2) / 4.0, atol=1e-12)
    assert tr.t_end_s == pytest.approx(4 * math.pi)  # one loop by default


def test_min_snap_passes_its_waypoints_at_rest_at_both_ends_and_rests_after():
    tr = min_snap(WAYPOINTS, TIMES, duration_s=20.0)
    for tk, w in zip(TIMES, WAYPOINTS):
        np.testing.assert_allclose(tr.sample(tk).position_ned_m, w, atol=1e-9)
    for tk in (0.0, 16.0, 18.0):
        s = tr.sample(tk)
        for v in (s.velocity_ned_m_s, s.acceleration_ned_m_s2, s.jerk_ned_m_s3):
            np.testing.assert_allclose(v, 0.0, atol=1e-9)
    np.testing.assert_allclose(tr.sample(19.0).position_ned_m, WAYPOINTS[-1], atol=1e-9)


def test_min_snap_derivatives_to_the_sixth_are_continuous_at_the_interior_waypoints():
    coef = min_snap_coefficients(WAYPOINTS, TIMES)
    seg = np.diff(TIMES)
    for k in range(len(seg) - 1):
        for order in range(1, 7):
            left = _derivative_row(1.0, order) @ coef[k] / seg[k] ** order
            right = _derivative_row(0.0, order) @ coef[k + 1] / seg[k + 1] ** order
            np.testing.assert_allclose(left, right, atol=1e-8 * max(1.0, np.max(np.abs(left))))


_S = np.linspace(0.0, 1.0, 2001)
_BASIS4 = np.array([_derivative_row(x, 4) for x in _S])  # d^4/ds^4 of [1, s, ..., s^7] on the grid


def _snap_cost(coef, seg, bump=None):
    """int |x''''|^2 dt of the polynomial, plus ``bump = (segment, vector)``: that vector times
    s^4 (1 - s)^4 added on that segment (zero with derivatives 1..3 at both its ends, so the sum
    still passes the waypoints, rests at both ends and is C3: an admissible competitor)."""
    from numpy.polynomial import polynomial as P

    s = _S
    q4 = P.polyder(P.polymul(P.polypow([0, 1], 4), P.polypow([1, -1], 4)), 4)
    total = 0.0
    for k in range(len(seg)):
        rows = _BASIS4 @ coef[k] / seg[k] ** 4
        if bump is not None and bump[0] == k:
            rows = rows + np.outer(P.polyval(s, q4), bump[1]) / seg[k] ** 4
        total += np.trapezoid(np.sum(rows**2, axis=1), s * seg[k])
    return total


def test_min_snap_is_the_minimum_of_the_snap_cost():
    """Any admissible perturbation raises int |x''''|^2 dt (a degree-8 bump on one segment, in
    random directions and at several sizes; the cost is quadratic in the bump, so a direction of
    descent would show at the small size)."""
    coef = min_snap_coefficients(WAYPOINTS, TIMES)
    seg = np.diff(TIMES)
    best = _snap_cost(coef, seg)
    rng = np.random.default_rng(3)
    for _ in range(8):
        k = int(rng.integers(len(seg)))
        for size in (1e-3, 0.1, 3.0):
            assert _snap_cost(coef, seg, (k, size * rng.normal(size=3))) > best


def test_min_snap_refuses_bad_waypoints():
    with pytest.raises(ValueError, match="at least|m >= 2"):
        min_snap([[0, 0, 0]], [0.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        min_snap(WAYPOINTS, [0, 4, 4, 12, 16])


def test_polyline_distance_is_the_distance_to_the_curve():
    tr = figure_eight(2.0, 0.5)
    p = tr.position_ned_m
    normal = np.array([[0.0, 0.0, 1.0]])  # the curve is horizontal: straight down is normal to it
    d = polyline_distance_m(p[::97] + 0.3 * normal, p)
    np.testing.assert_allclose(d, 0.3, atol=1e-9)
    assert np.isnan(polyline_distance_m(np.array([[np.nan, 0, 0]]), p)[0])


def test_schedule_lag_follows_the_vehicle_through_the_figure_eight_crossing_and_resting_ends():
    tr = figure_eight(2.0, 0.5, duration_s=30.0)
    t = np.arange(0.0, 30.0, 0.004)
    lag_true = np.minimum(0.2 * t, 0.9)  # falls behind, then keeps 0.9 s (through 4 crossings)
    x = np.array([tr.sample(max(tk - lk, 0.0)).position_ned_m for tk, lk in zip(t, lag_true)])
    lag = schedule_lag_s(t, x, tr.t_s, tr.position_ned_m)
    assert np.max(np.abs(lag - lag_true)) < 2e-3  # the 1 ms grid
    ms = min_snap(WAYPOINTS, TIMES, duration_s=20.0)
    t2 = np.arange(0.0, 20.0, 0.004)
    x2 = np.array([ms.sample(tk).position_ned_m for tk in t2])  # on the schedule, resting from 16 s
    assert np.max(np.abs(schedule_lag_s(t2, x2, ms.t_s, ms.position_ned_m))) < 2e-3
