"""paper-adaptive's angular-rate feed-forward (docs/torque-rejection.md section 6): on a circle at
constant speed, without disturbances, eq. (15)-(16)'s ``w_d = k_R e_R`` needs a standing attitude
error ``|w| sqrt(1 + (W / k_w)^2) / k_R`` to turn the body at its rate ``w`` (``w`` itself turns at the
circle's W in the body frame, ``|w'| = W |w|``, which eq. (16) makes from ``k_w (k_R e_R - w)``); the
lagging thrust vector makes the vehicle fly fast. With ``Omega_d`` fed forward only the ``w'`` part
is left, ``W |Omega_d| / (k_w k_R)`` (no angular-acceleration feed-forward), and the speed is the
path's."""

import math

import numpy as np
import pytest
from helpers import vehicle_state

from autopilot.laws.controllers.paper_adaptive import PaperAdaptiveController
from autopilot.laws.flight_stack import FlightStack
from autopilot.laws.model import VehicleModel
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import OutputKind
from simulator.physics.plant import Plant
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
J = np.array(VEHICLE.inertia_kg_m2, dtype=float)
G = VEHICLE.gravity_m_s2
DT = 0.004
MODEL = VehicleModel(4.0, J, G)
K_R, K_W = 11.0, 4.8  # eq. (28)
R_M, W_RAD_S = 2.0, 1.0  # 2 m/s, 2 m/s^2 centripetal
NO_OBSERVERS = {"ADA_FXY_W": 0.0, "ADA_TQ_W": 0.0}


def circle_attitude_error(params, duration_s=20.0):
    """Ideal-wrench plant at 1 kHz on the circle, started on it at its speed; the mean attitude
    error angle [rad] over the last 5 s, the mean body rate |w| [rad/s] and speed [m/s] over them,
    and the controller."""
    traj = Trajectory.circle(R_M, W_RAD_S, duration_s=duration_s + 5.0)
    plant = Plant(VEHICLE, 1000.0)
    plant.set_actuator("ideal-wrench")
    plant.reset((R_M, 0.0, 0.0), velocity_ned_m_s=(0.0, R_M * W_RAD_S, 0.0))
    c = PaperAdaptiveController(MODEL, params, DT)
    stack = FlightStack(c, None, OutputKind.IDEAL_WRENCH)
    errs, rates, speeds = [], [], []
    n = int(round(duration_s / DT))
    for k in range(n):
        cmd = stack.update(vehicle_state(plant.state), traj)
        plant.command_wrench(cmd.thrust_n, cmd.torque_frd_nm)
        plant.step(4)
        if k * DT >= duration_s - 5.0:
            errs.append(cmd.control.att_err_rad)
            rates.append(np.linalg.norm(plant.state.omega_frd_rad_s))
            speeds.append(np.linalg.norm(plant.state.velocity_ned_m_s))
    return float(np.mean(errs)), float(np.mean(rates)), float(np.mean(speeds)), c


def test_rate_feedforward_removes_the_standing_attitude_error_on_a_circle():
    # the thrust vector tilts by phi = atan(r w^2 / g) towards the centre and turns about the
    # vertical at w with the heading held: the attitude's rate is w sin(phi) (0.20 rad/s here)
    phi = math.atan(R_M * W_RAD_S**2 / G)
    rate = W_RAD_S * math.sin(phi)
    speed = R_M * W_RAD_S
    lag = math.sqrt(1.0 + (W_RAD_S / K_W) ** 2) / K_R
    off, w_off, v_off, _ = circle_attitude_error({**NO_OBSERVERS, "ADA_WFF_W": 0.0})
    assert off == pytest.approx(w_off * lag, rel=0.02)  # 0.022 rad
    assert v_off > 1.05 * speed  # the lagging thrust: flies fast (2.14 m/s) ...
    assert w_off > 1.1 * rate  # ... so turns faster and tilts more than the path asks
    on, w_on, v_on, c = circle_attitude_error(NO_OBSERVERS)
    w_d = np.linalg.norm(c.desired_rate_rad_s)
    assert w_d == pytest.approx(rate, rel=0.03)
    assert w_on == pytest.approx(w_d, rel=0.05)
    assert v_on == pytest.approx(speed, rel=0.01)
    assert on < 0.25 * off
    assert on == pytest.approx(W_RAD_S * w_d / (K_W * K_R), rel=0.3)  # 0.0038 rad: the w' term left


def test_rate_feedforward_is_off_at_a_hold_point():
    """A hold point's R_d does not turn: nothing is fed forward and the hover is the paper's."""
    plant = Plant(VEHICLE, 1000.0)
    plant.set_actuator("ideal-wrench")
    plant.reset((0.3, 0.0, 0.0))
    c = PaperAdaptiveController(MODEL, NO_OBSERVERS, DT)
    stack = FlightStack(c, None, OutputKind.IDEAL_WRENCH)
    hold = Trajectory.hold((0.0, 0.0, 0.0))
    for _ in range(int(round(10.0 / DT))):
        cmd = stack.update(vehicle_state(plant.state), hold)
        plant.command_wrench(cmd.thrust_n, cmd.torque_frd_nm)
        plant.step(4)
    assert np.linalg.norm(c.desired_rate_rad_s) < 1e-3  # [rad/s], decaying with the approach
    assert np.linalg.norm(plant.state.position_ned_m) < 1e-2
