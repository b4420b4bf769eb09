"""autopilot.laws.allocation: eq. (8) and its saturation policy (roll/pitch > thrust > yaw)."""

import math

import numpy as np
import pytest

from autopilot.laws import allocation as allocmod
from autopilot.laws.allocation import Allocator
from sitl_common.airframe import Airframe

# eq. (27) of the paper
AIRFRAME = Airframe(arm_length_m=0.315, thrust_coefficient=1.3234e-5, moment_coefficient=1.0697e-7)
W_MAX = 1750.0
MASS, G = 4.0, 9.81


def make(min_speed=0.0, airframe=AIRFRAME):
    return Allocator(airframe, max_speed_rad_s=W_MAX, min_speed_rad_s=min_speed)


def limits_ok(alloc, speeds):
    return np.all(speeds >= alloc.min_speed_rad_s - 1e-9) and np.all(speeds <= alloc.max_speed_rad_s + 1e-9)


def max_torques():
    """Largest |tau_x| (= |tau_y|) and |tau_z| the airframe can make at all [N m]."""
    ct, cm, d = AIRFRAME.thrust_coefficient, AIRFRAME.moment_coefficient, AIRFRAME.arm_length_m
    return d * ct * W_MAX**2, 2 * cm * W_MAX**2


@pytest.mark.parametrize("min_speed", [0.0, 200.0])
def test_round_trip_inside_the_envelope(min_speed):
    alloc = make(min_speed)
    rng = np.random.default_rng(0)
    for _ in range(200):
        w = rng.uniform(min_speed + 10.0, W_MAX - 10.0, 4)
        f, tau = alloc.realised_wrench(w)
        speeds = alloc.allocate(f, tau)
        np.testing.assert_allclose(speeds, w, rtol=1e-9)
        f2, tau2 = alloc.realised_wrench(speeds)
        assert f2 == pytest.approx(f, rel=1e-12)
        np.testing.assert_allclose(tau2, tau, rtol=1e-9, atol=1e-12)
        assert alloc.last_yaw_scale == 1.0 and alloc.last_roll_pitch_scale == 1.0 and alloc.last_thrust_n == f


def test_hover_gives_equal_speeds():
    speeds = make().allocate(MASS * G, np.zeros(3))
    np.testing.assert_allclose(speeds, AIRFRAME.hover_speed_rad_s(MASS, G), rtol=1e-12)


def test_huge_yaw_at_hover_keeps_thrust_and_roll_pitch_and_gives_up_yaw():
    alloc = make()
    tau = np.array([0.5, -0.8, 50.0])  # 50 N m yaw: ~150x what the rotors can make
    speeds = alloc.allocate(MASS * G, tau)
    assert limits_ok(alloc, speeds)
    f, tau_out = alloc.realised_wrench(speeds)
    assert f == pytest.approx(MASS * G, rel=1e-12)
    np.testing.assert_allclose(tau_out[:2], tau[:2], rtol=1e-10)
    assert 0.0 < tau_out[2] < tau[2]  # as much yaw as fits, same sign
    assert alloc.last_yaw_scale == pytest.approx(tau_out[2] / tau[2])
    # "as much as fits": some rotor sits on a limit
    assert speeds.min() ** 2 <= 1e-9 * W_MAX**2 or np.isclose(speeds.max(), W_MAX)
    # and the yaw given up is not more than necessary: a bit more yaw breaks a limit
    u = alloc._A @ np.array([MASS * G, tau[0], tau[1], tau_out[2] * 1.001])
    assert u.min() < 0.0 or u.max() > W_MAX**2


def test_thrust_above_the_maximum_keeps_roll_pitch_torque():
    alloc = make()
    f_max = 4 * AIRFRAME.thrust_coefficient * W_MAX**2
    tau = np.array([1.0, 0.4, 0.2])
    speeds = alloc.allocate(2.0 * f_max, tau)
    assert limits_ok(alloc, speeds)
    f, tau_out = alloc.realised_wrench(speeds)
    np.testing.assert_allclose(tau_out[:2], tau[:2], rtol=1e-10)
    assert f < f_max and np.isclose(speeds.max(), W_MAX)  # the most thrust that still makes roll/pitch
    assert f == pytest.approx(alloc.last_thrust_n)


@pytest.mark.parametrize("min_speed", [0.0, 150.0])
def test_negative_thrust_puts_every_rotor_at_its_minimum(min_speed):
    alloc = make(min_speed)
    np.testing.assert_allclose(alloc.allocate(-20.0, np.zeros(3)), min_speed, atol=1e-9)
    # with a roll torque, roll is kept at the least thrust that makes it
    speeds = alloc.allocate(-20.0, np.array([2.0, 0.0, 0.0]))
    f, tau_out = alloc.realised_wrench(speeds)
    assert tau_out[0] == pytest.approx(2.0, rel=1e-10)
    assert speeds.min() == pytest.approx(min_speed, abs=1e-6)
    # roll comes from rotors 2 and 4 (eq. 7): u4 - u2 = tau_x / (d c_T). Rotors 1 and 3 cannot go
    # lower than the mean of 2 and 4 without making yaw torque, which was not asked (yaw is only
    # ever scaled down, never invented): u2 = u_min, u1 = u3 = u_min + tau_x / (2 d c_T).
    ct, d = AIRFRAME.thrust_coefficient, AIRFRAME.arm_length_m
    assert f == pytest.approx(4 * ct * min_speed**2 + 2 * 2.0 / d, rel=1e-9)
    assert tau_out[2] == pytest.approx(0.0, abs=1e-12)


