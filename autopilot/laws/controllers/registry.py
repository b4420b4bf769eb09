"""The one list of controllers: each is selected by its name or by its fixed CTRL_TYPE code
(declared on the class, never derived from a position in a list)."""

from __future__ import annotations

from collections.abc import Mapping

from autopilot.laws.controllers.base import Controller
from autopilot.laws.controllers.lee import LeeController
from autopilot.laws.controllers.paper import PaperController
from autopilot.laws.controllers.paper_adaptive import PaperAdaptiveController
from autopilot.laws.controllers.pid import PidController
from autopilot.laws.model import VehicleModel

CONTROLLERS: tuple[type[Controller], ...] = tuple(
    sorted((PaperController, PaperAdaptiveController, LeeController, PidController), key=lambda c: c.ctrl_type)
)
_BY_NAME = {c.name: c for c in CONTROLLERS}
_BY_CODE = {c.ctrl_type: c for c in CONTROLLERS}
if len(_BY_NAME) != len(CONTROLLERS) or len(_BY_CODE) != len(CONTROLLERS):
    raise ImportError("two controllers share a name or a CTRL_TYPE code")

CONTROLLER_NAMES: tuple[str, ...] = tuple(c.name for c in CONTROLLERS)
CTRL_TYPE_NAMES: dict[int, str] = {c.ctrl_type: c.name for c in CONTROLLERS}  # 0 paper, 1 paper-adaptive, 2 lee, 3 pid


def controller_class(name: str) -> type[Controller]:
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; choose one of {', '.join(CONTROLLER_NAMES)}") from None


def controller_name_for(ctrl_type) -> str:
    """The controller name of a CTRL_TYPE value (ValueError when there is none)."""
    try:
        return _BY_CODE[int(ctrl_type)].name
    except (KeyError, ValueError, TypeError):
        raise ValueError(f"CTRL_TYPE {ctrl_type!r} is not one of {CTRL_TYPE_NAMES}") from None


def ctrl_type_of(name: str) -> int:
    return controller_class(name).ctrl_type


def make_controller(name: str, model: VehicleModel, params: Mapping[str, float], dt_s: float) -> Controller:
    """The controller registered under ``name``."""
    return controller_class(name)(model, params, dt_s)
