"""The rotor-loss law (issue 20): the relaxed-hover equilibrium against the hand calculation, the
LQR of the reduced attitude, and hover at 5 m with each motor off, flown on the simulator's plant
with the rotor-loss physics on (no sockets)."""

import math

import numpy as np
import pytest
from helpers import vehicle_state

from autopilot.laws.flight_stack import build_flight_stack
from autopilot.laws.model import VehicleModel
from autopilot.laws.rotor_loss import (
    RotorLossLaw,
    flying_pair,
    lqr_gain,
    pair_geometry,
    reduced_attitude_model,
    relaxed_hover,
)
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import OutputKind
from simulator.physics.plant import Plant
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
MODEL = VehicleModel.from_config(VEHICLE)
C_Z = 0.01707  # mu1 d^2 = 0.172 x 0.315^2 (docs/rotor-loss.md)


def test_relaxed_hover_matches_the_hand_calculation():
    """m g = 39.24 N on two rotors: 19.62 N each, w = sqrt(19.62 / 1.3234e-5) = 1217.6 rad/s;
    kappa = c_M / c_T = 1.0697e-7 / 1.3234e-5 = 8.083e-3 m; r = kappa m g / c_z = 0.31718 / 0.01707
    = 18.58 rad/s, clockwise seen from above (+z FRD) for the counter-clockwise pair 1, 3."""
    eq = relaxed_hover(MODEL, 2, C_Z)
    assert eq.off_motor == 4
    np.testing.assert_allclose(eq.thrusts_n, [19.62, 0.0, 19.62, 0.0], rtol=1e-12)
    assert eq.speeds_rad_s[0] == pytest.approx(1217.6, abs=0.05)
    assert eq.spin_rate_rad_s == pytest.approx(18.58, abs=0.01)
    assert eq.speed_margin == pytest.approx(1750.0 / 1217.6, rel=1e-4)
    eq1 = relaxed_hover(MODEL, 1, C_Z)  # on 2 and 4, clockwise: the body spins the other way
    assert eq1.spin_rate_rad_s == pytest.approx(-18.58, abs=0.01)
    np.testing.assert_allclose(eq1.thrusts_n, [0.0, 19.62, 0.0, 19.62], rtol=1e-12)
    assert [flying_pair(k) for k in (1, 2, 3, 4)] == [(2, 4), (3, 1), (4, 2), (1, 3)]


def test_the_equilibrium_is_one_of_the_plant():
    """Placed at the equilibrium (pair at speed, the others lost, spinning at r) with the
    physics on, the plant keeps omega and hovers: the equilibrium is the plant's, not the law's."""
    eq = relaxed_hover(MODEL, 2, C_Z)
    plant = Plant(VEHICLE)
    plant.set_rotational_damping([0.0, 0.0, C_Z])
    plant.set_rotor_inertia(8e-5)
    plant.set_thrust_multipliers([1.0, 0.0, 1.0, 0.0])
    plant.reset((0.0, 0.0, -5.0), omega_frd_rad_s=eq.omega_frd_rad_s, motor_speeds_rad_s=eq.speeds_rad_s)
    plant.step(2000)
    np.testing.assert_allclose(plant.state.omega_frd_rad_s, eq.omega_frd_rad_s, atol=1e-9)
    np.testing.assert_allclose(plant.state.velocity_ned_m_s, 0.0, atol=1e-9)


def test_lqr_stabilises_the_reduced_attitude_model():
    geo = pair_geometry(MODEL, 2)
    A, B = reduced_attitude_model(MODEL, geo, 18.58, -8e-5 * 2 * 1217.6)
    Q, R = np.diag([1.0, 1.0, 200.0, 200.0]), np.array([[0.02]])
    K = lqr_gain(A, B, Q, R)
    assert np.all(np.linalg.eigvals(A - B @ K).real < -0.1)
    # with one torque axis and no spin the axis cannot be held: uncontrollable at r = 0, h_z = 0
    A0, B0 = reduced_attitude_model(MODEL, geo, 0.0, 0.0)
    ctrb = np.hstack([np.linalg.matrix_power(A0, i) @ B0 for i in range(4)])
    assert np.linalg.matrix_rank(ctrb) < 4


