"""FlightStack / build_flight_stack: controller selection, model, allocation and pass-through."""

import math

import numpy as np
import pytest

from autopilot.laws.controllers.lee import LeeController
from autopilot.laws.controllers.paper import PaperController
from autopilot.laws.controllers.paper_adaptive import PaperAdaptiveController
from autopilot.laws.controllers.pid import PidController
from autopilot.laws.flight_stack import PARAMS, FlightStack, build_flight_stack, controller_name_for
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import OutputKind, VehicleState
from sitl_common.params import ParamError, ParamStore
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
HOLD = Trajectory.hold((0.0, 0.0, 0.0))


def _state(x=(0, 0, 0), v=(0, 0, 0), q=(1, 0, 0, 0), w=(0, 0, 0)):
    return VehicleState(0.0, np.array(x, float), np.array(v, float), np.array(q, float), np.array(w, float))


@pytest.mark.parametrize(
    "ctrl_type, cls", [(0, PaperController), (1, PaperAdaptiveController), (2, LeeController), (3, PidController)]
)
def test_ctrl_type_selects_the_controller(ctrl_type, cls):
    stack = build_flight_stack(VEHICLE, {"CTRL_TYPE": ctrl_type})
    assert type(stack.controller) is cls
    assert controller_name_for(ctrl_type) == cls.name


def test_explicit_name_overrides_ctrl_type_and_defaults_apply():
    stack = build_flight_stack(VEHICLE, {"CTRL_TYPE": 2}, controller_name="paper")
    assert type(stack.controller) is PaperController
    assert type(build_flight_stack(VEHICLE, {}).controller) is PaperController
    with pytest.raises(ValueError, match="unknown controller"):
        build_flight_stack(VEHICLE, {}, controller_name="nope")
    with pytest.raises(ParamError, match="CTRL_TYPE"):
        build_flight_stack(VEHICLE, {"CTRL_TYPE": 7})
    with pytest.raises(ParamError, match="CTRL_MASS"):
        build_flight_stack(VEHICLE, {"CTRL_MASS": -1.0})


def test_model_comes_from_ctrl_mass_and_the_vehicle():
    stack = build_flight_stack(VEHICLE, {"CTRL_MASS": 5.0}, dt_s=0.01)
    model = stack.controller.model
    assert model.mass_kg == 5.0 and model.gravity_m_s2 == VEHICLE.gravity_m_s2
    np.testing.assert_array_equal(model.inertia_kg_m2, VEHICLE.inertia_kg_m2)
    assert stack.controller.dt_s == 0.01
    cmd = stack.update(_state(), HOLD)
    assert cmd.thrust_n == pytest.approx(5.0 * VEHICLE.gravity_m_s2, rel=1e-9)


def test_motors_output_reports_the_realised_wrench():
    stack = build_flight_stack(VEHICLE, {})
    q = (math.cos(0.1), math.sin(0.1), 0.0, 0.0)  # rolled 0.2 rad: a torque is asked for
    cmd = stack.update(_state(q=q), HOLD)
    assert cmd.kind is OutputKind.MOTORS and cmd.motor_speeds_rad_s.shape == (4,)
    B = VEHICLE.airframe.effectiveness()
    wrench = B @ cmd.motor_speeds_rad_s**2
    assert cmd.thrust_n == pytest.approx(wrench[0])
    np.testing.assert_allclose(cmd.torque_frd_nm, wrench[1:], atol=1e-12)
    # inside the envelope the request is met exactly
    assert cmd.thrust_n == pytest.approx(cmd.control.thrust_n)
    np.testing.assert_allclose(cmd.torque_frd_nm, cmd.control.torque_frd_nm, atol=1e-9)
    assert np.all(cmd.motor_speeds_rad_s <= VEHICLE.motor.max_speed_rad_s)


def test_saturation_is_reported_not_hidden():
    stack = build_flight_stack(VEHICLE, {})
    cmd = stack.update(_state(x=(0, 0, 30.0), v=(0, 0, 20.0)), HOLD)  # far below, sinking fast
    max_thrust = 4 * VEHICLE.airframe.thrust_coefficient * VEHICLE.motor.max_speed_rad_s**2
    assert cmd.control.thrust_n > max_thrust
    assert cmd.thrust_n == pytest.approx(max_thrust, rel=1e-9)


def test_ideal_wrench_passes_through():
    stack = build_flight_stack(VEHICLE, {}, output_kind=OutputKind.IDEAL_WRENCH)
    q = (math.cos(1.5), math.sin(1.5), 0.0, 0.0)
    cmd = stack.update(_state(q=q), HOLD)
    assert cmd.kind is OutputKind.IDEAL_WRENCH and cmd.motor_speeds_rad_s is None
    assert cmd.thrust_n == cmd.control.thrust_n
    np.testing.assert_array_equal(cmd.torque_frd_nm, cmd.control.torque_frd_nm)
    assert FlightStack(stack.controller, None, "ideal-wrench").output_kind is OutputKind.IDEAL_WRENCH
    with pytest.raises(ValueError, match="allocator"):
        FlightStack(stack.controller, None, OutputKind.MOTORS)


def test_adaptive_controller_hears_the_realised_thrust():
    built = build_flight_stack(VEHICLE, {}, controller_name="paper-adaptive")
    controller, heard = built.controller, []
    original = controller.observe_realised_wrench
    controller.observe_realised_wrench = lambda f, tau: (heard.append(f), original(f, tau))
    stack = FlightStack(controller, built.allocator, OutputKind.MOTORS)
    cmd = stack.update(_state(x=(0, 0, 30.0), v=(0, 0, 20.0)), HOLD)
    assert heard == [cmd.thrust_n] and cmd.thrust_n < cmd.control.thrust_n


def test_works_with_a_param_store():
    store = ParamStore(specs=PARAMS + __import__("autopilot.laws.controllers.paper", fromlist=["PARAMS"]).PARAMS)
    store.set("CTRL_THR_PROJ", 1)
    stack = build_flight_stack(VEHICLE, store)
    assert stack.controller.project_thrust
    for s in PARAMS:
        assert s.name.startswith("CTRL_") and s.description and s.min <= s.default <= s.max
