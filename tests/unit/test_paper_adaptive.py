"""``paper-adaptive``: mass estimation + bounded integral, on the simulated plant."""

import math

import numpy as np
import pytest
from helpers import closed_loop

from autopilot.laws.controllers.paper import PaperController
from autopilot.laws.controllers.paper_adaptive import (
    M_SIZE,
    M_THETA,
    PARAMS,
    PaperAdaptiveController,
    paper_adaptive_law,
)
from autopilot.laws.controllers.registry import make_controller
from autopilot.laws.flight_stack import build_flight_stack
from autopilot.laws.model import VehicleModel
from autopilot.laws.so3 import exp_so3
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import OutputKind, VehicleState
from simulator.physics.plant import Plant
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
J = np.array(VEHICLE.inertia_kg_m2, dtype=float)
G = VEHICLE.gravity_m_s2
DT = 0.004
MODEL = VehicleModel(4.0, J, G)


def fly(name, params, trajectory, duration_s, x0=(0, 0, 0), tether=False, mass_event=None):
    """Rotor plant at 1 kHz, flight stack (motors) at 250 Hz, assumed mass 4 kg throughout; returns
    (t, position, mass estimate, stack) arrays."""
    plant = Plant(VEHICLE, 1000.0)
    if tether:
        plant.set_tether("constraint", 2.0)
    plant.reset(x0)
    stack = build_flight_stack(VEHICLE, params, name, OutputKind.MOTORS, DT)
    masses = []

    def record(state, cmd):
        masses.append(getattr(stack.controller, "mass_estimate_kg", math.nan))

    t, x, _ = closed_loop(plant, stack, trajectory, duration_s, DT, mass_event, record)
    return t, x, np.array(masses), stack


def test_is_a_separate_controller():
    assert type(make_controller("paper", MODEL, {}, DT)) is PaperController
    c = make_controller("paper-adaptive", MODEL, {}, DT)
    assert isinstance(c, PaperAdaptiveController) and c.name == "paper-adaptive"
    assert c.mass_estimate_kg == 4.0


def test_hover_mass_change_without_tether():
    """4 -> 6 kg at t = 3 s, the law still told 4 kg: the plain law sags metres (it needs a
    standing 3.3 m/s velocity error); the adaptive law is back within 5 cm 3 s after."""
    hold = Trajectory.hold((0.0, 0.0, 0.0))
    t, x, m, _ = fly("paper-adaptive", {}, hold, 7.0, mass_event=(3.0, 6.0))
    assert np.abs(x[t >= 6.0, 2]).max() < 0.05
    assert m[-1] == pytest.approx(6.0, rel=0.02)
    t, x, _, _ = fly("paper", {}, hold, 7.0, mass_event=(3.0, 6.0))
    assert x[t >= 6.0, 2].min() > 0.5  # NED: positive z is below the setpoint


def test_high_speed_circle_mass_change_with_tether():
    """Paper case 2c: circle r = 2 m, w = 5.25 rad/s, tether 2 m, 4 -> 6 kg at t = 5 s."""
    circle = Trajectory.circle(2.0, 5.25, duration_s=15.0)
    t, x, m, _ = fly("paper-adaptive", {}, circle, 10.0, x0=(2, 0, 0), tether=True, mass_event=(5.0, 6.0))
    assert np.abs(x[t >= 8.0, 2]).max() < 0.05
    assert m[-1] == pytest.approx(6.0, rel=0.05)
    t, x, _, _ = fly("paper", {}, circle, 10.0, x0=(2, 0, 0), tether=True, mass_event=(5.0, 6.0))
    assert np.abs(x[t >= 8.0, 2]).max() > 0.05  # the tether alone leaves a standing sag


def test_estimate_stays_put_when_the_model_is_right():
    t, x, m, _ = fly("paper-adaptive", {}, Trajectory.hold((0, 0, 0)), 3.0)
    assert np.abs(m - 4.0).max() < 1e-6 and np.abs(x).max() < 1e-6


