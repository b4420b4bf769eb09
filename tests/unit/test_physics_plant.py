"""Plant physics: free fall, hover, rigid-body rotation, drag, mass change, ground, motors, ideal wrench.

Every expectation is derived from the equations (closed-form solutions or conservation laws),
not from a recorded run.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from simulator.physics.plant import Plant
from sitl_common.airframe import Airframe
from sitl_common.vehicle_config import MotorConfig, VehicleConfig

G = 9.81
M = 4.0
C_T = 1.3234e-5


def paper_vehicle(**overrides) -> VehicleConfig:
    """The paper's quadrotor (eq. 27 values + the project's chosen motor limits)."""
    motor = MotorConfig(max_speed_rad_s=1750.0, min_speed_rad_s=0.0, time_constant_s=overrides.pop("tau", 0.0))
    v = VehicleConfig(
        name="paper-test",
        mass_kg=M,
        inertia_kg_m2=np.diag([0.082, 0.082, 0.149]),
        gravity_m_s2=G,
        airframe=Airframe(arm_length_m=0.315, thrust_coefficient=C_T, moment_coefficient=1.0697e-7),
        motor=motor,
        drag_mu1=0.172,
        drag_mu2=0.0025,
        tether_length_m=2.0,
    )
    return dataclasses.replace(v, **overrides)


def hover_speed(mass=M) -> float:
    return math.sqrt(mass * G / (4 * C_T))


def rotation(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_about(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


# --- translation --------------------------------------------------------------------------------
def test_free_fall_is_exact():
    plant = Plant(paper_vehicle())
    plant.reset((0.0, 0.0, -100.0), velocity_ned_m_s=(1.0, -2.0, 0.0))
    plant.step(2000)
    s = plant.state
    t = 2.0
    assert s.t_s == pytest.approx(t, abs=1e-12)
    np.testing.assert_allclose(s.position_ned_m, [t, -2 * t, -100.0 + 0.5 * G * t * t], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.velocity_ned_m_s, [1.0, -2.0, G * t], atol=1e-9)
    np.testing.assert_allclose(s.specific_force_frd_m_s2, 0.0, atol=1e-12)  # an IMU in free fall reads 0
    assert s.thrust_n == 0.0


def test_hover_at_hover_speed_stays_put():
    plant = Plant(paper_vehicle())
    w = hover_speed()
    plant.reset((0.0, 0.0, -5.0), motor_speeds_rad_s=[w] * 4)
    plant.command_motors([w] * 4)
    plant.step(10_000)
    s = plant.state
    np.testing.assert_allclose(s.position_ned_m, [0, 0, -5.0], atol=1e-9)
    np.testing.assert_allclose(s.velocity_ned_m_s, 0.0, atol=1e-9)
    np.testing.assert_allclose(s.q_wxyz, [1, 0, 0, 0], atol=1e-12)
    assert s.thrust_n == pytest.approx(M * G, rel=1e-12)
    np.testing.assert_allclose(s.specific_force_frd_m_s2, [0, 0, -G], atol=1e-9)


def test_drag_matches_eq4_and_decelerates_like_the_closed_form():
    mu1, mu2 = 0.172, 0.0025
    plant = Plant(paper_vehicle())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(M * G, (0, 0, 0))  # cancels gravity: only drag acts
    plant.set_drag(mu1, mu2)
    v0 = 10.0
    plant.reset((0, 0, -10), velocity_ned_m_s=(v0, 0, 0))
    a0 = plant.state.acceleration_ned_m_s2
    np.testing.assert_allclose(a0, [-(mu1 * v0 + mu2 * v0**2) / M, 0, 0], rtol=1e-12, atol=1e-12)
    plant.step(3000)
    # m v' = -(mu1 v + mu2 v^2): with u = 1/v, u' = a u + b  (a = mu1/m, b = mu2/m)
    a, b, t = mu1 / M, mu2 / M, 3.0
    v_exact = 1.0 / ((1.0 / v0 + b / a) * math.exp(a * t) - b / a)
    v = plant.state.velocity_ned_m_s
    assert v[0] < v0
    assert v[0] == pytest.approx(v_exact, abs=1e-9)
    np.testing.assert_allclose(v[1:], 0.0, atol=1e-12)


def test_drag_acts_on_airspeed_and_vanishes_with_the_wind():
    mu1, mu2 = 0.172, 0.0025
    plant = Plant(paper_vehicle())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(M * G, (0, 0, 0))
    plant.set_drag(mu1, mu2)
    plant.set_wind((0.0, 5.0, 0.0))
    plant.reset((0, 0, -10))  # at rest in a wind blowing towards +y (east): pushed east
    np.testing.assert_allclose(plant.state.acceleration_ned_m_s2, [0, (mu1 * 5 + mu2 * 25) / M, 0], atol=1e-12)
    plant.reset((0, 0, -10), velocity_ned_m_s=(0.0, 5.0, 0.0))  # moving with the air: no drag
    np.testing.assert_allclose(plant.state.acceleration_ned_m_s2, 0.0, atol=1e-12)


def test_mass_change_scales_acceleration_by_the_mass_ratio():
    f = 60.0
    plant = Plant(paper_vehicle())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(f, (0, 0, 0))
    plant.reset((0, 0, -50))
    sf4 = plant.state.specific_force_frd_m_s2[2]
    plant.step(1000)
    z1, vz1 = plant.state.position_ned_m[2], plant.state.velocity_ned_m_s[2]
    a4 = G - f / 4.0
    assert z1 == pytest.approx(-50 + 0.5 * a4, abs=1e-9)
    plant.set_mass(6.0)
    sf6 = plant.state.specific_force_frd_m_s2[2]
    assert sf6 / sf4 == pytest.approx(4.0 / 6.0, rel=1e-12)
    assert plant.state.mass_kg == 6.0
    plant.step(1000)
    a6 = G - f / 6.0
    assert plant.state.position_ned_m[2] == pytest.approx(z1 + vz1 + 0.5 * a6, abs=1e-9)


def test_inertia_change_scales_angular_acceleration():
    plant = Plant(paper_vehicle())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(0.0, (0.1, 0.0, 0.0))
    plant.step(100)
    wx_before = plant.state.omega_frd_rad_s[0]
    assert wx_before == pytest.approx(0.1 / 0.082 * 0.1, rel=1e-9)
    plant.set_mass(M, np.diag([0.041, 0.082, 0.149]))
    plant.step(100)
    assert plant.state.omega_frd_rad_s[0] - wx_before == pytest.approx(0.1 / 0.041 * 0.1, rel=1e-9)


# --- rotation -----------------------------------------------------------------------------------
def test_constant_yaw_rate_turns_the_nose_east():
    plant = Plant(paper_vehicle())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(0.0, (0, 0, 0))
    plant.set_mass(M, np.diag([0.082, 0.082, 0.149]))
    plant.reset((0, 0, 0), omega_frd_rad_s=(0, 0, 0.5))
    plant.step(2000)  # 1 rad of yaw, positive about FRD z (down): nose from north towards east
    r = rotation(plant.state.q_wxyz)
    np.testing.assert_allclose(r[:, 0], [math.cos(1.0), math.sin(1.0), 0.0], atol=1e-12)


def _tumbling_plant(omega0):
    vehicle = paper_vehicle(inertia_kg_m2=np.diag([0.0820, 0.0845, 0.1377]))  # asymmetric (Lee et al.)
    plant = Plant(vehicle)
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(0.0, (0, 0, 0))
    plant.reset((0, 0, 0), q_wxyz=quat_about((1, 2, 3), 0.7), omega_frd_rad_s=omega0)
    return plant, vehicle.inertia_kg_m2


def test_torque_free_rotation_conserves_energy_and_inertial_angular_momentum():
    omega0 = (0.2, 3.0, 0.3)  # near the intermediate axis: it flips (Dzhanibekov), a hard case
    plant, j = _tumbling_plant(omega0)
    w0 = np.array(omega0)
    energy0 = 0.5 * w0 @ j @ w0
    h0 = rotation(plant.state.q_wxyz) @ j @ w0
    signs = set()
    for _ in range(200):
        plant.step(100)
        s = plant.state
        w = s.omega_frd_rad_s
        signs.add(np.sign(w[1]))
        assert 0.5 * w @ j @ w == pytest.approx(energy0, rel=1e-9)
        np.testing.assert_allclose(rotation(s.q_wxyz) @ j @ w, h0, rtol=0, atol=1e-9 * np.linalg.norm(h0))
    assert signs == {-1.0, 1.0}, "the intermediate-axis spin should have flipped within 20 s"


def test_attitude_stays_orthonormal_over_100s_of_tumbling():
    plant, _ = _tumbling_plant((3.0, 10.0, -2.0))
    plant.step(100_000)
    s = plant.state
    assert s.t_s == pytest.approx(100.0)
    r = rotation(s.q_wxyz)
    assert abs(np.linalg.norm(s.q_wxyz) - 1.0) < 1e-14
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-13)


# --- motors -------------------------------------------------------------------------------------
def test_motor_commands_are_clipped_to_the_speed_limits():
    plant = Plant(paper_vehicle())
    plant.command_motors([2000.0, -10.0, 500.0, 1750.0])
    plant.step(1)
    s = plant.state
    np.testing.assert_allclose(s.motor_speeds_rad_s, [1750.0, 0.0, 500.0, 1750.0])
    assert s.thrust_n == pytest.approx(C_T * (1750.0**2 + 500.0**2 + 1750.0**2), rel=1e-12)


def test_motor_lag_reaches_63_percent_after_one_time_constant():
    tau = 0.05
    plant = Plant(paper_vehicle(tau=tau))
    plant.reset((0, 0, -100))
    plant.command_motors([1000.0] * 4)
    plant.step(50)
    w = plant.state.motor_speeds_rad_s
    np.testing.assert_allclose(w, 1000.0 * (1 - math.exp(-1)), rtol=1e-12)
    assert plant.state.thrust_n == pytest.approx(4 * C_T * w[0] ** 2, rel=1e-12)
    plant.step(450)  # 10 tau
    np.testing.assert_allclose(plant.state.motor_speeds_rad_s, 1000.0 * (1 - math.exp(-10)), rtol=1e-12)


def test_faster_front_rotor_pitches_the_nose_up():
    plant = Plant(paper_vehicle())
    w = hover_speed()
    plant.reset((0, 0, -10), motor_speeds_rad_s=[w] * 4)
    plant.command_motors([w + 20, w, w, w])
    plant.step(200)
    s = plant.state
    assert s.torque_frd_nm[1] > 0 and abs(s.torque_frd_nm[0]) < 1e-12
    assert s.omega_frd_rad_s[1] > 0
    assert rotation(s.q_wxyz)[2, 0] < 0  # body x (the nose) now points up (negative NED z)


# --- ideal wrench -------------------------------------------------------------------------------
def test_ideal_wrench_negative_thrust_pushes_down():
    plant = Plant(paper_vehicle())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(-10.0, (0, 0, 0))
    plant.reset((0, 0, -20))
    plant.step(1000)
    assert plant.state.thrust_n == -10.0
    assert plant.state.position_ned_m[2] == pytest.approx(-20 + 0.5 * (G + 10.0 / M), abs=1e-9)


def test_ideal_wrench_hovers_upside_down_with_negative_thrust():
    plant = Plant(paper_vehicle())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(-M * G, (0, 0, 0))
    plant.reset((0, 0, -20), q_wxyz=quat_about((1, 0, 0), math.pi))
    plant.step(2000)
    np.testing.assert_allclose(plant.state.position_ned_m, [0, 0, -20], atol=1e-9)


# --- ground -------------------------------------------------------------------------------------
def _ground_plant(**kw):
    plant = Plant(paper_vehicle(**kw))
    plant.set_ground(True)
    return plant


def test_ground_landed_start_rests_without_sinking_or_sliding():
    plant = _ground_plant()
    plant.reset((1.0, 2.0, 0.0))
    assert plant.state.on_ground
    plant.step(2000)
    s = plant.state
    np.testing.assert_array_equal(s.position_ned_m, [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(s.velocity_ned_m_s, 0.0)
    assert s.on_ground
    np.testing.assert_allclose(s.specific_force_frd_m_s2, [0, 0, -G], atol=1e-12)  # IMU reads the reaction
    # tilted, unbalanced thrust below weight: still no slide, no spin
    w = hover_speed()
    plant.command_motors([0.9 * w, 0.8 * w, 0.5 * w, 0.6 * w])
    plant.step(1000)
    np.testing.assert_array_equal(plant.state.position_ned_m, [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(plant.state.omega_frd_rad_s, 0.0)


def test_ground_lifts_off_above_hover_thrust_only():
    w = hover_speed()
    plant = _ground_plant()
    plant.reset((0, 0, 0), motor_speeds_rad_s=[0.97 * w] * 4)
    plant.step(1000)
    assert plant.state.on_ground and plant.state.position_ned_m[2] == 0.0
    plant.command_motors([1.05 * w] * 4)
    plant.step(1000)
    s = plant.state
    assert not s.on_ground
    a_up = 4 * C_T * (1.05 * w) ** 2 / M - G
    assert s.position_ned_m[2] == pytest.approx(-0.5 * a_up * 1.0**2, abs=1e-9)


def test_ground_lands_and_stops():
    plant = _ground_plant()
    plant.reset((0, 0, -1.0), velocity_ned_m_s=(3.0, 0, 0))
    assert not plant.state.on_ground
    plant.step(1000)
    s = plant.state
    assert s.on_ground
    assert s.position_ned_m[2] == 0.0
    np.testing.assert_array_equal(s.velocity_ned_m_s, 0.0)
    t_touch = math.sqrt(2 * 1.0 / G)
    assert s.position_ned_m[0] == pytest.approx(3.0 * t_touch, abs=3.0 * 1.5e-3)


def test_ground_plane_at_other_height_and_start_below_rejected():
    plant = Plant(paper_vehicle())
    plant.set_ground(True, z_ned_m=-5.0)
    plant.reset((0, 0, -5.0))
    plant.step(500)
    assert plant.state.position_ned_m[2] == -5.0 and plant.state.on_ground
    with pytest.raises(ValueError, match="below the ground"):
        plant.reset((0, 0, -4.0))
    assert plant.state.position_ned_m[2] == -5.0


# --- API: time and bad input --------------------------------------------------------------------
def test_time_counts_steps_from_the_reset_time():
    plant = Plant(paper_vehicle(), rate_hz=500.0)
    assert plant.dt_s == 0.002
    plant.reset((0, 0, -1), t_s=5.0)
    plant.step(750)
    assert plant.t_s == pytest.approx(6.5, abs=1e-12)
    assert plant.state.t_s == plant.t_s


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda p: p.set_mass(-1.0), "mass_kg"),
        (lambda p: p.set_mass(4.0, np.diag([1.0, -1.0, 1.0])), "positive definite"),
        (lambda p: p.command_motors([1.0, 2.0]), "4 entries"),
        (lambda p: p.command_motors([1.0, math.nan, 0, 0]), "finite"),
        (lambda p: p.command_wrench(math.inf, (0, 0, 0)), "thrust_n"),
        (lambda p: p.set_tether("rope"), "tether model"),
        (lambda p: p.set_tether("constraint", -2.0), "length_m"),
        (lambda p: p.set_actuator("jets"), "actuator"),
        (lambda p: p.set_drag(-0.1, 0.0), "mu1"),
        (lambda p: p.set_wind((1.0, 2.0)), "wind_ned_m_s"),
        (lambda p: p.reset((0, 0, math.nan)), "position_ned_m"),
        (lambda p: p.reset((0, 0, 0), q_wxyz=(2, 0, 0, 0)), "unit quaternion"),
        (lambda p: p.step(-1), "non-negative"),
    ],
)
def test_bad_input_is_rejected_and_changes_nothing(call, match):
    plant = Plant(paper_vehicle())
    plant.reset((0.5, 0, -3), velocity_ned_m_s=(1, 0, 0))
    before = plant.state
    params_before = plant._params.copy()
    with pytest.raises(ValueError, match=match):
        call(plant)
    after = plant.state
    np.testing.assert_array_equal(plant._params, params_before)
    np.testing.assert_array_equal(after.position_ned_m, before.position_ned_m)
    np.testing.assert_array_equal(after.velocity_ned_m_s, before.velocity_ned_m_s)


def test_snapshot_is_frozen_and_read_only():
    plant = Plant(paper_vehicle())
    s = plant.state
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.t_s = 1.0
    with pytest.raises(ValueError):
        s.position_ned_m[0] = 1.0
    plant.step(10)
    assert s.t_s == 0.0 and plant.state.t_s > 0.0


def test_plant_runs_the_configured_vehicle():
    from sitl_common.vehicle_config import load_vehicle

    try:
        vehicle = load_vehicle()
    except NotImplementedError:
        pytest.skip("load_vehicle() not written yet")
    plant = Plant(vehicle)
    w = vehicle.airframe.hover_speed_rad_s(vehicle.mass_kg, vehicle.gravity_m_s2)
    plant.reset((0, 0, -3), motor_speeds_rad_s=[w] * vehicle.airframe.n_motors)
    plant.step(2000)
    assert plant.state.mass_kg == vehicle.mass_kg
    np.testing.assert_allclose(plant.state.position_ned_m, [0, 0, -3], atol=1e-9)
