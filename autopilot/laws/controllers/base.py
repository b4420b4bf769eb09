"""The interface every controller implements (see ``registry`` for the list of them)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import ClassVar

from autopilot.laws.model import VehicleModel
from autopilot.laws.trajectory import Trajectory
from autopilot.laws.types import ControlOutput, VehicleState
from sitl_common.params import ParamSpec


class Controller(ABC):
    """State and trajectory in, wrench out. No sockets, no clocks: time is ``state.t_s``.

    ``dt_s`` is the control period, the paper's dt. Each subclass declares its ``name`` and its
    fixed ``ctrl_type`` code (the CTRL_TYPE parameter value that selects it) and ``PARAMS``, the
    parameters it reads.
    """

    # class attributes a wrapper instance may shadow (laws.contained names itself after its plugin)
    name: str
    ctrl_type: int
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = ()

    def __init__(self, model: VehicleModel, params: Mapping[str, float], dt_s: float):
        self.model = model
        self.dt_s = float(dt_s)
        self.configure(params)
        self.reset()

    @abstractmethod
    def configure(self, params: Mapping[str, float]) -> None:
        """Read gains and limits from ``params``; keeps internal state (integrators etc.)."""

    @abstractmethod
    def reset(self) -> None:
        """Forget internal state (integrators, previous search point, filters)."""

    @abstractmethod
    def update(self, state: VehicleState, trajectory: Trajectory) -> ControlOutput:
        """One control step."""

    # Optional hooks, called by the flight stack; the defaults do nothing.
    def observe_realised_wrench(self, thrust_n: float, torque_frd_nm) -> None:
        """The wrench the actuator realised for the last command (after allocation and saturation)."""
        return None

    def set_actuator_can_push(self, can_push: bool) -> None:
        """Whether the actuator realises negative thrust (the ideal-wrench actuator does)."""
        return None

    def wants_realised_wrench(self) -> bool:
        """True when the subclass overrides :meth:`observe_realised_wrench` (the stack then calls it)."""
        return type(self).observe_realised_wrench is not Controller.observe_realised_wrench
