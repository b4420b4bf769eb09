"""paper-adaptive's disturbance observers (docs/torque-rejection.md): a constant body torque and a
constant horizontal force are rejected to zero steady error; switched off, the standing errors of
the paper's law come back with the size its gains predict."""

import numpy as np
import pytest
from helpers import vehicle_state

from autopilot.laws.controllers.paper_adaptive import PaperAdaptiveController
from autopilot.laws.flight_stack import FlightStack, build_flight_stack
from autopilot.laws.model import VehicleModel
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import OutputKind, VehicleState
from simulator.physics.plant import Plant
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
J = np.array(VEHICLE.inertia_kg_m2, dtype=float)
G = VEHICLE.gravity_m_s2
DT = 0.004
MODEL = VehicleModel(4.0, J, G)
K_R, K_W, K_V, K_P = 11.0, 4.8, 1.5, 2.0  # eq. (28) gains, PAP_KP
HOLD = Trajectory.hold((0.0, 0.0, 0.0))
ONLY_TORQUE = {"ADA_FXY_W": 0.0}  # the torque term alone
OFF = {"ADA_FXY_W": 0.0, "ADA_TQ_W": 0.0}


def hover_with_torque(params, torque_frd_nm, duration_s=12.0):
    """Ideal-wrench plant at 1 kHz, hold at the origin, a constant body torque added to every
    command (the controller is not told: the stack reports its own command as realised). Returns
    (attitude error angle, e_R-free tilt check: the position) at the end and the controller."""
    plant = Plant(VEHICLE, 1000.0)
    plant.set_actuator("ideal-wrench")
    plant.reset((0.0, 0.0, 0.0))
    c = PaperAdaptiveController(MODEL, params, DT)
    stack = FlightStack(c, None, OutputKind.IDEAL_WRENCH)
    tau_d = np.asarray(torque_frd_nm, dtype=float)
    for _ in range(int(round(duration_s / DT))):
        cmd = stack.update(vehicle_state(plant.state), HOLD)
        plant.command_wrench(cmd.thrust_n, cmd.torque_frd_nm + tau_d)
        plant.step(4)
    return cmd.control.att_err_rad, plant.state.position_ned_m.copy(), c


def test_constant_body_torque_is_rejected_to_zero_steady_attitude_error():
    tau_d = [0.4, -0.3, 0.1]  # [N m]: the torque of a rotor ~13 % weak, and some yaw
    att, x, c = hover_with_torque(ONLY_TORQUE, tau_d)
    assert att < 1e-4
    assert np.linalg.norm(x) < 1e-3  # level, so no horizontal force: back on the hold point
    np.testing.assert_allclose(c.torque_estimate_frd_nm, tau_d, rtol=1e-3)  # the law cancels it


def test_term_off_gives_the_standing_error_predicted_by_the_gains():
    """Eq. (17) at rest with tau_d: J k_w k_R e_R + tau_d = 0, so |e_R| = |J^-1 tau_d| / (k_R k_w)
    (0.0887 rad for 0.4 N m about x). The body is then level (no horizontal force at rest), so R_d is
    tilted by e_R and eq. (20) needs a_d = g tan|e_R| from the eq. (9) correction: the position
    stands off by g tan|e_R| / (k_v k_p) (0.291 m)."""
    tau_d = np.array([0.4, 0.0, 0.0])
    e_pred = tau_d[0] / (J[0, 0] * K_R * K_W)
    att, x, _ = hover_with_torque(OFF, tau_d, duration_s=20.0)
    assert att == pytest.approx(e_pred, rel=0.02)
    assert abs(x[1]) == pytest.approx(G * np.tan(e_pred) / (K_V * K_P), rel=0.03)
    # the same about yaw: J_zz k_R k_w |e| = |tau_z|
    att_z, _, _ = hover_with_torque(OFF, [0.0, 0.0, 0.1], duration_s=6.0)
    assert att_z == pytest.approx(0.1 / (J[2, 2] * K_R * K_W), rel=0.02)


