"""Rotor-loss physics (issue 20): rotational damping, rotor gyroscopic and reaction torques, the
motor time constant as a SIM_* parameter. Each against its closed form; all off by default."""

import math

import numpy as np
import pytest

from simulator.physics.plant import Plant
from simulator.sim_params import apply_to_plant, initial_values, make_store
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
CT = VEHICLE.airframe.thrust_coefficient
CM = VEHICLE.airframe.moment_coefficient
JX, JZ = float(VEHICLE.inertia_kg_m2[0, 0]), float(VEHICLE.inertia_kg_m2[2, 2])


def _yaw_only_plant() -> tuple[Plant, float]:
    """Rotors 1, 3 (counter-clockwise) faster than 2, 4: a pure yaw torque c_M (2 wa^2 - 2 wb^2)."""
    plant = Plant(VEHICLE, rate_hz=1000.0)
    wa, wb = 1000.0, 700.0
    plant.reset((0.0, 0.0, -100.0), motor_speeds_rad_s=[wa, wb, wa, wb])
    return plant, CM * 2.0 * (wa**2 - wb**2)


def test_rotational_damping_gives_the_steady_yaw_rate():
    """J_z w' = tau - c w: w(t) = tau / c (1 - exp(-c t / J_z)), the steady rate tau / c."""
    plant, tau_z = _yaw_only_plant()
    c_z = 0.01707  # mu1 d^2, the value of docs/rotor-loss.md
    plant.set_rotational_damping([0.0, 0.0, c_z])
    for t_s in (1.0, 5.0, 40.0):
        plant.step(int(round((t_s - plant.t_s) * 1000.0)))
        expected = tau_z / c_z * (1.0 - math.exp(-c_z * t_s / JZ))
        assert plant.state.omega_frd_rad_s[2] == pytest.approx(expected, rel=1e-6)
    assert plant.state.omega_frd_rad_s[2] == pytest.approx(tau_z / c_z, rel=2e-2)  # steady within 2 %


def test_without_damping_the_yaw_rate_grows_without_bound():
    plant, tau_z = _yaw_only_plant()
    plant.step(5000)
    assert plant.state.omega_frd_rad_s[2] == pytest.approx(tau_z / JZ * 5.0, rel=1e-9)


def test_roll_damping_decays_a_roll_rate():
    plant = Plant(VEHICLE)
    plant.reset((0.0, 0.0, -100.0), omega_frd_rad_s=(2.0, 0.0, 0.0))
    plant.set_rotational_damping([0.05, 0.05, 0.0])
    plant.step(1000)
    assert plant.state.omega_frd_rad_s[0] == pytest.approx(2.0 * math.exp(-0.05 / JX), rel=1e-6)


def test_rotor_gyroscopic_torque_precesses_a_roll_rate():
    """Rotors 1 and 3 spinning (2, 4 lost: no inertia): h_z = -I_P (w1 + w3); J_y w_y' = w_x h_z."""
    inertia, w, wx = 8.0e-5, 1200.0, 0.5
    plant = Plant(VEHICLE)
    plant.set_thrust_multipliers([1.0, 0.0, 1.0, 0.0])
    plant.reset((0.0, 0.0, -100.0), omega_frd_rad_s=(wx, 0.0, 0.0), motor_speeds_rad_s=[w, w, w, w])
    plant.set_rotor_inertia(inertia)
    plant.step(1)
    h_z = -inertia * 2.0 * w
    assert plant.state.omega_frd_rad_s[1] == pytest.approx(wx * h_z / JX * 1e-3, rel=1e-3)
    # all four healthy at one speed: the momenta cancel, nothing precesses
    plant.set_thrust_multipliers([1.0, 1.0, 1.0, 1.0])
    plant.reset((0.0, 0.0, -100.0), omega_frd_rad_s=(wx, 0.0, 0.0), motor_speeds_rad_s=[w, w, w, w])
    plant.step(1)
    assert plant.state.omega_frd_rad_s[1] == 0.0


def test_rotor_reaction_torque_of_a_speed_change():
    """Rotor 1 (ccw, s = +1) spun up from w0 to c through the lag: body z torque I_P (c - w) / tau,
    plus its drag torque c_M w^2; the yaw rate after the step is the integral of both."""
    inertia, tau, w0, c = 8.0e-5, 0.03, 600.0, 1200.0
    plant = Plant(VEHICLE)
    plant.set_motor_time_constant(tau)
    plant.set_rotor_inertia(inertia)
    plant.reset((0.0, 0.0, -100.0), motor_speeds_rad_s=[w0, 0.0, 0.0, 0.0])
    plant.command_motors([c, 0.0, 0.0, 0.0])
    plant.step(30)  # one time constant
    t = 0.03
    # integral of I_P w' = I_P (w(t) - w0); integral of c_M w^2 with w = c + (w0 - c) e^(-s/tau)
    a = w0 - c
    w_t = c + a * math.exp(-t / tau)
    drag = CM * (
        c * c * t + 2 * c * a * tau * (1 - math.exp(-t / tau)) + a * a * tau / 2 * (1 - math.exp(-2 * t / tau))
    )
    expected = (inertia * (w_t - w0) + drag) / JZ
    assert plant.state.motor_speeds_rad_s[0] == pytest.approx(w_t, rel=1e-9)
    assert plant.state.omega_frd_rad_s[2] == pytest.approx(expected, rel=1e-5)
    # the reaction part is not small: without it the rate is 20 % lower
    assert inertia * (w_t - w0) / JZ > 0.2 * expected


def test_sim_parameters_reach_the_plant_and_default_off():
    values = initial_values(VEHICLE)
    store = make_store(values)
    plant = Plant(VEHICLE)
    apply_to_plant(plant, store)
    assert plant.rotational_damping_nm_s_per_rad.tolist() == [0.0, 0.0, 0.0]
    assert plant.rotor_inertia_kg_m2 == 0.0
    assert plant.motor_time_constant_s == VEHICLE.motor.time_constant_s
    store.set("SIM_ROT_DAMP_XY", 0.01)
    store.set("SIM_ROT_DAMP_Z", 0.02)
    store.set("SIM_ROTOR_J", 8e-5)
    store.set("SIM_MOTOR_TAU", 0.03)
    apply_to_plant(plant, store, ("SIM_ROT_DAMP_XY", "SIM_ROT_DAMP_Z", "SIM_ROTOR_J", "SIM_MOTOR_TAU"))
    assert plant.rotational_damping_nm_s_per_rad.tolist() == pytest.approx([0.01, 0.01, 0.02])
    assert plant.rotor_inertia_kg_m2 == pytest.approx(8e-5)
    assert plant.motor_time_constant_s == pytest.approx(0.03)


def test_bad_values_are_rejected():
    plant = Plant(VEHICLE)
    with pytest.raises(ValueError):
        plant.set_rotational_damping([0.0, -1.0, 0.0])
    with pytest.raises(ValueError):
        plant.set_rotor_inertia(float("nan"))
    with pytest.raises(ValueError):
        plant.set_motor_time_constant(-0.1)
    assert np.all(plant.rotational_damping_nm_s_per_rad == 0.0)
