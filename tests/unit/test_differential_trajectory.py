"""autopilot.laws.differential_trajectory: eq. (9) with the sign corrected, and its nearest-point search."""

import math

import numpy as np
import pytest

from autopilot.laws import differential_trajectory as dtmod
from autopilot.laws.differential_trajectory import DifferentialTrajectory
from autopilot.laws.trajectory import BLOCK_SEGMENTS, Trajectory


def brute_force_nearest(traj, x):
    """Reference: project x on every polyline segment; (distance, t) of the nearest (earliest on ties)."""
    p, t = traj.position_ned_m, traj.t_s
    a, e = p[:-1], np.diff(p, axis=0)
    l2 = np.sum(e * e, axis=1)
    u = np.clip(np.sum((x - a) * e, axis=1) / np.where(l2 > 0, l2, 1.0), 0.0, 1.0)
    d = np.linalg.norm(a + u[:, None] * e - x, axis=1)
    k = int(np.argmin(d))
    return d[k], t[k] + u[k] * (t[k + 1] - t[k])


def polyline_point(traj, t1):
    k = min(np.searchsorted(traj.t_s, t1, side="right") - 1, len(traj) - 2)
    f = (t1 - traj.t_s[k]) / (traj.t_s[k + 1] - traj.t_s[k])
    return traj.position_ned_m[k] + f * (traj.position_ned_m[k + 1] - traj.position_ned_m[k])


def smooth_curve(n=4000, duration=8.0):
    """A smooth 3-D curve that never comes back near itself (z climbs 0.8 m per radian of t)."""
    t = np.linspace(0.0, duration, n)
    pos = np.stack([3 * np.cos(t) + 0.5 * np.sin(3 * t), 2 * np.sin(t) + 0.3 * np.cos(5 * t), -0.8 * t], axis=1)
    return Trajectory.from_arrays(t, pos, yaw_rad=np.angle(np.exp(0.7j * t)))


def test_nearest_point_matches_brute_force_near_a_circle_and_a_3d_curve():
    rng = np.random.default_rng(1)
    for traj in (Trajectory.circle(2.0, 1.3, center_ned_m=(1, 2, -3), sample_dt_s=0.01), smooth_curve()):
        dt_law = DifferentialTrajectory(gain_1_s=2.0)
        for _ in range(60):
            t_true = rng.uniform(traj.t_start_s, traj.t_end_s)
            x = traj.sample(t_true).position_ned_m + rng.normal(scale=0.2, size=3)
            dt_law.reset()  # global search each time
            out = dt_law.update(x, traj)
            d_ref, t_ref = brute_force_nearest(traj, x)
            # t1 is the polyline's nearest point; x_ref is the trajectory's own interpolation there
            assert np.linalg.norm(polyline_point(traj, out.t1_s) - x) == pytest.approx(d_ref, abs=1e-12)
            assert out.t1_s == pytest.approx(t_ref, abs=1e-9)
            s = traj.sample(out.t1_s)
            np.testing.assert_array_equal(out.x_ref_ned_m, s.position_ned_m)
            assert out.yaw_rad == s.yaw_rad
            assert out.distance_m == pytest.approx(np.linalg.norm(s.position_ned_m - x), abs=1e-14)
            np.testing.assert_allclose(out.v1_ned_m_s, 2.0 * (s.position_ned_m - x) + s.velocity_ned_m_s, atol=1e-12)


def test_warm_started_search_matches_brute_force_along_a_noisy_flight():
    rng = np.random.default_rng(2)
    traj = smooth_curve()
    law = DifferentialTrajectory(gain_1_s=1.0, search_window_s=0.3)
    for t in np.arange(0.0, 8.0, 0.01):
        # noise small enough that the nearest point moves less than the window per step
        x = traj.sample(t).position_ned_m + rng.normal(scale=0.03, size=3)
        out = law.update(x, traj)
        d_ref, t_ref = brute_force_nearest(traj, x)
        assert out.t1_s == pytest.approx(t_ref, abs=1e-9)
        assert np.linalg.norm(polyline_point(traj, out.t1_s) - x) == pytest.approx(d_ref, abs=1e-12)
    assert law.global_searches == 1  # the first call only