def test_saturation_is_not_taken_for_a_disturbance():
    """The observer learns from the realised torque: when the allocator gives none of a command
    (and the body therefore does not turn), the estimate does not move. Told nothing, it would
    blame a disturbance for the missing rate."""
    s = VehicleState(0.0, np.zeros(3), np.zeros(3), np.array([0.995, 0.0998, 0.0, 0.0]), np.zeros(3))
    est = {}
    for report in (True, False):
        c = PaperAdaptiveController(MODEL, ONLY_TORQUE, DT)
        for _ in range(50):
            out = c.update(s, HOLD)
            if report:
                c.observe_realised_wrench(out.thrust_n, np.zeros(3))
        est[report] = np.abs(c.torque_estimate_frd_nm).max()
    assert est[True] < 1e-12
    assert est[False] > 0.1


def test_torque_estimate_is_bounded():
    _, _, c = hover_with_torque({**ONLY_TORQUE, "ADA_TQ_MAX": 0.2}, [0.5, 0.0, 0.0], duration_s=1.0)
    assert c.torque_estimate_frd_nm[0] == pytest.approx(0.2)


def drag_hover(params, duration_s=15.0):
    """Rotor plant, eq. (31) drag in a 3 m/s wind (air moving north): a constant horizontal force."""
    plant = Plant(VEHICLE, 1000.0)
    plant.set_drag(0.172, 0.0025)
    plant.set_wind([3.0, 0.0, 0.0])
    plant.reset((0.0, 0.0, 0.0), motor_speeds_rad_s=[VEHICLE.airframe.hover_speed_rad_s(4.0, G)] * 4)
    stack = build_flight_stack(VEHICLE, params, "paper-adaptive", OutputKind.MOTORS, DT)
    for _ in range(int(round(duration_s / DT))):
        cmd = stack.update(vehicle_state(plant.state), HOLD)
        plant.command_motors(cmd.motor_speeds_rad_s)
        plant.step(4)
    return plant.state.position_ned_m.copy(), stack.controller


def test_constant_horizontal_force_is_rejected_and_off_gives_the_offset():
    """Drag of a 3 m/s wind at rest: mu1 3 + mu2 9 = 0.539 N, 0.135 m/s^2 at 4 kg. Without the force
    observer eq. (9)-(20) need the standing offset a / (k_v k_p) = 0.045 m downwind; with it, none."""
    a = (0.172 * 3.0 + 0.0025 * 9.0) / 4.0
    x_off, _ = drag_hover({"ADA_FXY_W": 0.0})
    assert x_off[0] == pytest.approx(a / (K_V * K_P), rel=0.03)
    x_on, c = drag_hover({})
    assert abs(x_on[0]) < 1e-3
    assert c.lateral_disturbance_ned_m_s2[0] == pytest.approx(a, rel=0.01)


def test_weak_motor_hover_on_rotors():
    """Motor 1 at 50 % from 1 s (a body torque and a thrust loss): the paper-adaptive default is
    back within 1 cm; with both observers off it stands ~0.5 m off or worse (issue 19's table)."""
    res = {}
    for name, params in (("on", {}), ("off", OFF)):
        plant = Plant(VEHICLE, 1000.0)
        plant.reset((0.0, 0.0, 0.0), motor_speeds_rad_s=[VEHICLE.airframe.hover_speed_rad_s(4.0, G)] * 4)
        stack = build_flight_stack(VEHICLE, params, "paper-adaptive", OutputKind.MOTORS, DT)
        for k in range(int(round(8.0 / DT))):
            if k * DT >= 1.0:
                plant.set_thrust_multipliers([0.5, 1.0, 1.0, 1.0])
            cmd = stack.update(vehicle_state(plant.state), HOLD)
            plant.command_motors(cmd.motor_speeds_rad_s)
            plant.step(4)
        res[name] = np.linalg.norm(plant.state.position_ned_m)
    assert res["on"] < 0.01
    assert res["off"] > 0.5
