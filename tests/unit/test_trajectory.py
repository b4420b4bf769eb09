"""autopilot.laws.trajectory: samples, interpolation, circle/hold generators, streamed append."""

import math

import numpy as np
import pytest

from autopilot.laws import trajectory as trajmod
from autopilot.laws.trajectory import BLOCK_SEGMENTS, Trajectory


def circle_point(t, r, w, c=(0.0, 0.0, 0.0)):
    return np.asarray(c, dtype=float) + r * np.array([math.cos(w * t), math.sin(w * t), 0.0])


def test_circle_samples_and_analytic_derivatives():
    r, w, c = 2.0, 1.5, np.array([1.0, -2.0, -3.0])
    traj = Trajectory.circle(r, w, center_ned_m=c, duration_s=4.0, sample_dt_s=0.01, yaw_rad=0.7)
    assert traj.t_start_s == 0.0 and traj.t_end_s == 4.0
    assert len(traj) == 401 and np.all(np.diff(traj.t_s) <= 0.01 + 1e-15)
    np.testing.assert_allclose(np.linalg.norm(traj.position_ned_m - c, axis=1), r, rtol=1e-14)
    np.testing.assert_allclose(traj.position_ned_m[:, 2], c[2])
    # velocity tangent with speed r w, acceleration centripetal r w^2, jerk = d/dt acceleration
    np.testing.assert_allclose(np.linalg.norm(traj.velocity_ned_m_s, axis=1), r * w, rtol=1e-14)
    np.testing.assert_allclose(traj.acceleration_ned_m_s2, -w * w * (traj.position_ned_m - c), atol=1e-13)
    np.testing.assert_allclose(traj.jerk_ned_m_s3, -w * w * traj.velocity_ned_m_s, atol=1e-13)
    # analytic derivatives are the derivatives of the positions (central differences, O(h^2))
    h = 1e-5
    for t in (0.3, 1.7, 3.2):
        fd = (circle_point(t + h, r, w, c) - circle_point(t - h, r, w, c)) / (2 * h)
        np.testing.assert_allclose(traj.sample(t).velocity_ned_m_s, fd, atol=r * w * (w * 0.01) ** 2)
    s = traj.sample(1.0)
    assert s.yaw_rad == 0.7
    np.testing.assert_allclose(s.b1d_ned, [math.cos(0.7), math.sin(0.7), 0.0])


def test_circle_default_duration_is_one_revolution_and_end_is_exact():
    traj = Trajectory.circle(1.0, -2.0, sample_dt_s=0.003)
    assert traj.t_end_s == pytest.approx(math.pi)
    np.testing.assert_allclose(traj.position_ned_m[-1], traj.position_ned_m[0], atol=1e-12)


def test_hermite_interpolation_is_accurate_between_samples():
    r, w, dt = 2.0, 5.25, 0.01
    traj = Trajectory.circle(r, w, duration_s=2.0, sample_dt_s=dt)
    ts = np.linspace(0.0, 2.0, 777)
    err = max(np.linalg.norm(traj.sample(t).position_ned_m - circle_point(t, r, w)) for t in ts)
    # cubic Hermite error bound: h^4/384 max|x''''| = (w dt)^4 r / 384
    assert err <= r * (w * dt) ** 4 / 384 * 1.01
    # linear interpolation error bound on velocity: h^2/8 max|v''| = (w dt)^2 r w / 8
    verr = max(
        np.linalg.norm(traj.sample(t).velocity_ned_m_s - r * w * np.array([-math.sin(w * t), math.cos(w * t), 0]))
        for t in ts
    )
    assert verr <= r * w * (w * dt) ** 2 / 8 * 1.01


def test_hermite_is_exact_for_cubics_and_linear_parts_are_linear():
    t = np.array([0.0, 0.4, 1.0, 1.1, 2.5])
    coef = np.array([[1.0, -2.0, 0.5], [0.3, 1.0, -1.0], [-0.7, 0.2, 2.0], [0.25, -0.5, 0.1]])  # c0..c3 per axis

    def p(tt):
        return coef[0] + coef[1] * tt + coef[2] * tt**2 + coef[3] * tt**3

    def v(tt):
        return coef[1] + 2 * coef[2] * tt + 3 * coef[3] * tt**2

    acc = np.array([[float(k), 0.0, -float(k)] for k in range(5)])
    traj = Trajectory.from_arrays(t, [p(x) for x in t], [v(x) for x in t], acc, acc * 2, np.linspace(0, 1, 5))
    for tq in (0.1, 0.77, 1.05, 2.0):
        s = traj.sample(tq)
        np.testing.assert_allclose(s.position_ned_m, p(tq), atol=1e-13)
        i = np.searchsorted(t, tq) - 1
        f = (tq - t[i]) / (t[i + 1] - t[i])
        np.testing.assert_allclose(s.acceleration_ned_m_s2, acc[i] + f * (acc[i + 1] - acc[i]), atol=1e-13)
        np.testing.assert_allclose(s.jerk_ned_m_s3, 2 * s.acceleration_ned_m_s2, atol=1e-13)