def test_t1_advances_loop_after_loop_on_a_multi_loop_circle():
    r, w = 2.0, 5.25
    loops = 4
    traj = Trajectory.circle(r, w, duration_s=loops * 2 * math.pi / w, sample_dt_s=1e-3)
    law = DifferentialTrajectory(gain_1_s=3.0)
    t1s = []
    # the vehicle flies the circle slightly outside it and slower than the schedule
    # until 0.25 rad past the end: farther on (> far_m from the end point) the vehicle is nearer
    # the last loop's earlier part again, and t1 rightly goes back there
    for k in range(int(loops * 2 * math.pi / w / 0.002 * 1.25 * 1.01)):
        phase = 0.8 * w * k * 0.002
        x = np.array([(r + 0.1) * math.cos(phase), (r + 0.1) * math.sin(phase), 0.05])
        out = law.update(x, traj)
        t1s.append(out.t1_s)
        if phase < loops * 2 * math.pi - 0.01:
            assert out.t1_s == pytest.approx(phase / w, abs=2e-3)  # same loop as the vehicle, same phase
    assert np.all(np.diff(t1s) >= 0.0)
    assert t1s[-1] == traj.t_end_s and out.at_end
    assert law.global_searches == 1


def test_first_search_on_a_multi_loop_circle_starts_on_the_first_loop():
    traj = Trajectory.circle(2.0, 5.25, duration_s=15.0, sample_dt_s=1e-3)
    law = DifferentialTrajectory(gain_1_s=1.0)
    out = law.update(np.array([2.0 * math.cos(1.0), 2.0 * math.sin(1.0), 0.3]), traj)
    assert out.t1_s == pytest.approx(1.0 / 5.25, abs=1e-6)
    law.reset()
    out = law.update(np.array([0.0, 0.0, 0.0]), traj)  # the centre: every point ties
    assert out.t1_s < 2 * math.pi / 5.25


def upload_like_circle(r=2.0, w=math.pi / 4, t_start=0.009, duration=24.0):
    """A circle x_d(t) = r (cos wt, sin wt, 0) sampled every 1 ms from t_start (as a MAVLink upload
    that starts a few ms after now = 0), over several laps."""
    t = np.round(np.arange(t_start, duration, 1e-3), 9)
    pos = np.stack([r * np.cos(w * t), r * np.sin(w * t), 0 * t], axis=1)
    vel = np.stack([-r * w * np.sin(w * t), r * w * np.cos(w * t), 0 * t], axis=1)
    return Trajectory.from_arrays(t, pos, vel)


def test_time_hint_starts_the_first_search_on_the_current_lap():
    w = math.pi / 4
    lap = 2 * math.pi / w  # 8 s
    traj = upload_like_circle(w=w)
    x0 = np.array([2.0, 0.0, 0.0])  # x_d(0): not a sample; exactly on the path one lap later
    law = DifferentialTrajectory(gain_1_s=2.0)
    out = law.update(x0, traj)  # no hint: the earliest exact match, one lap on
    assert out.t1_s == pytest.approx(lap, abs=1e-6)
    law.reset()
    out = law.update(x0, traj, t_hint_s=0.0)  # hint = now, clamped to t_start
    assert out.t1_s == pytest.approx(traj.t_start_s, abs=1e-9)
    assert not law.used_global_search
    # the distance to the first sample is the arc flown in 9 ms
    assert out.distance_m == pytest.approx(2.0 * w * 0.009, rel=1e-3)
    # a hint within the path: the point of that lap
    law.reset()
    x = traj.sample(13.0).position_ned_m
    assert law.update(x, traj, t_hint_s=12.8).t1_s == pytest.approx(13.0, abs=1e-6)
    # the hint only seeds the first search: later calls are warm-started from t1
    assert law.update(x, traj, t_hint_s=1.0).t1_s == pytest.approx(13.0, abs=1e-6)


def test_time_hint_far_from_the_vehicle_falls_back_to_the_global_search():
    traj = smooth_curve()
    law = DifferentialTrajectory(gain_1_s=1.0, far_m=1.0)
    x = traj.sample(6.0).position_ned_m + 0.01  # nowhere near x_d(1 +- window)
    out = law.update(x, traj, t_hint_s=1.0)
    assert law.used_global_search and out.t1_s == pytest.approx(6.0, abs=0.02)
    law.reset()
    out_nan = law.update(x, traj, t_hint_s=math.nan)  # no usable hint: global
    assert law.used_global_search and out_nan.t1_s == out.t1_s


def test_end_of_trajectory_drops_the_feed_forward():
    traj = Trajectory.from_arrays(np.linspace(0.0, 2.0, 21), np.outer(np.linspace(0.0, 2.0, 21), [1.0, 0.5, 0.0]))
    assert np.any(traj.velocity_ned_m_s[-1] != 0.0)  # the last sample moves: feed-forward would be non-zero
    law = DifferentialTrajectory(gain_1_s=2.0)
    x = np.array([3.0, 1.0, -1.0])  # beyond the end of the segment
    out = law.update(x, traj)
    assert out.at_end and out.t1_s == traj.t_end_s
    np.testing.assert_allclose(out.x_ref_ned_m, [2.0, 1.0, 0.0])
    np.testing.assert_allclose(out.v1_ned_m_s, 2.0 * (np.array([2.0, 1.0, 0.0]) - x))
    before = law.update(np.array([1.0, 0.6, 0.0]), traj)
    assert not before.at_end
    np.testing.assert_allclose(
        before.v1_ned_m_s, 2.0 * (before.x_ref_ned_m - [1.0, 0.6, 0.0]) + [1.0, 0.5, 0.0], atol=1e-12
    )