def test_estimate_is_bounded():
    """A 16 kg vehicle (4x the assumption, beyond ADA_MRAT_MAX = 3) pins m_hat at 12 kg."""
    _, _, m, _ = fly("paper-adaptive", {}, Trajectory.hold((0, 0, 0)), 3.0, mass_event=(0.5, 16.0))
    assert m.max() <= 12.0 + 1e-9
    assert m[-1] == pytest.approx(12.0)


def test_integral_is_bounded_and_freezes():
    params = {"ADA_KI_Z": 5.0, "ADA_I_MAX": 1.0, "ADA_EST_W": 0.0}
    _, x, _, stack = fly("paper-adaptive", params, Trajectory.hold((0, 0, 0)), 3.0, mass_event=(0.5, 6.0))
    a_i = stack.controller.integral_accel_ned_m_s2
    assert a_i[2] == pytest.approx(-1.0)  # asked for more thrust, clipped at the bound
    c = stack.controller
    c.freeze_adaptation()
    before = c.integral_accel_ned_m_s2, c.mass_estimate_kg
    s = VehicleState(0.0, np.array([0, 0, 1.0]), np.array([0, 0, 2.0]), np.array([1.0, 0, 0, 0]), np.zeros(3))
    for _ in range(50):
        c.update(s, Trajectory.hold((0, 0, 0)))
    np.testing.assert_array_equal(c.integral_accel_ned_m_s2, before[0])
    assert c.mass_estimate_kg == before[1]


def test_saturated_rotors_freeze_the_integral():
    c = PaperAdaptiveController(MODEL, {"ADA_KI_Z": 2.0, "ADA_EST_W": 0.0}, DT)
    hold = Trajectory.hold((0, 0, 0))
    sinking = VehicleState(0.0, np.array([0, 0, 1.0]), np.array([0, 0, 1.0]), np.array([1.0, 0, 0, 0]), np.zeros(3))
    c.update(sinking, hold)
    for _ in range(20):
        c.observe_realised_wrench(10.0)  # far below any command: rotors at their limit
        c.update(sinking, hold)
    np.testing.assert_array_equal(c.integral_accel_ned_m_s2, 0.0)
    c.update(sinking, hold)  # no report: the command counts as realised, the integral moves
    assert c.integral_accel_ned_m_s2[2] < 0.0


def test_parameters_declared():
    names = {s.name for s in PARAMS}
    assert all(n.startswith("ADA_") for n in names)
    for s in PARAMS:
        assert s.description and s.min <= s.default <= s.max and isinstance(s.unit, str)


def test_kernel_matches_python_source():
    rng = np.random.default_rng(11)
    for _ in range(20):
        mem = np.zeros(M_SIZE)
        mem[M_THETA] = 1.0
        mem[1:6] = rng.normal(0, 1, 5)
        mem[5] = 1.0  # ready
        mem[4] = 45.0
        mem[10] = 0.9
        mem[11:31] = rng.normal(0, 1, 20)  # the observers' states
        mem[31:40] = np.eye(3).ravel()  # the previous R_d of the rate feed-forward, ...
        mem[40:43] = rng.normal(0, 0.1, 3)  # ... its filtered Omega_d, and ready
        mem[43] = 1.0
        args = (
            rng.normal(0, 3, 3),
            rng.normal(0, 3, 3),
            exp_so3(rng.normal(0, 0.5, 3)),
            rng.normal(0, 1, 3),
            0.3,
            4.0,
            G,
            J,
            1.5,
            11.0,
            4.8,
            False,
            DT,
            6.0,
            50.0,
            0.33,
            2.0,
            10.0,
            0.5,
            1.0,
            5.0,
            rng.normal(0, 2, 3),  # acceleration feed-forward [m/s^2]
            900.0,  # torque observer gamma_t, L_t, bound
            60.0,
            5.0,
            25.0,  # horizontal force observer gamma_xy, L_xy, bound, gate
            10.0,
            2.0,
            0.7,
            0.077,  # angular-rate feed-forward: low-pass factor, bound [rad/s]
            2.0,
        )
        m1, m2 = mem.copy(), mem.copy()
        for a, b in zip(paper_adaptive_law(m1, *args), paper_adaptive_law.py_func(m2, *args)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(m1, m2, rtol=1e-12, atol=1e-12)