def test_yaw_interpolates_along_the_shorter_arc():
    traj = Trajectory.from_arrays([0.0, 1.0], [[0, 0, 0], [1, 0, 0]], yaw_rad=[3.0, -3.0])
    mid = traj.sample(0.5).yaw_rad
    assert abs(abs(mid) - math.pi) < 1e-12  # through pi, not through 0
    assert traj.sample(0.25).yaw_rad == pytest.approx(3.0 + (2 * math.pi - 6.0) / 4)


def test_outside_the_time_range_the_reference_is_at_rest_at_the_nearest_end():
    traj = Trajectory.circle(2.0, 1.0, duration_s=3.0, sample_dt_s=0.01, yaw_rad=0.2)
    for tq, k in ((-1.0, 0), (3.5, -1), (1e9, -1)):
        s = traj.sample(tq)
        np.testing.assert_array_equal(s.position_ned_m, traj.position_ned_m[k])
        for arr in (s.velocity_ned_m_s, s.acceleration_ned_m_s2, s.jerk_ned_m_s3):
            np.testing.assert_array_equal(arr, np.zeros(3))
        assert s.yaw_rad == 0.2 and s.t_s == traj.t_s[k]
    at_end = traj.sample(3.0)  # the end itself is a sample like any other
    np.testing.assert_array_equal(at_end.velocity_ned_m_s, traj.velocity_ned_m_s[-1])
    with pytest.raises(ValueError, match="t_s"):
        traj.sample(float("nan"))


def test_hold_is_one_sample_at_rest():
    traj = Trajectory.hold([1.0, 2.0, -3.0], yaw_rad=1.0, t_s=5.0)
    assert len(traj) == 1 and traj.t_start_s == traj.t_end_s == 5.0
    for tq in (0.0, 5.0, 100.0):
        s = traj.sample(tq)
        np.testing.assert_array_equal(s.position_ned_m, [1.0, 2.0, -3.0])
        np.testing.assert_array_equal(s.velocity_ned_m_s, np.zeros(3))
        assert s.yaw_rad == 1.0


def test_append_estimates_derivatives_and_matches_from_arrays():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.01, 0.05, 40))
    a, b, c = np.array([0.5, -1.0, 2.0]), np.array([1.0, 0.0, -0.3]), np.array([0.0, 3.0, 1.0])
    pos = c + np.outer(t, b) + np.outer(t * t, a)  # quadratic: three-point differences are exact inside
    streamed = Trajectory()
    for k in range(len(t)):
        streamed.append(t[k], pos[k])
        assert streamed.version == k + 1 and len(streamed) == k + 1
    np.testing.assert_allclose(streamed.velocity_ned_m_s[1:-1], b + 2 * np.outer(t[1:-1], a), atol=1e-10)
    np.testing.assert_allclose(streamed.acceleration_ned_m_s2, np.tile(2 * a, (len(t), 1)), atol=1e-8)
    batch = Trajectory.from_arrays(t, pos)
    for name in ("t_s", "position_ned_m", "velocity_ned_m_s", "acceleration_ned_m_s2", "jerk_ned_m_s3", "yaw_rad"):
        np.testing.assert_allclose(getattr(streamed, name), getattr(batch, name), rtol=1e-12, atol=1e-12)


def test_append_keeps_given_values_and_grows_past_the_initial_capacity():
    traj = Trajectory()
    n = 1000  # > 64, forces several reallocations
    for k in range(n):
        tk = 0.01 * k
        traj.append(
            tk,
            circle_point(tk, 1.0, 1.0),
            velocity_ned_m_s=[k, 0, 0],
            acceleration_ned_m_s2=[0, k, 0],
            yaw_rad=0.1 if k == 0 else None,
        )
    assert len(traj) == n and traj.version == n
    np.testing.assert_array_equal(traj.velocity_ned_m_s[:, 0], np.arange(n))
    np.testing.assert_array_equal(traj.acceleration_ned_m_s2[:, 1], np.arange(n))
    np.testing.assert_array_equal(traj.yaw_rad, np.full(n, 0.1))  # missing yaw repeats the last
    np.testing.assert_array_equal(traj.jerk_ned_m_s3, np.zeros((n, 3)))
    np.testing.assert_allclose(traj.position_ned_m, [circle_point(0.01 * k, 1.0, 1.0) for k in range(n)], atol=1e-15)
    np.testing.assert_array_equal(traj.sample(5.0).position_ned_m, traj.position_ned_m[500])


