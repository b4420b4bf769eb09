"""Eq. (12)-(17) of the paper: the law against an independent formulation, and closed loop."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autopilot.laws.attitude_control import attitude_control
from autopilot.laws.so3 import exp_so3

J = np.diag([0.0820, 0.0820, 0.1490])  # eq. (27)
K_R, K_W = 11.0, 4.8  # eq. (28)


def _reference_torque(R, w, R_d):
    """Eq. (17) written with scipy's rotation vector (an independent log map)."""
    e_R = Rotation.from_matrix(R.T @ R_d).as_rotvec()
    return J @ (K_W * (K_R * e_R - w)) + np.cross(w, J @ w), e_R


def test_no_error_no_rate_no_torque():
    R = exp_so3(np.array([0.3, -1.0, 2.0]))
    tau, e_R, angle = attitude_control(R, np.zeros(3), R.copy(), J, K_R, K_W)
    np.testing.assert_allclose(tau, 0.0, atol=1e-12)
    assert angle < 1e-12


def test_matches_independent_formulation():
    rng = np.random.default_rng(4)
    for _ in range(200):
        R = exp_so3(rng.normal(0, 2, 3))
        R_d = exp_so3(rng.normal(0, 2, 3))
        w = rng.normal(0, 3, 3)
        tau, e_R, angle = attitude_control(R, w, R_d, J, K_R, K_W)
        tau_ref, e_ref = _reference_torque(R, w, R_d)
        if np.linalg.norm(e_ref) < math.pi - 1e-6:  # at pi the axis sign is a free choice
            np.testing.assert_allclose(e_R, e_ref, atol=1e-9)
            np.testing.assert_allclose(tau, tau_ref, atol=1e-8)
        assert angle == pytest.approx(np.linalg.norm(e_ref), abs=1e-9)


def test_torque_turns_towards_the_desired_attitude():
    # desired: 0.2 rad roll right (about +x body); at rest, the torque is +x only
    R_d = exp_so3(np.array([0.2, 0.0, 0.0]))
    tau, e_R, _ = attitude_control(np.eye(3), np.zeros(3), R_d, J, K_R, K_W)
    assert tau[0] == pytest.approx(J[0, 0] * K_W * K_R * 0.2)
    assert abs(tau[1]) < 1e-12 and abs(tau[2]) < 1e-12
    # a rate already at w_d = k_R e_R asks for no acceleration: only the gyroscopic term
    w = K_R * e_R
    tau, _, _ = attitude_control(np.eye(3), w, R_d, J, K_R, K_W)
    np.testing.assert_allclose(tau, np.cross(w, J @ w), atol=1e-12)


def _simulate(R0, R_d, t_end_s, dt_s=0.002, substeps=4):
    """Rigid-body rotation J w' = tau - w x J w, R' = R hat(w), control held over dt_s."""
    R, w = R0.copy(), np.zeros(3)
    h = dt_s / substeps
    Jinv = np.linalg.inv(J)
    angles = []
    for _ in range(int(round(t_end_s / dt_s))):
        tau, _, angle = attitude_control(R, w, R_d, J, K_R, K_W)
        angles.append(angle)
        for _ in range(substeps):

            def wdot(w_, tau=tau):
                return Jinv @ (tau - np.cross(w_, J @ w_))

            k1 = wdot(w)
            k2 = wdot(w + 0.5 * h * k1)
            k3 = wdot(w + 0.5 * h * k2)
            k4 = wdot(w + h * k3)
            w_new = w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            R = R @ exp_so3(0.5 * h * (w + w_new))
            w = w_new
    return np.array(angles)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [1, 1, 0.3]])
def test_converges_from_178_degrees(axis):
    """The paper's flip case: 178 deg away; eq. (17) brings the error below 0.05 rad.

    Linear analysis per axis: e'' + k_w e' + k_w k_R e = 0 (w_n = 7.3 rad/s, zeta = 0.33), so
    the error is down to 0.05 rad well within 2 s; 3 s allows for the nonlinear start.
    """
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    R0 = exp_so3(math.radians(178.0) * axis)
    angles = _simulate(R0, np.eye(3), 3.0)
    assert angles[0] == pytest.approx(math.radians(178.0), abs=1e-9)
    assert np.all(angles[-100:] < 0.05)
    assert np.all(np.diff(angles[:50]) < 0)  # it starts turning the right way, not wandering


def test_kernel_matches_python_source():
    rng = np.random.default_rng(5)
    for _ in range(20):
        args = (exp_so3(rng.normal(0, 2, 3)), rng.normal(0, 2, 3), exp_so3(rng.normal(0, 2, 3)), J, K_R, K_W)
        for a, b in zip(attitude_control(*args), attitude_control.py_func(*args)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
