"""The flight stack: controller -> (allocation, eq. (8)) -> :class:`ActuatorCommand`.

``FlightStack.update(state, trajectory)`` runs one control period. With ``OutputKind.MOTORS``
the wrench goes through the saturation-aware allocator and the command reports the wrench the
rotor speeds actually realise; with ``OutputKind.IDEAL_WRENCH`` the controller's (f, tau) is
passed through unchanged (an idealised actuator; negative thrust allowed).

Declares the stack's parameters ``CTRL_*``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from autopilot.laws.allocation import Allocator
from autopilot.laws.controllers.base import Controller
from autopilot.laws.controllers.registry import CONTROLLER_NAMES, CTRL_TYPE_NAMES, controller_name_for, make_controller
from autopilot.laws.inner_loop import InnerLoop, InnerTarget
from autopilot.laws.model import VehicleModel
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ActuatorCommand, OutputKind, VehicleState
from sitl_common.params import ParamSpec, read_param
from sitl_common.vehicle_config import VehicleConfig

# The control period used when the caller gives none [s]: 250 Hz.
DEFAULT_CONTROL_DT_S = 0.004

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "CTRL_TYPE",
        0,
        min(CTRL_TYPE_NAMES),
        max(CTRL_TYPE_NAMES),
        "",
        "Controller: " + ", ".join(f"{code} = {name}" for code, name in CTRL_TYPE_NAMES.items()) + ".",
        type="int",
        values=dict(CTRL_TYPE_NAMES),
    ),
    ParamSpec(
        "CTRL_MASS",
        4.0,
        0.05,
        100.0,
        "kg",
        "Vehicle mass the controller assumes (the simulator's true mass may differ).",
    ),
    ParamSpec(
        "CTRL_THR_PROJ",
        0,
        0,
        1,
        "",
        "Collective thrust: 0 = f_d = |m(g e3 - a_d)| (paper), 1 = projected on the body axis, "
        "max(0, m(g e3 - a_d) . R e3).",
        type="int",
        values={0: "paper f_d", 1: "projected on R e3"},
    ),
)

_SPECS = {s.name: s for s in PARAMS}


def _param(params: Mapping[str, float], name: str):
    return read_param(_SPECS[name], params)


class FlightStack:
    """One controller and one allocator; see the module docstring.

    Args:
        controller: any :class:`Controller`.
        allocator: the eq. (8) allocator; may be None for ``OutputKind.IDEAL_WRENCH``.
        output_kind: ``OutputKind.MOTORS`` or ``OutputKind.IDEAL_WRENCH`` (or their strings).
    """

    def __init__(self, controller: Controller, allocator: Allocator | None, output_kind: OutputKind | str):
        self.controller = controller
        self.allocator = allocator
        self.output_kind = OutputKind(output_kind)
        if self.output_kind is OutputKind.MOTORS and allocator is None:
            raise ValueError("OutputKind.MOTORS needs an allocator")
        # Controllers that estimate something from their own commands (paper-adaptive) learn
        # the wrench actually realised after saturation; the others skip the call.
        self._feedback = controller.observe_realised_wrench if controller.wants_realised_wrench() else None
        # Laws that predict their own acceleration (Lee's Omega_c) must know whether negative
        # thrust can be realised before the first feedback arrives.
        controller.set_actuator_can_push(self.output_kind is OutputKind.IDEAL_WRENCH)
        self.inner = InnerLoop(controller)  # the controller's attitude/rate part alone

    def reset(self) -> None:
        self.controller.reset()
        self.inner.reset()

    def update(self, state: VehicleState, trajectory: Trajectory) -> ActuatorCommand:
        """One control period: ValueError (from the controller) on a non-finite state."""
        return self._realise(self.controller.update(state, trajectory), True)

    def update_inner(self, state: VehicleState, target: InnerTarget) -> ActuatorCommand:
        """One control period of the inner loop alone (attitude or rate target + thrust, e.g.
        SET_ATTITUDE_TARGET offboard), through the same allocation."""
        return self._realise(self.inner.update(state, target), False)

    def _realise(self, out, feedback: bool) -> ActuatorCommand:
        if self.output_kind is OutputKind.MOTORS:
            # eq. (8), then eq. (7) on the allocated speeds: the wrench actually realised
            allocator = self.allocator
            assert allocator is not None  # MOTORS always has one (__init__)
            speeds, wrench = allocator.allocate_realised(out.thrust_n, out.torque_frd_nm)
            thrust_n, torque = float(wrench[0]), wrench[1:4]
        else:
            speeds = None
            thrust_n, torque = float(out.thrust_n), np.asarray(out.torque_frd_nm, dtype=float)
        if feedback and self._feedback is not None:
            self._feedback(thrust_n, torque)
        return ActuatorCommand(self.output_kind, thrust_n, torque, speeds, out)


def build_flight_stack(
    vehicle: VehicleModel | VehicleConfig,
    params: Mapping[str, float],
    controller_name: str | None = None,
    output_kind: OutputKind | str = OutputKind.MOTORS,
    dt_s: float = DEFAULT_CONTROL_DT_S,
) -> FlightStack:
    """The flight stack for the autopilot's :class:`VehicleModel` (or a vehicle file's contents).

    The controller assumes the model with its mass replaced by ``CTRL_MASS`` (what the autopilot
    believes; the simulated mass may differ); the allocator takes the model's airframe and rotor
    speed limits. The controller is ``controller_name`` when given, else the one ``CTRL_TYPE``
    selects. Names absent from ``params`` take their declared defaults. ``dt_s`` is the control
    period [s].
    """
    name = controller_name if controller_name is not None else controller_name_for(_param(params, "CTRL_TYPE"))
    if name not in CONTROLLER_NAMES:
        raise ValueError(f"unknown controller {name!r}; choose one of {', '.join(CONTROLLER_NAMES)}")
    model = VehicleModel.of(vehicle).with_mass(_param(params, "CTRL_MASS"))
    _param(params, "CTRL_THR_PROJ")  # validated here so that a bad value fails before any build
    controller = make_controller(name, model, params, dt_s)
    allocator = None
    if model.airframe is not None:
        allocator = Allocator(model.airframe, model.max_speed_rad_s, model.min_speed_rad_s)
    return FlightStack(controller, allocator, output_kind)
