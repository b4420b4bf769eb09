"""The flight stack: controller -> (allocation, eq. (8)) -> :class:`ActuatorCommand`.

``FlightStack.update(state, trajectory)`` runs one control period. With ``OutputKind.MOTORS``
the wrench goes through the saturation-aware allocator and the command reports the wrench the
rotor speeds actually realise; with ``OutputKind.IDEAL_WRENCH`` the controller's (f, tau) is
passed through unchanged (an idealised actuator; negative thrust allowed).

With rotors, a rotor-loss override (``autopilot.laws.fault_tolerant``, FT_ENABLE) sits between
the controller's allocated command and the output: it passes the command through until a rotor is
lost, then flies the same setpoint with the rotor-loss law, whichever controller is selected.

Declares the stack's parameters ``CTRL_*``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from autopilot.laws.allocation import Allocator
from autopilot.laws.contained import ContainedController
from autopilot.laws.controllers import registry
from autopilot.laws.controllers.base import Controller
from autopilot.laws.controllers.registry import controller_name_for, make_controller
from autopilot.laws.fault_tolerant import FaultTolerance, supports
from autopilot.laws.inner_loop import InnerLoop, InnerTarget
from autopilot.laws.model import VehicleModel
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ActuatorCommand, OutputKind, VehicleState
from sitl_common.params import ParamSpec, read_param
from sitl_common.vehicle_config import VehicleConfig

# The control period used when the caller gives none [s]: 250 Hz.
DEFAULT_CONTROL_DT_S = 0.004

FALLBACK_CONTROLLER = "paper"  # flies (and lands) when a plugin controller fails (laws.contained)


def ctrl_type_spec() -> ParamSpec:
    """CTRL_TYPE over the controllers installed now (the built-ins and any plugins)."""
    names = registry.ctrl_type_names()
    return ParamSpec(
        "CTRL_TYPE",
        0,
        min(names),
        max(names),
        "",
        "Controller: " + ", ".join(f"{code} = {name}" for code, name in names.items()) + ".",
        type="int",
        values=names,
    )


def stack_params() -> tuple[ParamSpec, ...]:
    """The stack's parameters, CTRL_TYPE over the controllers installed now."""
    return (ctrl_type_spec(), *PARAMS[1:])


PARAMS: tuple[ParamSpec, ...] = (
    ctrl_type_spec(),  # the built-ins' (with plugins: stack_params())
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
    return read_param(ctrl_type_spec() if name == "CTRL_TYPE" else _SPECS[name], params)


class FlightStack:
    """One controller and one allocator; see the module docstring.

    Args:
        controller: any :class:`Controller`.
        allocator: the eq. (8) allocator; may be None for ``OutputKind.IDEAL_WRENCH``.
        output_kind: ``OutputKind.MOTORS`` or ``OutputKind.IDEAL_WRENCH`` (or their strings).
    """

    def __init__(
        self,
        controller: Controller,
        allocator: Allocator | None,
        output_kind: OutputKind | str,
        fault_tolerance: FaultTolerance | None = None,
    ):
        self.controller = controller
        self.fault_tolerance = fault_tolerance  # the rotor-loss override (rotors only), or None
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
        # the controller's attitude/rate part alone (a plugin's: its fallback's, laws.contained)
        self.inner = InnerLoop(controller.fallback if isinstance(controller, ContainedController) else controller)

    def reset(self) -> None:
        self.controller.reset()
        self.inner.reset()
        if self.fault_tolerance is not None:
            self.fault_tolerance.reset()

    def update(self, state: VehicleState, trajectory: Trajectory) -> ActuatorCommand:
        """One control period: ValueError (from the controller) on a non-finite state."""
        cmd = self._realise(self.controller.update(state, trajectory), True)
        if self.fault_tolerance is None:
            return cmd

        def reference():
            ref = trajectory.sample(state.t_s)
            return ref.position_ned_m, ref.velocity_ned_m_s, ref.acceleration_ned_m_s2

        return self.fault_tolerance.process(state, reference, cmd)

    def update_inner(self, state: VehicleState, target: InnerTarget) -> ActuatorCommand:
        """One control period of the inner loop alone (attitude or rate target + thrust, e.g.
        SET_ATTITUDE_TARGET offboard), through the same allocation."""
        cmd = self._realise(self.inner.update(state, target), False)
        if self.fault_tolerance is None:
            return cmd
        return self.fault_tolerance.process(state, None, cmd)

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
    clock: Callable[[], float] | None = None,
) -> FlightStack:
    """The flight stack for the autopilot's :class:`VehicleModel` (or a vehicle file's contents).

    The controller assumes the model with its mass replaced by ``CTRL_MASS`` (what the autopilot
    believes; the simulated mass may differ); the allocator takes the model's airframe and rotor
    speed limits. The controller is ``controller_name`` when given, else the one ``CTRL_TYPE``
    selects. Names absent from ``params`` take their declared defaults. ``dt_s`` is the control
    period [s]. A plugin controller (CTRL_TYPE >= 100) flies behind
    :class:`~autopilot.laws.contained.ContainedController` with :data:`FALLBACK_CONTROLLER` as
    its fallback; ``clock`` (seconds, injected: pure code reads none) times its calls.
    """
    name = controller_name if controller_name is not None else controller_name_for(_param(params, "CTRL_TYPE"))
    cls = registry.controller_class(name)  # ValueError listing the known ones
    model = VehicleModel.of(vehicle).with_mass(_param(params, "CTRL_MASS"))
    _param(params, "CTRL_THR_PROJ")  # validated here so that a bad value fails before any build
    if registry.is_plugin(cls):
        try:
            plugin = make_controller(name, model, params, dt_s)
        except Exception as exc:  # the user's constructor: a clear refusal, whatever it raised
            raise ValueError(f"controller {name}: building it raised {type(exc).__name__}: {exc}"[:200]) from None
        controller: Controller = ContainedController(
            plugin, make_controller(FALLBACK_CONTROLLER, model, params, dt_s), clock
        )
    else:
        controller = make_controller(name, model, params, dt_s)
    allocator = None
    if model.airframe is not None:
        allocator = Allocator(model.airframe, model.max_speed_rad_s, model.min_speed_rad_s)
    kind = OutputKind(output_kind)
    ft = FaultTolerance(model, params, dt_s) if kind is OutputKind.MOTORS and supports(model) else None
    return FlightStack(controller, allocator, kind, ft)
