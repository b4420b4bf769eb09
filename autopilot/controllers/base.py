"""The interface every controller implements, and the registry that selects one by name."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from autopilot.trajectory import Trajectory
from autopilot.types import ControlOutput, VehicleState

CONTROLLER_NAMES = ("paper", "paper-adaptive", "lee", "pid")


@dataclass(frozen=True)
class VehicleModel:
    """What the controller assumes about the vehicle (may differ from the simulated truth).

    Attributes:
        mass_kg: assumed mass m [kg] (parameter CTRL_MASS; the simulator's SIM_MASS is the truth).
        inertia_kg_m2: J in body FRD [kg m^2], shape (3, 3).
        gravity_m_s2: g [m/s^2], along +z NED.
    """

    mass_kg: float
    inertia_kg_m2: np.ndarray
    gravity_m_s2: float = 9.81


class Controller(ABC):
    """State and trajectory in, wrench out. No sockets, no clocks: time is ``state.t_s``.

    ``dt_s`` is the control period, the paper's dt.
    """

    name: ClassVar[str]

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
        """One control step; raises ValueError when the state is not finite."""


def make_controller(name: str, model: VehicleModel, params: Mapping[str, float], dt_s: float) -> Controller:
    """Build the controller registered under ``name`` (one of :data:`CONTROLLER_NAMES`)."""
    from autopilot.controllers import lee, paper, paper_adaptive, pid

    classes = {
        "paper": paper.PaperController,
        "paper-adaptive": paper_adaptive.PaperAdaptiveController,
        "lee": lee.LeeController,
        "pid": pid.PidController,
    }
    try:
        cls = classes[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; choose one of {', '.join(CONTROLLER_NAMES)}") from None
    return cls(model, params, dt_s)


def check_finite_state(state: VehicleState) -> None:
    """Raise ValueError naming the first non-finite field of ``state``."""
    for field in ("position_ned_m", "velocity_ned_m_s", "q_wxyz", "omega_frd_rad_s"):
        if not np.all(np.isfinite(getattr(state, field))):
            raise ValueError(f"state.{field} is not finite")
    if not np.isfinite(state.t_s):
        raise ValueError("state.t_s is not finite")