def test_hold_trajectory_is_always_at_its_end():
    traj = Trajectory.hold([1.0, -2.0, -5.0], t_s=3.0)
    law = DifferentialTrajectory(gain_1_s=1.5)
    for x in ([0.0, 0.0, 0.0], [1.0, -2.0, -5.0], [50.0, 3.0, 1.0]):
        out = law.update(np.array(x), traj)
        assert out.at_end and out.t1_s == 3.0
        np.testing.assert_allclose(out.v1_ned_m_s, 1.5 * (np.array([1.0, -2.0, -5.0]) - x))
        assert out.distance_m == pytest.approx(np.linalg.norm(np.array([1.0, -2.0, -5.0]) - x))


def test_sign_v1_points_back_to_the_path():
    """Erratum 1: with the printed sign the correction pushes away; corrected, it pulls back."""
    r, w = 2.0, 1.0
    traj = Trajectory.circle(r, w, sample_dt_s=1e-3)
    law = DifferentialTrajectory(gain_1_s=4.0)
    for radius, direction in ((2.5, -1.0), (1.5, +1.0)):  # outside: inwards; inside: outwards
        law.reset()
        x = np.array([radius * math.cos(0.5), radius * math.sin(0.5), 0.0])
        out = law.update(x, traj)
        radial = x / np.linalg.norm(x)
        assert direction * (out.v1_ned_m_s @ radial) == pytest.approx(4.0 * 0.5, rel=1e-3)
        # and along the path it carries the schedule's velocity
        tangent = np.array([-math.sin(0.5), math.cos(0.5), 0.0])
        assert out.v1_ned_m_s @ tangent == pytest.approx(r * w, rel=1e-3)
    # a vertical offset is corrected too (NED: below the path -> negative z velocity = climb)
    law.reset()
    out = law.update(np.array([r, 0.0, 0.3]), traj)
    assert out.v1_ned_m_s[2] == pytest.approx(-4.0 * 0.3)


def test_correction_saturation_keeps_direction_and_limits_the_norm():
    traj = Trajectory.from_arrays([0.0, 10.0], [[0, 0, 0], [10, 0, 0]], velocity_ned_m_s=[[1, 0, 0], [1, 0, 0]])
    law = DifferentialTrajectory(gain_1_s=10.0, correction_limit_m_s=2.0)
    out = law.update(np.array([5.0, 3.0, -4.0]), traj)  # unsaturated correction would be 50 m/s
    correction = out.v1_ned_m_s - [1.0, 0.0, 0.0]
    assert np.linalg.norm(correction) == pytest.approx(2.0)
    np.testing.assert_allclose(correction / 2.0, [0.0, -0.6, 0.8], atol=1e-12)
    small = law.update(np.array([5.0, 0.03, 0.0]), traj)  # 0.3 m/s: below the limit, unchanged
    np.testing.assert_allclose(small.v1_ned_m_s, [1.0, -0.3, 0.0], atol=1e-12)


def test_recovers_after_a_jump_far_away_with_the_global_fallback():
    r, w = 5.0, 0.5  # the search window (0.5 s) covers only 0.25 rad: the far side is out of reach locally
    traj = Trajectory.circle(r, w, duration_s=30.0, sample_dt_s=0.01)
    law = DifferentialTrajectory(gain_1_s=1.0, far_m=1.0)
    for phase in np.linspace(0.0, 0.5, 20):
        out = law.update(np.array([r * math.cos(phase), r * math.sin(phase), 0.0]), traj)
    assert law.global_searches == 1
    x = np.array([r * math.cos(2.5), r * math.sin(2.5), 0.2])
    out = law.update(x, traj)  # teleported 10 m around the circle
    assert law.used_global_search and law.global_searches == 2
    assert out.t1_s == pytest.approx(2.5 / w, abs=1e-3)  # the nearest loop in time, not a later one
    assert out.distance_m == pytest.approx(0.2, abs=1e-3)
    out = law.update(x + [0.0, 0.0, 0.01], traj)  # and continues locally from there
    assert not law.used_global_search and out.t1_s == pytest.approx(2.5 / w, abs=1e-3)


def test_far_but_not_clearly_nearer_elsewhere_keeps_the_local_answer():
    traj = Trajectory.circle(2.0, 1.0, duration_s=10.0, sample_dt_s=0.01)
    law = DifferentialTrajectory(gain_1_s=1.0, far_m=1.0)
    law.update(np.array([2.0, 0.0, 0.0]), traj)
    out = law.update(np.array([0.0, 0.0, 0.0]), traj)  # centre: 2 m from every point of the circle
    assert not law.used_global_search and abs(out.t1_s) <= 0.5 + 1e-12


