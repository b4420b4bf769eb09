"""SIM_COM_OFS_X/Y/Z: the centre of mass off the rotors' geometric centre (body FRD). The torque the
plant applies against the hand formula, the parameter and scenario paths into the plant, and what
it does to the paper's law (a constant torque) and to paper-adaptive (rejected)."""

import numpy as np
import pytest
from helpers import vehicle_state

from autopilot.laws.flight_stack import build_flight_stack
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import OutputKind
from simulator.physics.plant import Plant
from simulator.scenario import load_scenario
from simulator.sim_params import apply_to_plant, initial_values, make_store
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
CT = VEHICLE.airframe.thrust_coefficient
D = VEHICLE.airframe.arm_length_m
J = np.array(VEHICLE.inertia_kg_m2, dtype=float)
G = VEHICLE.gravity_m_s2


def test_torque_matches_the_hand_formula():
    """Rotor i at p_i (arm d on azimuth 0, 90, 180, 270 deg) pushes -T_i e3; about the centre of
    mass r_c the roll/pitch torque is sum (p_i - r_c) x (-T_i e3), computed here by hand from the
    geometry, rotor by rotor (not through eq. (7)'s matrix)."""
    plant = Plant(VEHICLE, 1000.0)
    r_c = np.array([0.03, -0.02, 0.05])
    plant.set_com_offset(r_c)
    speeds = np.array([900.0, 850.0, 800.0, 870.0])
    plant.reset((0.0, 0.0, 0.0), motor_speeds_rad_s=speeds)
    tau = plant.state.torque_frd_nm
    hand = np.zeros(2)
    for i, az in enumerate(np.radians(VEHICLE.airframe.motor_azimuth_deg)):
        p = np.array([D * np.cos(az), D * np.sin(az), 0.0])
        F = np.array([0.0, 0.0, -CT * speeds[i] ** 2])
        hand += np.cross(p - r_c, F)[:2]
    np.testing.assert_allclose(tau[:2], hand, rtol=1e-12, atol=1e-12)
    f = CT * np.sum(speeds**2)
    plant.set_com_offset([0.0, 0.0, 0.0])
    tau0 = plant.state.torque_frd_nm
    np.testing.assert_allclose(tau - tau0, [f * r_c[1], -f * r_c[0], 0.0], rtol=1e-12, atol=1e-15)


def test_parameters_and_scenario_key_reach_the_plant():
    plant = Plant(VEHICLE, 1000.0)
    store = make_store({**initial_values(VEHICLE), "SIM_COM_OFS_X": 0.04, "SIM_COM_OFS_Z": -0.01})
    apply_to_plant(plant, store)
    np.testing.assert_array_equal(plant.com_offset_frd_m, [0.04, 0.0, -0.01])
    sc = load_scenario("hover-com-offset")
    v = initial_values(VEHICLE, sc)
    assert (v["SIM_COM_OFS_X"], v["SIM_COM_OFS_Y"], v["SIM_COM_OFS_Z"]) == (0.03, 0.0, 0.0)
    assert initial_values(VEHICLE)["SIM_COM_OFS_X"] == 0.0


def hover(name, params, r_c, duration_s=10.0):
    plant = Plant(VEHICLE, 1000.0)
    plant.set_com_offset(r_c)
    plant.reset((0.0, 0.0, 0.0), motor_speeds_rad_s=[VEHICLE.airframe.hover_speed_rad_s(4.0, G)] * 4)
    stack = build_flight_stack(VEHICLE, params, name, OutputKind.MOTORS, 0.004)
    hold = Trajectory.hold((0.0, 0.0, 0.0))
    for _ in range(int(round(duration_s / 0.004))):
        cmd = stack.update(vehicle_state(plant.state), hold)
        plant.command_motors(cmd.motor_speeds_rad_s)
        plant.step(4)
    return cmd.control.att_err_rad, plant.state.position_ned_m.copy()


def test_forward_com_is_a_nose_down_torque_the_paper_law_stands_against():
    """3 cm forward at hover: f r_x = 39.24 N x 0.03 m = 1.18 N m nose down. The paper's eq. (17)
    stands at |e_R| = f r_x / (J_yy k_R k_w) = 0.272 rad and drifts forward (it flies where the
    nose points until eq. (9)'s correction balances it); paper-adaptive rejects it."""
    e_pred = 4.0 * G * 0.03 / (J[1, 1] * 11.0 * 4.8)
    att, x = hover("paper", {}, [0.03, 0.0, 0.0], duration_s=15.0)
    assert att == pytest.approx(e_pred, rel=0.05)
    assert x[0] > 0.5
    att, x = hover("paper-adaptive", {}, [0.03, 0.0, 0.0])
    assert att < 1e-3 and np.linalg.norm(x) < 0.01
