"""Compiled kernels give the numbers of their plain-Python source.

Two checks: every kernel ``f`` against ``f.py_func`` on a state with every effect on, and a
whole flight (rotor lag, drag, wind, tether, ground, ideal wrench, paper tether) run in a
subprocess with DIFFTRAJ_NO_JIT=1, where nothing is compiled, against the same flight here.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from simulator.physics import aerodynamics, ground, integrator, motors, rigid_body, tether
from simulator.physics import layout as L
from simulator.physics.plant import Plant
from sitl_common import jit
from sitl_common.airframe import Airframe
from sitl_common.vehicle_config import MotorConfig, VehicleConfig

REPO = Path(__file__).resolve().parents[2]


def paper_vehicle(**overrides) -> VehicleConfig:
    v = VehicleConfig(
        name="paper-test",
        mass_kg=4.0,
        inertia_kg_m2=np.diag([0.082, 0.082, 0.149]),
        gravity_m_s2=9.81,
        airframe=Airframe(arm_length_m=0.315, thrust_coefficient=1.3234e-5, moment_coefficient=1.0697e-7),
        motor=MotorConfig(max_speed_rad_s=1750.0, min_speed_rad_s=0.0, time_constant_s=0.03),
        drag_mu1=0.172,
        drag_mu2=0.0025,
        tether_length_m=2.0,
    )
    return dataclasses.replace(v, **overrides)


def busy_plant() -> Plant:
    """On the tether sphere, moving, tumbling slowly, rotors lagging, drag and wind on."""
    plant = Plant(paper_vehicle())
    plant.set_drag(0.172, 0.0025)
    plant.set_wind((1.0, -2.0, 0.5))
    plant.set_tether("constraint")
    q = np.array([0.9, 0.1, -0.3, 0.2])
    plant.reset((1.2, 1.6, 0.0), (-4.0, 3.0, 0.5), q / np.linalg.norm(q), (0.3, -0.2, 0.5), [800, 900, 850, 700])
    plant.command_motors([1000, 700, 950, 1100])
    plant.set_rotational_damping((0.01, 0.01, 0.017))  # the rotor-loss terms, on (issue 20)
    plant.set_rotor_inertia(8e-5)
    return plant


def run_reference_flight() -> list[list[float]]:
    """A 1.2 s flight through every code path; returns the state array after each phase."""
    plant = Plant(paper_vehicle())
    plant.set_ground(True)
    plant.set_drag(0.172, 0.0025)
    plant.set_wind((1.0, -0.5, 0.0))
    plant.set_tether("constraint", 1.0)
    plant.reset((0.2, 0.0, 0.0))
    out = []
    hover = plant.vehicle.airframe.hover_speed_rad_s(4.0, 9.81)
    for k in range(8):  # take off, tilt, drift into the rope
        plant.command_motors([1.3 * hover + 30 * k, 1.3 * hover - 20 * k, 1.25 * hover, 1.3 * hover + 10 * k])
        plant.step(100)
        out.append(plant._state.tolist())
    plant.set_actuator("ideal-wrench")
    plant.command_wrench(-5.0, (0.01, -0.02, 0.003))
    plant.set_tether("paper", 1.0)
    plant.step(200)
    out.append(plant._state.tolist())
    plant.set_tether("off")
    plant.set_actuator("motors")
    plant.command_motors([0, 0, 0, 0])
    plant.step(200)  # falls back onto the ground
    out.append(plant._state.tolist())
    return out


def _same(a, b, rtol=1e-12, atol=1e-12):
    if a is None:
        assert b is None
    elif isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b)
        for x, y in zip(a, b):
            _same(x, y, rtol, atol)
    else:
        np.testing.assert_allclose(a, b, rtol=rtol, atol=atol)


needs_jit = pytest.mark.skipif(not jit.JIT_ENABLED, reason="numba disabled: f is f.py_func")


def _pure_cases():
    plant = busy_plant()
    s, p, b = plant._state, plant._params, plant._effectiveness
    q = tuple(s[L.S_QUAT : L.S_QUAT + 4])
    return [
        (rigid_body.normalised_quaternion, (1.0, 2.0, -0.5, 0.1)),
        (rigid_body.rotate_body_to_ned, q + (0.3, -1.0, 2.0)),
        (rigid_body.rotate_ned_to_body, q + (0.3, -1.0, 2.0)),
        (rigid_body.body_z_axis_ned, q),
        (rigid_body.quaternion_derivative, q + (0.3, -0.2, 0.5)),
        (rigid_body.angular_acceleration, (0.3, -0.2, 0.5, 0.01, 0.02, -0.03, p)),
        (motors.lag_decay, (5e-4, 0.03)),
        (motors.lagged_speed, (800.0, 1000.0, 0.98)),
        (motors.rotor_wrench, (b, s, p, 0.97)),
        (aerodynamics.drag_force, (-4.0, 3.0, 0.5, p)),
        (tether.tether_engaged, (1.2, 1.6, 0.0, p)),
        (tether.constraint_tension, (1.2, 1.6, 0.0, -4.0, 3.0, 0.5, 3.0, -2.0, 1.0, 4.0, 2.0, 100.0)),
        (tether.paper_tension, (1.2, 1.6, 0.0, -4.0, 3.0, 0.5, 3.0, -2.0, 1.0, 4.0)),
        (tether.tether_force, (1.2, 1.6, 0.0, -4.0, 3.0, 0.5, 3.0, -2.0, 1.0, 3.0, -2.0, 0.9, True, p)),
        (ground.stays_on_ground, (s, p, 0.5)),
        (integrator.actuator_wrench, (b, s, p, 0.97)),
        (motors.rotor_momentum, (b, s, p, 0.97)),
        (aerodynamics.rotational_damping, (0.3, -0.2, 0.5, p)),
    ]


@needs_jit
@pytest.mark.parametrize("index", range(len(_pure_cases())))
def test_pure_kernel_matches_py_func(index):
    kernel, args = _pure_cases()[index]
    _same(kernel(*args), kernel.py_func(*args))


def _inplace_cases():
    return [
        (motors.advance_rotor_speeds, lambda s, p, b: (s, p, 0.9)),
        (tether.catch_on_sphere, lambda s, p, b: (s * np.r_[[1.1] * 3, np.ones(s.size - 3)], p)),
        (ground.hold_on_ground, lambda s, p, b: (s, p)),
        (ground.resolve_ground_contact, lambda s, p, b: (s + np.r_[0, 0, 3.0, np.zeros(s.size - 3)], p)),
        (integrator.renormalise_attitude, lambda s, p, b: (s * 1.01,)),
        (integrator.derivative, lambda s, p, b: (s, 30.0, 0.1, -0.2, 0.05, -0.2, True, p, np.zeros(L.N_RIGID))),
        (integrator.step, lambda s, p, b: (s, p, b, 300)),
        (integrator.evaluate_outputs, lambda s, p, b: (s, p, b, np.zeros(L.N_OUTPUTS))),
    ]


@needs_jit
@pytest.mark.parametrize("index", range(len(_inplace_cases())))
def test_inplace_kernel_matches_py_func(index):
    kernel, make_args = _inplace_cases()[index]
    plant = busy_plant()
    plant._params[L.P_GROUND_ENABLED] = 1.0
    args_jit = make_args(plant._state.copy(), plant._params.copy(), plant._effectiveness)
    args_py = tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args_jit)
    _same(kernel(*args_jit), kernel.py_func(*args_py))
    for a, b in zip(args_jit, args_py):
        if isinstance(a, np.ndarray):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_reference_flight_visits_every_mode():
    """Guards the equivalence test below: the flight must exercise what it claims to."""
    states = np.array(run_reference_flight())
    assert states[0, L.S_POS + 2] < 0.0  # took off
    radii = np.linalg.norm(states[:8, L.S_POS : L.S_POS + 3], axis=1)
    assert np.any(np.isclose(radii, 1.0, atol=1e-9))  # rope taut at some phase end
    assert states[-1, L.S_ON_GROUND] == 1.0  # landed again


@pytest.mark.skipif(not jit.JIT_ENABLED, reason="numba disabled: both runs would be plain Python")
def test_whole_flight_without_jit_matches_compiled():
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]);"
        "from sitl_common import jit; assert not jit.JIT_ENABLED;"
        "import test_physics_kernels as t; print(json.dumps(t.run_reference_flight()))"
    )
    env = dict(os.environ, DIFFTRAJ_NO_JIT="1")
    res = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).resolve().parent)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    plain = np.array(json.loads(res.stdout.strip().splitlines()[-1]))
    compiled = np.array(run_reference_flight())
    np.testing.assert_allclose(compiled, plain, rtol=1e-9, atol=1e-9)
    assert math.isfinite(float(compiled.sum()))
