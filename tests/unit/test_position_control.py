"""Eq. (19)-(20) and the desired attitude eq. (10)-(11): properties, not recorded numbers."""

import math

import numpy as np
import pytest

from autopilot.laws.position_control import (
    desired_attitude,
    position_control,
    projected_thrust,
    thrust_and_axis,
    thrust_vector,
)
from autopilot.laws.so3 import exp_so3

G = 9.81
M = 4.0
E3 = np.array([0.0, 0.0, 1.0])
Z3 = np.zeros(3)


def _is_rotation(R):
    return np.allclose(R.T @ R, np.eye(3), atol=1e-12) and abs(np.linalg.det(R) - 1.0) < 1e-12


def test_hover_gives_weight_and_level_attitude():
    f, R_d, a_d = position_control(Z3, Z3, np.eye(3), 0.0, M, G, 1.5, Z3, False)
    assert f == pytest.approx(M * G, rel=1e-15)
    np.testing.assert_allclose(R_d, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(a_d, 0.0)


@pytest.mark.parametrize("yaw", [0.3, -2.0, math.pi])
def test_hover_with_yaw_is_a_pure_yaw_rotation(yaw):
    _, R_d, _ = position_control(Z3, Z3, np.eye(3), yaw, M, G, 1.5, Z3, False)
    c, s = math.cos(yaw), math.sin(yaw)
    np.testing.assert_allclose(R_d, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-14)


def test_commanded_thrust_realises_the_desired_acceleration():
    """m v' = m g e3 - f R_d e3 must equal m a_d with a_d = k_v (v1 - v) (eq. 19-20, NED)."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        v1, v, bias = rng.normal(0, 4, 3), rng.normal(0, 4, 3), rng.normal(0, 1, 3)
        k_v = rng.uniform(0.1, 5)
        f, R_d, a_d = position_control(v1, v, np.eye(3), rng.uniform(-4, 4), M, G, k_v, bias, False)
        np.testing.assert_allclose(a_d, k_v * (v1 - v) + bias, atol=1e-12)
        accel = G * E3 - f / M * R_d @ E3
        np.testing.assert_allclose(accel, a_d, atol=1e-9)
        assert f >= 0 and _is_rotation(R_d)


def test_desired_attitude_keeps_heading_in_the_b1_b3_plane():
    rng = np.random.default_rng(2)
    for _ in range(200):
        b3 = rng.normal(size=3)
        b3 /= np.linalg.norm(b3)
        yaw = rng.uniform(-math.pi, math.pi)
        b1d = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        R_d = desired_attitude(b3, yaw)
        assert _is_rotation(R_d)
        np.testing.assert_allclose(R_d[:, 2], b3, atol=1e-14)
        # b2d is normal to b1d: the body x axis lies in span(b1d, b3d), pointing along b1d
        assert abs(R_d[:, 1] @ b1d) < 1e-12
        assert R_d[:, 0] @ b1d > 0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_thrust_axis_parallel_to_heading_still_gives_a_rotation(sign):
    yaw = 0.7
    b3 = sign * np.array([math.cos(yaw), math.sin(yaw), 0.0])
    R_d = desired_attitude(b3, yaw)
    assert np.all(np.isfinite(R_d)) and _is_rotation(R_d)
    np.testing.assert_allclose(R_d[:, 2], b3, atol=1e-14)
    # the fallback keeps b2d horizontal, e3 x b1d
    np.testing.assert_allclose(R_d[:, 1], [-math.sin(yaw), math.cos(yaw), 0.0], atol=1e-14)
    # and is the limit of the regular case approached from the upright side (b3d down-ward),
    # i.e. pitching nose up (sign +1) or nose down (sign -1) towards 90 deg
    near = b3 + np.array([0, 0, 1e-4])
    near /= np.linalg.norm(near)
    np.testing.assert_allclose(desired_attitude(near, yaw), R_d, atol=1e-3)


def test_free_fall_demand_gives_zero_thrust_and_keeps_the_current_axis():
    R = exp_so3(np.array([0.4, -0.2, 0.1]))
    # a_d = g e3 exactly: k_v (v1 - v) = g e3
    f, R_d, _ = position_control(np.array([0, 0, G]), Z3, R, 0.0, M, G, 1.0, Z3, False)
    assert f == 0.0
    np.testing.assert_allclose(R_d[:, 2], R[:, 2], atol=1e-14)
    assert _is_rotation(R_d)


def test_projected_thrust_option():
    force = np.array([0.0, 0.0, M * G])
    assert projected_thrust(force, np.eye(3)) == pytest.approx(M * G)
    tilt = exp_so3(np.array([0.5, 0.0, 0.0]))
    assert projected_thrust(force, tilt) == pytest.approx(M * G * math.cos(0.5))
    upside_down = exp_so3(np.array([math.pi, 0.0, 0.0]))
    assert projected_thrust(force, upside_down) == 0.0
    f_proj, _, _ = position_control(Z3, Z3, tilt, 0.0, M, G, 1.5, Z3, True)
    f_paper, _, _ = position_control(Z3, Z3, tilt, 0.0, M, G, 1.5, Z3, False)
    assert f_proj == pytest.approx(math.cos(0.5) * f_paper)
    assert f_proj < f_paper


def test_kernels_match_their_python_source():
    rng = np.random.default_rng(3)
    for _ in range(20):
        v1, v, bias = rng.normal(0, 3, 3), rng.normal(0, 3, 3), rng.normal(0, 1, 3)
        R = exp_so3(rng.normal(0, 1.5, 3))
        yaw = rng.uniform(-3, 3)
        for fn, args in (
            (thrust_vector, (v1, v, M, G, 1.5, bias)),
            (thrust_and_axis, (rng.normal(0, 30, 3), R)),
            (projected_thrust, (rng.normal(0, 30, 3), R)),
            (desired_attitude, (R[:, 2].copy(), yaw)),
            (position_control, (v1, v, R, yaw, M, G, 1.5, bias, True)),
            (position_control, (v1, v, R, yaw, M, G, 1.5, bias, False)),
        ):
            a = fn(*args)
            b = fn.py_func(*args)
            a = a if isinstance(a, tuple) else (a,)
            b = b if isinstance(b, tuple) else (b,)
            for x, y in zip(a, b):
                np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