def test_local_search_cost_is_bounded_on_a_long_trajectory():
    n = 100_000
    dt = 1e-3
    t = np.arange(n) * dt
    pos = np.stack([np.cos(0.7 * t) * 4.0, np.sin(0.3 * t) * 6.0, -0.05 * t], axis=1)
    traj = Trajectory.from_arrays(t, pos)
    law = DifferentialTrajectory(gain_1_s=2.0, search_window_s=0.5)
    window_segments = 2 * 0.5 / dt
    for start in (0, 31_000, 77_777, n - 500):
        law.reset()
        law.update(pos[start] + 0.05, traj)
        assert law.samples_examined >= n - 1  # the first search is global and exact
        for k in range(start, min(start + 3000, n), 7):  # flying along the path, 7 ms per step
            out = law.update(pos[k] + [0.05, -0.02, 0.03], traj)
            assert out.t1_s == pytest.approx(t[k], abs=0.04)  # offset 6 cm, path speed >= 1.8 m/s
            # far below the window's ~1000 segments, and independent of n
            # (sphere tests of the window's blocks + the seed block + two more scanned blocks)
            assert law.samples_examined <= window_segments / BLOCK_SEGMENTS + 2 + 3 * BLOCK_SEGMENTS
            assert not law.used_global_search
    law.update(pos[50_000] + 0.05, traj)  # a jump: local answer far, bounded fallback
    assert law.used_global_search
    assert law.samples_examined <= 2 * dtmod.MAX_COARSE_SEGMENTS + 3 * window_segments
    assert law.update(pos[50_001], traj).t1_s == pytest.approx(t[50_001], abs=1e-9)


def test_appending_keeps_the_warm_start_and_a_new_trajectory_restarts_it():
    traj = Trajectory()
    law = DifferentialTrajectory(gain_1_s=1.0)
    for k in range(200):
        traj.append(0.01 * k, [0.01 * k, 0.0, 0.0])
        out = law.update(np.array([0.01 * k, 0.1, 0.0]), traj)
        assert out.t1_s == pytest.approx(0.01 * k)
    assert law.global_searches == 0  # the first call saw one sample; afterwards the warm start held
    law.update(np.array([0.0, 0.0, 0.0]), Trajectory.hold([0.0, 0.0, 0.0]))
    out = law.update(np.array([0.5, 0.0, 0.0]), traj)
    assert law.global_searches == 1  # a different trajectory object in between: no warm start
    assert out.t1_s == pytest.approx(0.5)


def test_bad_input_raises():
    traj = Trajectory.circle(1.0, 1.0)
    law = DifferentialTrajectory(gain_1_s=1.0)
    law.update(np.array([1.0, 0.0, 0.0]), traj)
    t1 = law._t1_prev
    with pytest.raises(ValueError, match="no samples"):
        law.update(np.zeros(3), Trajectory())
    assert law._t1_prev == t1
    for kwargs in (
        {"gain_1_s": 0.0},
        {"gain_1_s": math.inf},
        {"gain_1_s": 1.0, "correction_limit_m_s": 0.0},
        {"gain_1_s": 1.0, "correction_limit_m_s": math.nan},
        {"gain_1_s": 1.0, "search_window_s": -1.0},
        {"gain_1_s": 1.0, "far_m": 0.0},
    ):
        with pytest.raises(ValueError):
            DifferentialTrajectory(**kwargs)


def test_compiled_kernel_equals_python_source():
    traj = smooth_curve(n=600)
    t, pos, vel, acc, jerk, yaw, n = traj.buffers()
    seg, blk = traj.segments(), traj.blocks()
    cases = [
        (np.array([2.0, 1.0, -1.0]), 0.0, False),
        (np.array([2.9, 0.2, -0.5]), 0.6, True),
        (np.array([-3.0, 0.0, -5.0]), 0.1, True),
        (np.array([0.0, 0.0, -20.0]), 7.9, True),
        (np.array([0.0, 0.0, -20.0]), 0.1, False),
    ]  # far from the hint: global fallback
    for x, t_prev, have_prev in cases:
        r1, v1, r2, v2 = np.empty(14), np.empty(3), np.empty(14), np.empty(3)
        for t_hint, have_hint in ((0.0, False), (t_prev + 0.3, True)):
            a = dtmod.difftraj_kernel(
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
                0.5,
                1.0,
                2.0,
                3.0,
                r1,
                v1,
            )
            b = dtmod.difftraj_kernel.py_func(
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
                0.5,
                1.0,
                2.0,
                3.0,
                r2,
                v2,
            )
            assert tuple(a) == tuple(b)
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(v1, v2)