def test_roll_pitch_beyond_reach_are_scaled_together_as_a_last_resort():
    alloc = make()
    tx_max, _ = max_torques()
    tau = np.array([3.0 * tx_max, -1.5 * tx_max, 0.3])
    speeds = alloc.allocate(MASS * G, tau)
    assert limits_ok(alloc, speeds)
    f, tau_out = alloc.realised_wrench(speeds)
    # direction of the roll/pitch demand kept, magnitude as large as the rotors allow
    assert tau_out[0] / tau_out[1] == pytest.approx(tau[0] / tau[1], rel=1e-9)
    assert 0.0 < alloc.last_roll_pitch_scale < 1.0
    assert tau_out[0] == pytest.approx(alloc.last_roll_pitch_scale * tau[0], rel=1e-9)
    assert np.isclose(speeds.max(), W_MAX) and speeds.min() ** 2 <= 1e-9 * W_MAX**2


def test_outputs_always_within_limits():
    rng = np.random.default_rng(1)
    for min_speed in (0.0, 300.0):
        alloc = make(min_speed)
        for _ in range(2000):
            f = rng.uniform(-100.0, 400.0)
            tau = rng.normal(size=3) * rng.choice([0.01, 1.0, 10.0, 1000.0])
            speeds = alloc.allocate(f, tau)
            assert speeds.shape == (4,) and limits_ok(alloc, speeds)
            f_out, tau_out = alloc.realised_wrench(speeds)
            assert f_out == pytest.approx(alloc.last_thrust_n, rel=1e-9, abs=1e-9)
            if alloc.last_roll_pitch_scale == 1.0:  # roll/pitch are never degraded when they fit
                np.testing.assert_allclose(tau_out[:2], tau[:2], rtol=1e-8, atol=1e-9)
            # the yaw torque realised never has the wrong sign or more magnitude than asked
            assert tau_out[2] * np.sign(tau[2]) >= -1e-9 and abs(tau_out[2]) <= abs(tau[2]) * (1 + 1e-9) + 1e-9


def test_hexarotor_round_trip_uses_the_airframe_matrix():
    hexa = Airframe(
        arm_length_m=0.4,
        thrust_coefficient=1e-5,
        moment_coefficient=1e-7,
        motor_azimuth_deg=(0.0, 60.0, 120.0, 180.0, 240.0, 300.0),
        spin=(1, -1, 1, -1, 1, -1),
    )
    alloc = make(airframe=hexa)
    f, tau = 60.0, np.array([0.5, -0.3, 0.05])
    speeds = alloc.allocate(f, tau)
    assert speeds.shape == (6,)
    f2, tau2 = alloc.realised_wrench(speeds)
    assert f2 == pytest.approx(f) and np.allclose(tau2, tau)


def test_bad_construction_and_realised_wrench_input_raise():
    with pytest.raises(ValueError):
        Allocator(AIRFRAME, max_speed_rad_s=100.0, min_speed_rad_s=100.0)
    with pytest.raises(ValueError):
        Allocator(AIRFRAME, max_speed_rad_s=math.nan)
    with pytest.raises(ValueError, match="shape"):
        make().realised_wrench([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="finite"):
        make().realised_wrench([1.0, 2.0, 3.0, math.nan])


def test_compiled_kernel_equals_python_source():
    alloc = make(100.0)
    for wrench in (
        [39.24, 0.1, -0.2, 0.05],
        [39.24, 0.0, 0.0, 50.0],
        [400.0, 1.0, 0.4, 0.2],
        [-5.0, 2.0, 0.0, 0.0],
        [39.24, 100.0, -50.0, 0.3],
    ):
        s1, s2, i1, i2 = np.empty(4), np.empty(4), np.empty(3), np.empty(3)
        allocmod.allocate_kernel(alloc._A, alloc._u_min, alloc._u_max, *wrench, s1, i1)
        allocmod.allocate_kernel.py_func(alloc._A, alloc._u_min, alloc._u_max, *wrench, s2, i2)
        np.testing.assert_array_equal(s1, s2)
        np.testing.assert_array_equal(i1, i2)


def test_weak_motor_compensation_keeps_thrust_and_roll_pitch_and_gives_up_yaw():
    """Motor 1 (front, +x) at 25 % of its thrust, hovering level: the actual rotor thrusts must be
    equal, so the healthy-assuming allocator is asked for the wrench of u_1 = u_hover / 0.25 (near
    its limit) and the others at hover (a pitch torque and the yaw torque the fast rotor 1 makes in
    the model), plus 0.3 N m of yaw the heading loop wants on top. A weak motor must cost heading,
    not the vehicle: thrust and roll/pitch are realised exactly, the yaw is scaled down, same sign,
    and rotor 1 sits at its maximum."""
    alloc = make()
    B = AIRFRAME.effectiveness()
    u_hover = MASS * G / (4 * AIRFRAME.thrust_coefficient)
    u_req = np.array([u_hover / 0.25, u_hover, u_hover, u_hover])
    assert u_req[0] < W_MAX**2  # the compensation alone fits
    wrench = B @ u_req
    tau = wrench[1:] + np.array([0.0, 0.0, 0.3])
    speeds = alloc.allocate(wrench[0], tau)
    assert limits_ok(alloc, speeds)
    f_out, tau_out = alloc.realised_wrench(speeds)
    assert f_out == pytest.approx(wrench[0], rel=1e-10)
    np.testing.assert_allclose(tau_out[:2], tau[:2], rtol=1e-9, atol=1e-9)
    assert 0.0 < tau_out[2] < tau[2] and alloc.last_yaw_scale < 1.0
    assert alloc.last_roll_pitch_scale == 1.0
    assert speeds[0] == pytest.approx(W_MAX, rel=1e-9)
