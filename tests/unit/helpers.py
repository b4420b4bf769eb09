"""What several test files share: the closed loop of a flight stack on the simulated plant, and
the paper vehicle at the 100 Hz control rate the Lee and PID tests fly (``from helpers import ...``:
pytest puts ``tests/`` on ``sys.path`` for the test files in it)."""

from __future__ import annotations

import numpy as np

from autopilot.laws.allocation import Allocator
from autopilot.laws.flight_stack import FlightStack
from autopilot.laws.model import VehicleModel
from autopilot.laws.types import OutputKind, VehicleState
from simulator.physics.plant import Plant
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
MODEL = VehicleModel(VEHICLE.mass_kg, VEHICLE.inertia_kg_m2, VEHICLE.gravity_m_s2)
DT = 0.01  # 100 Hz control: the slowest rate the stack runs, the hardest for the loops
PHYS_PER_CTRL = 10  # 1 kHz physics
ALLOCATOR = Allocator(VEHICLE.airframe, VEHICLE.motor.max_speed_rad_s, VEHICLE.motor.min_speed_rad_s)
HOVER_SPEED = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2)


def vehicle_state(plant_state) -> VehicleState:
    """The autopilot's view of a plant state (copies: the law cannot alias the plant)."""
    s = plant_state
    return VehicleState(
        s.t_s, s.position_ned_m.copy(), s.velocity_ned_m_s.copy(), s.q_wxyz.copy(), s.omega_frd_rad_s.copy()
    )


def closed_loop(
    plant: Plant, stack: FlightStack, trajectory, duration_s: float, dt_s: float, mass_event=None, record=None
):
    """Fly ``plant`` with ``stack`` (control period ``dt_s``, a multiple of the plant's step) for
    ``duration_s``; returns ``(t, position_ned_m (n, 3), att_err_rad)`` per control period, as seen
    by the stack before its command. ``mass_event = (t_s, mass_kg)`` changes the true mass from
    ``t_s`` on; ``record(state, command)`` sees every period."""
    n_phys = int(round(dt_s / plant.dt_s))
    n = int(round(duration_s / dt_s))
    t, x, att = np.empty(n), np.empty((n, 3)), np.empty(n)
    for k in range(n):
        if mass_event is not None and k * dt_s >= mass_event[0] and plant.mass_kg != mass_event[1]:
            plant.set_mass(mass_event[1])
        state = vehicle_state(plant.state)
        cmd = stack.update(state, trajectory)
        if record is not None:
            record(state, cmd)
        if cmd.kind is OutputKind.MOTORS:
            plant.command_motors(cmd.motor_speeds_rad_s)
        else:
            plant.command_wrench(cmd.thrust_n, cmd.torque_frd_nm)
        plant.step(n_phys)
        t[k], x[k], att[k] = state.t_s, state.position_ned_m, cmd.control.att_err_rad
    return t, x, att


def fly(
    controller,
    trajectory,
    duration_s,
    position_ned_m,
    q_wxyz=(1.0, 0.0, 0.0, 0.0),
    actuator="ideal-wrench",
    mass_kg=None,
    record=None,
):
    """``controller`` at :data:`DT` through a flight stack on the 1 kHz plant starting at hover
    rotor speed (ideal wrench, or rotors through eq. (8) allocation, which reports the realised
    thrust back to laws that learn from it; with the ideal wrench the stack tells the law the
    actuator can push). ``mass_kg``: the plant's true mass; ``record(state, output)`` sees the
    controller's output every period. Returns t, |x - x_d(t)|, attitude error per period."""
    plant = Plant(VEHICLE, rate_hz=PHYS_PER_CTRL / DT)
    plant.set_actuator(actuator)
    if mass_kg is not None:
        plant.set_mass(mass_kg)
    plant.reset(position_ned_m, q_wxyz=q_wxyz, motor_speeds_rad_s=[HOVER_SPEED] * VEHICLE.airframe.n_motors)
    stack = FlightStack(controller, ALLOCATOR, actuator)
    stack.reset()
    see = None if record is None else (lambda state, cmd: record(state, cmd.control))
    t, x, att = closed_loop(plant, stack, trajectory, duration_s, DT, record=see)
    pos_err = np.array([np.linalg.norm(x[k] - trajectory.sample(tk).position_ned_m) for k, tk in enumerate(t)])
    return t, pos_err, att
