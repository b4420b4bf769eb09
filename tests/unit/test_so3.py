"""autopilot.laws.so3: hat/vee (eq. 2 corrected), exp/log (eq. 13-14), quaternions (and
sitl_common.rotation's quaternion -> matrix kernels), against scipy."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autopilot.laws import so3
from sitl_common import rotation
from sitl_common.rotation import quat_to_rotation as plain_quat_to_rotation

RNG = np.random.default_rng(20240611)


def random_rotations(n):
    return Rotation.random(n, random_state=12345).as_matrix()


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def rodrigues(axis, angle):
    """Eq. (13) written out directly, independent of so3.exp_so3."""
    a = unit(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_hat_is_the_cross_product_matrix_with_w3_in_entry_2_1():
    w = np.array([1.0, 2.0, 3.0])
    W = so3.hat(w)
    assert W[1, 0] == 3.0  # erratum 2: the paper prints w1 here
    np.testing.assert_array_equal(W, -W.T)
    for _ in range(20):
        a, b = RNG.normal(size=3), RNG.normal(size=3)
        np.testing.assert_allclose(so3.hat(a) @ b, np.cross(a, b), atol=1e-14)
        np.testing.assert_array_equal(so3.vee(so3.hat(a)), a)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 2e-4, 0.3, 1.0, 2.0, 3.0, math.pi - 1e-6, math.pi])
def test_exp_matches_scipy_and_is_a_rotation(angle):
    for _ in range(5):
        phi = unit(RNG.normal(size=3)) * angle
        R = so3.exp_so3(phi)
        np.testing.assert_allclose(R, Rotation.from_rotvec(phi).as_matrix(), atol=1e-14)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


def test_log_matches_scipy_on_random_rotations_and_inverts_exp():
    for R in random_rotations(200):
        phi = so3.log_so3(R)
        assert np.linalg.norm(phi) <= math.pi + 1e-15
        np.testing.assert_allclose(phi, Rotation.from_matrix(R).as_rotvec(), atol=1e-12)
        np.testing.assert_allclose(so3.exp_so3(phi), R, atol=1e-14)
        assert so3.rotation_angle(R) == pytest.approx(np.linalg.norm(phi), abs=1e-14)


@pytest.mark.parametrize("angle", [1e-9, 1e-4, 0.5, 2.0, 2.1, math.pi - 1e-3, math.pi - 1e-6, math.pi - 1e-9])
def test_log_recovers_axis_and_angle_near_zero_and_near_pi(angle):
    axes = (
        [np.eye(3)[i] for i in range(3)]
        + [-np.eye(3)[i] for i in range(3)]
        + [unit(RNG.normal(size=3)) for _ in range(10)]
    )
    for axis in axes:
        R = rodrigues(axis, angle)
        phi = so3.log_so3(R)
        # relative accuracy, including the sign of the axis right next to pi
        np.testing.assert_allclose(phi, axis * angle, atol=1e-15 + 1e-9 * angle)
        assert so3.rotation_angle(R) == pytest.approx(angle, rel=1e-9, abs=1e-15)
        np.testing.assert_allclose(so3.exp_so3(phi), R, atol=1e-14)


def test_log_at_exactly_pi_gives_a_valid_axis():
    for axis in [np.eye(3)[i] for i in range(3)] + [unit(RNG.normal(size=3)) for _ in range(20)]:
        R = 2.0 * np.outer(axis, axis) - np.eye(3)  # exactly a half turn, no antisymmetric part
        phi = so3.log_so3(R)
        assert np.linalg.norm(phi) == pytest.approx(math.pi, abs=1e-14)
        # +axis and -axis are the same rotation at pi
        assert abs(abs(unit(phi) @ axis) - 1.0) < 1e-14
        np.testing.assert_allclose(so3.exp_so3(phi), R, atol=1e-14)
        assert so3.rotation_angle(R) == pytest.approx(math.pi, abs=1e-15)


def test_log_of_identity_and_tiny_rotations_is_exactly_small():
    np.testing.assert_array_equal(so3.log_so3(np.eye(3)), np.zeros(3))
    phi = np.array([3e-10, -1e-10, 2e-10])
    np.testing.assert_allclose(so3.log_so3(so3.exp_so3(phi)), phi, rtol=1e-6, atol=1e-22)


def test_rotation_angle_clips_out_of_range_cosines():
    assert so3.rotation_angle(np.eye(3) * (1.0 + 1e-12)) == 0.0  # trace > 3 by rounding
    R = np.diag([1.0, -1.0, -1.0]) * (1.0 + 1e-12)  # trace < -1 by rounding
    assert so3.rotation_angle(R) == pytest.approx(math.pi)
    assert np.all(np.isfinite(so3.log_so3(R)))


def test_quaternions_scalar_first_against_scipy_and_round_trip():
    rots = Rotation.random(100, random_state=7)
    for rot in rots:
        x, y, z, w = rot.as_quat()  # scipy is scalar last
        q = np.array([w, x, y, z])
        np.testing.assert_allclose(rotation.rotation_of_quat(q), rot.as_matrix(), atol=1e-14)
        np.testing.assert_allclose(rotation.rotation_of_quat(3.0 * q), plain_quat_to_rotation(q), atol=1e-14)
        q2 = so3.rotation_to_quat(rot.as_matrix())
        assert q2[0] >= 0.0
        np.testing.assert_allclose(q2, q * np.sign(q[0]), atol=1e-14)
    # half turns: w = 0, Shepperd's branch for each axis
    for i in range(3):
        R = 2.0 * np.outer(np.eye(3)[i], np.eye(3)[i]) - np.eye(3)
        np.testing.assert_allclose(rotation.rotation_of_quat(so3.rotation_to_quat(R)), R, atol=1e-15)


@pytest.mark.parametrize("q", [np.zeros(4), np.array([np.nan, 0.0, 0.0, 1.0]), np.array([np.inf, 0, 0, 0])])
def test_quat_to_rotation_rejects_degenerate_quaternions(q):
    with pytest.raises(ValueError):
        rotation.rotation_of_quat(q)


def test_compiled_kernels_equal_python_source():
    R = random_rotations(1)[0]
    R_pi = rodrigues([0.0, 0.6, 0.8], math.pi - 1e-7)
    phi = np.array([0.3, -1.2, 0.4])
    q = np.array([0.5, 0.5, -0.5, 0.5])
    for fn, arg in [
        (so3.hat, phi),
        (so3.vee, so3.hat(phi)),
        (so3.exp_so3, phi),
        (so3.exp_so3, phi * 1e-6),
        (so3.log_so3, R),
        (so3.log_so3, R_pi),
        (so3.log_so3, np.eye(3)),
        (so3.rotation_angle, R),
        (rotation.rotation_of_quat, q),
        (rotation.unit_quat_rotation, q),
        (so3.rotation_to_quat, R),
    ]:
        np.testing.assert_array_equal(np.asarray(fn(arg)), np.asarray(fn.py_func(arg)))