@pytest.mark.parametrize(
    "args, match",
    [
        ((0.5, [0, 0, 0]), "not after"),
        ((1.0, [0, 0, 0]), "not after"),
        ((float("nan"), [0, 0, 0]), "t_s"),
        ((2.0, [0, np.nan, 0]), "position"),
        ((2.0, [0, 0]), "shape"),
        ((2.0, [0, 0, 0], [np.inf, 0, 0]), "velocity"),
        ((2.0, [0, 0, 0], None, [0, 0, np.nan]), "acceleration"),
        ((2.0, [0, 0, 0], None, None, float("nan")), "yaw"),
    ],
)
def test_bad_append_raises_and_changes_nothing(args, match):
    traj = Trajectory.from_arrays([0.0, 1.0], [[0, 0, 0], [1, 0, 0]])
    before = {
        k: getattr(traj, k).copy() for k in ("t_s", "position_ned_m", "velocity_ned_m_s", "acceleration_ned_m_s2")
    }
    with pytest.raises(ValueError, match=match):
        traj.append(*args)
    assert len(traj) == 2 and traj.version == 0
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(traj, k), v)


def test_constructor_validation():
    with pytest.raises(ValueError, match="strictly increasing"):
        Trajectory.from_arrays([0.0, 0.0], [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="shape"):
        Trajectory.from_arrays([0.0, 1.0], [[0, 0, 0]])
    with pytest.raises(ValueError, match="not finite"):
        Trajectory.from_arrays([0.0, 1.0], [[0, 0, 0], [np.nan, 0, 0]])
    with pytest.raises(ValueError, match="radius"):
        Trajectory.circle(0.0, 1.0)
    with pytest.raises(ValueError, match="omega"):
        Trajectory.circle(1.0, 0.0)
    with pytest.raises(ValueError, match="duration"):
        Trajectory.circle(1.0, 1.0, duration_s=-1.0)
    with pytest.raises(ValueError, match="position"):
        Trajectory.hold([0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="no samples"):
        Trajectory().sample(0.0)


def test_public_arrays_are_read_only_views():
    traj = Trajectory.circle(1.0, 1.0, duration_s=1.0, sample_dt_s=0.1)
    with pytest.raises(ValueError):
        traj.position_ned_m[0, 0] = 5.0


def test_segment_blocks_bound_their_segments_after_appends():
    rng = np.random.default_rng(5)
    traj = Trajectory()
    for k in range(3 * BLOCK_SEGMENTS + 7):
        traj.append(0.1 * k, rng.normal(size=3) * 3)
        pos, n, blk = traj.position_ned_m, len(traj), traj.blocks()
        for b in range((n - 2) // BLOCK_SEGMENTS + 1 if n > 1 else 0):
            verts = pos[b * BLOCK_SEGMENTS : min(b * BLOCK_SEGMENTS + BLOCK_SEGMENTS, n - 1) + 1]
            assert np.all(np.linalg.norm(verts - blk[b, :3], axis=1) <= blk[b, 3])
    seg = traj.segments()
    np.testing.assert_allclose(seg[: len(traj) - 1, :3], np.diff(traj.position_ned_m, axis=0))
    np.testing.assert_allclose(seg[: len(traj) - 1, 3], 1.0 / np.sum(seg[: len(traj) - 1, :3] ** 2, axis=1))


def test_compiled_kernels_equal_python_source():
    traj = Trajectory.circle(2.0, 3.0, duration_s=2.0, sample_dt_s=0.05, yaw_rad=3.1)
    t, pos, vel, acc, jerk, yaw, n = traj.buffers()
    for tq in (-1.0, 0.0, 0.333, 1.999, 2.0, 7.0):
        o1, o2 = np.empty(14), np.empty(14)
        r1 = trajmod.interpolate_into(t, pos, vel, acc, jerk, yaw, n, tq, o1)
        r2 = trajmod.interpolate_into.py_func(t, pos, vel, acc, jerk, yaw, n, tq, o2)
        assert r1 == r2
        np.testing.assert_array_equal(o1, o2)
        assert trajmod.find_segment(t, n, tq) == trajmod.find_segment.py_func(t, n, tq)
    for a in (-10.0, -math.pi, 0.0, math.pi, 4.0, 100.0):
        assert trajmod.wrap_angle(a) == trajmod.wrap_angle.py_func(a)
        assert -math.pi < trajmod.wrap_angle(a) <= math.pi
    b1, b2 = np.zeros((10, 4)), np.zeros((10, 4))
    assert trajmod.update_blocks(pos, n, b1, 0) == trajmod.update_blocks.py_func(pos, n, b2, 0)
    np.testing.assert_array_equal(b1, b2)