def hover_with_motor_off(motor: int, duration_s: float = 14.0, t_fail_s: float = 1.0):
    """Hover at 5 m on the paper law, motor off at t_fail_s (announced: the rotor-loss law at once)."""
    plant = Plant(VEHICLE)
    plant.set_rotational_damping([0.0, 0.0, C_Z])
    plant.set_rotor_inertia(8e-5)
    plant.set_motor_time_constant(0.03)
    hover = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2)
    plant.reset((0.0, 0.0, -5.0), motor_speeds_rad_s=[hover] * 4)
    stack = build_flight_stack(VEHICLE, {}, "paper", OutputKind.MOTORS, 0.004)
    law = RotorLossLaw(MODEL, motor, {}, 0.004)
    hold = Trajectory.hold((0.0, 0.0, -5.0))
    z, horizontal = [], []
    for i in range(int(round(duration_s / 0.004))):
        state = vehicle_state(plant.state)
        if i * 0.004 >= t_fail_s:
            multipliers = [1.0] * 4
            multipliers[motor - 1] = 0.0
            plant.set_thrust_multipliers(multipliers)
            speeds = law.update(state, (0.0, 0.0, -5.0), np.zeros(3), np.zeros(3))
        else:
            speeds = stack.update(state, hold).motor_speeds_rad_s
        plant.command_motors(speeds)
        plant.step(4)
        z.append(plant.state.position_ned_m[2])
        horizontal.append(math.hypot(*plant.state.position_ned_m[:2]))
    settled = int(round((t_fail_s + 6.0) / 0.004))
    return max(z) + 5.0, max(horizontal), max(horizontal[settled:]), plant.state


@pytest.mark.parametrize("motor", [1, 2, 3, 4])
def test_hover_at_5_m_with_a_motor_off(motor):
    """The issue's targets: altitude loss < 2 m, then within 1.0 m horizontally of the point."""
    altitude_loss, horizontal_max, horizontal_settled, final = hover_with_motor_off(motor)
    assert altitude_loss < 2.0
    assert horizontal_settled < 1.0
    assert horizontal_max < 2.0
    # flying on the pair, spinning towards the relaxed-hover rate (time constant J_z / c_z = 8.7 s)
    spin = relaxed_hover(MODEL, motor, C_Z).spin_rate_rad_s
    assert 0.5 * abs(spin) < final.omega_frd_rad_s[2] * math.copysign(1.0, spin) < abs(spin)


def _worst_closed_loop(law: RotorLossLaw, h_z: float) -> float:
    """Largest real part [1/s] of the reduced-attitude closed loop over the gain table's spin
    rates, the law's gain on the model with rotor momentum ``h_z``."""
    from autopilot.laws.rotor_loss import _SPIN_TABLE_RAD_S

    worst = -math.inf
    for r in _SPIN_TABLE_RAD_S:
        A, B = reduced_attitude_model(MODEL, law.geo, float(r), h_z)
        worst = max(worst, float(np.linalg.eigvals(A - B @ law.gain(float(r))[None, :]).real.max()))
    return worst


@pytest.mark.parametrize("motor", [1, 2])
def test_the_gain_holds_a_plant_with_and_without_rotor_inertia(motor):
    """The autopilot cannot know the plant's rotor inertia (sitl-sim has none by default, the
    scenarios 8e-5). The gain designed for 8e-5 alone puts the plant without any at +7 /s (spin
    rate 0.5 rad/s in the build-up direction: flipped within a second); the default table
    (FT_ROTOR_J_MIN 0 .. FT_ROTOR_J 8e-5) keeps both within +0.6 /s (docs/rotor-loss.md)."""
    h_nom = -pair_geometry(MODEL, motor).spin * 8e-5 * 2 * 1217.6
    robust = RotorLossLaw(MODEL, motor, {}, 0.004)
    one_value = RotorLossLaw(MODEL, motor, {"FT_ROTOR_J_MIN": 8e-5}, 0.004)
    assert _worst_closed_loop(one_value, 0.0) > 5.0
    assert _worst_closed_loop(robust, 0.0) < 0.2
    assert _worst_closed_loop(robust, h_nom) < 0.6
    assert _worst_closed_loop(one_value, h_nom) < 0.05
