"""Rotor-loss detection and the override in the flight stack (issue 20): an unannounced loss found
from the data within 0.3 s (measured: 2 control periods), the right rotor, whichever controller
flies; an announced one flown at the next period; a weak rotor (60 %) and the existing
scenarios' disturbances are not a loss; the autopilot's STATUSTEXT and MAVLink state."""

import math

import numpy as np
import pytest
from helpers import vehicle_state

from autopilot.laws.flight_stack import build_flight_stack
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import OutputKind
from autopilot.mavlink.modes import system_status
from autopilot.vehicle.decisions import Health
from gcs_tools.runners.inprocess import run_scenario
from simulator.physics.plant import Plant
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
DT = 0.004
T_FAIL = 1.0


def fly(controller: str, multipliers, duration_s: float = 2.0, announce: int | None = None, com_offset_m=None):
    """Hover at 5 m on ``controller`` through the flight stack (override on, the default), the
    rotor-loss physics on; at T_FAIL the rotor multipliers change. Returns (stack, heights)."""
    plant = Plant(VEHICLE)
    plant.set_rotational_damping([0.0, 0.0, 0.01707])
    plant.set_rotor_inertia(8e-5)
    plant.set_motor_time_constant(0.03)
    hover = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2)
    plant.reset((0.0, 0.0, -5.0), motor_speeds_rad_s=[hover] * 4)
    stack = build_flight_stack(VEHICLE, {}, controller, OutputKind.MOTORS, DT)
    hold = Trajectory.hold((0.0, 0.0, -5.0))
    z = []
    for i in range(int(round(duration_s / DT))):
        if i == int(round(T_FAIL / DT)):
            plant.set_thrust_multipliers(multipliers)
            if com_offset_m is not None:
                plant.set_com_offset(com_offset_m)
            if announce is not None:
                stack.fault_tolerance.announce(announce)
        cmd = stack.update(vehicle_state(plant.state), hold)
        plant.command_motors(cmd.motor_speeds_rad_s)
        plant.step(int(round(DT / plant.dt_s)))
        z.append(plant.state.position_ned_m[2])
    return stack, np.array(z)


def _off(motor):
    m = [1.0] * 4
    m[motor - 1] = 0.0
    return m


@pytest.mark.parametrize("controller,motor", [("paper", 1), ("lee", 2), ("pid", 3), ("paper-adaptive", 4)])
def test_an_unannounced_loss_is_found_from_the_data_within_0_3_s(controller, motor):
    stack, z = fly(controller, _off(motor))
    ft = stack.fault_tolerance
    assert ft.lost_motor == motor and not ft.announced
    assert 0.0 < ft.detected_at_s - T_FAIL <= 0.3
    assert ft.detected_at_s - T_FAIL <= 3 * DT + 1e-9  # what it measures on the truth: 2 periods
    assert ft.take_news() == [f"motor {motor} lost: fault-tolerant flight"]
    assert np.max(z) - (-5.0) < 2.0  # and the override holds the height


def test_an_announced_loss_is_flown_at_the_next_period():
    stack, _ = fly("paper", _off(2), duration_s=1.2, announce=2)
    ft = stack.fault_tolerance
    assert ft.lost_motor == 2 and ft.announced
    assert ft.detected_at_s == pytest.approx(T_FAIL, abs=1e-9)


def test_a_weak_rotor_is_not_a_lost_one():
    stack, _ = fly("paper", [0.6, 1.0, 1.0, 1.0], duration_s=4.0)
    assert stack.fault_tolerance.lost_motor is None


@pytest.mark.parametrize("controller", ["paper", "lee"])
def test_a_weak_rotor_with_a_com_shift_at_once_is_not_a_lost_one(controller):
    """The when2fail grid's corner: motor 1 at 30 % and the centre of mass 5 cm forward at the same
    instant: thrust down 0.7 T_1, torque down 0.7 T_1 d + f r_x, which together fit a lost motor 1
    (the first criteria took it for one); each part alone does not."""
    stack, _ = fly(controller, [0.3, 1.0, 1.0, 1.0], duration_s=2.0, com_offset_m=[0.05, 0.0, 0.0])
    assert stack.fault_tolerance.lost_motor is None


def test_ft_enable_0_leaves_the_controller_alone():
    plant_stack = build_flight_stack(VEHICLE, {"FT_ENABLE": 0}, "paper", OutputKind.MOTORS, DT)
    assert plant_stack.fault_tolerance.mode == 0
    assert build_flight_stack(VEHICLE, {}, "paper", OutputKind.IDEAL_WRENCH, DT).fault_tolerance is None


def test_heartbeat_state_is_critical_while_a_rotor_is_lost():
    assert system_status(Health.ACTIVE, 2) == 5  # MAV_STATE_CRITICAL
    assert system_status(Health.ACTIVE, None) == 4  # MAV_STATE_ACTIVE


# the existing scenarios with the disturbances the issue names: turbulence, a gust-free hover
# with a 60 % motor, the case-3 flip on rotors, a centre-of-mass offset, wind and a mass change
NO_LOSS = ["hover-turbulence", "hover-motor-degraded", "paper-3", "hover-com-offset", "circle-wind-mass"]


@pytest.mark.parametrize("name", NO_LOSS)
def test_no_false_detection_in_existing_scenarios(name):
    log = run_scenario(name, "paper", clock=None)
    said = [text for _, text in log.metadata.get("failsafes", [])]
    assert not any("lost: fault-tolerant" in text for text in said), said


def test_hover_rotor_loss_scenario_in_process():
    """The scenario file, in process on the real autopilot: motor 2 off at 3 s, unannounced."""
    log = run_scenario("hover-rotor-loss-2", "lee", clock=None)
    t, x = log.columns["t_s"], log.columns["position_ned_m"]
    said = log.metadata["failsafes"]
    ((t_said, text),) = [e for e in said if "lost" in e[1]]
    assert text == "motor 2 lost: fault-tolerant flight" and 3.0 < t_said <= 3.3
    assert np.max(x[:, 2]) + 5.0 < 2.0
    settled = t >= 9.0
    assert np.max(np.hypot(x[settled, 0], x[settled, 1])) < 1.0
    assert not log.diverged
    assert math.isfinite(float(x[-1, 2]))
