"""The one list of controllers: each is selected by its name or by its fixed CTRL_TYPE code
(declared on the class, never derived from a position in a list).

The four built-in controllers have codes 0..3 (:data:`CONTROLLERS`). A user's controller (a
plugin, ``plugins``) is added with :func:`install` before the parameter table is built; its
code is >= :data:`PLUGIN_MIN_CTRL_TYPE` and a name or code already taken is refused with both
names. :func:`controllers`, :func:`controller_names` and :func:`ctrl_type_names` list the
built-ins and the installed plugins together.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping

from autopilot.laws.controllers.base import Controller
from autopilot.laws.controllers.lee import LeeController
from autopilot.laws.controllers.paper import PaperController
from autopilot.laws.controllers.paper_adaptive import PaperAdaptiveController
from autopilot.laws.controllers.pid import PidController
from autopilot.laws.model import VehicleModel
from sitl_common.params import ParamSpec

# The built-in controllers, in CTRL_TYPE order.
CONTROLLERS: tuple[type[Controller], ...] = tuple(
    sorted((PaperController, PaperAdaptiveController, LeeController, PidController), key=lambda c: c.ctrl_type)
)
CONTROLLER_NAMES: tuple[str, ...] = tuple(c.name for c in CONTROLLERS)
CTRL_TYPE_NAMES: dict[int, str] = {c.ctrl_type: c.name for c in CONTROLLERS}  # 0 paper, 1 paper-adaptive, 2 lee, 3 pid
PLUGIN_MIN_CTRL_TYPE = 100  # plugins' codes start here: 0..99 stay the project's
PLUGIN_MAX_CTRL_TYPE = 65535

_BY_NAME: dict[str, type[Controller]] = {c.name: c for c in CONTROLLERS}
_BY_CODE: dict[int, type[Controller]] = {c.ctrl_type: c for c in CONTROLLERS}
_SOURCE: dict[type[Controller], str] = {c: "built-in" for c in CONTROLLERS}
if len(_BY_NAME) != len(CONTROLLERS) or len(_BY_CODE) != len(CONTROLLERS):
    raise ImportError("two controllers share a name or a CTRL_TYPE code")


class PluginError(ValueError):
    """A controller plugin was refused; the message names it (and what it collides with)."""


def _label(cls: type) -> str:
    return f"{getattr(cls, 'name', cls.__name__)!s} ({_SOURCE.get(cls, f'{cls.__module__}:{cls.__qualname__}')})"


def check_plugin(cls, source: str) -> None:
    """Raise :class:`PluginError` unless ``cls`` is a usable controller class (structure only)."""
    where = f"controller plugin {source}"
    if not (inspect.isclass(cls) and issubclass(cls, Controller)):
        raise PluginError(f"{where}: {cls!r} is not a subclass of autopilot.laws.controllers.base.Controller")
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(cls.__abstractmethods__))
        raise PluginError(f"{where}: {cls.__name__} does not implement {missing}")
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name or any(ch.isspace() or ch == ":" for ch in name):
        raise PluginError(f"{where}: name must be a non-empty string without spaces or ':', got {name!r}")
    code = getattr(cls, "ctrl_type", None)
    if isinstance(code, bool) or not isinstance(code, int):
        raise PluginError(f"{where}: ctrl_type must be an int, got {code!r}")
    if not PLUGIN_MIN_CTRL_TYPE <= code <= PLUGIN_MAX_CTRL_TYPE:
        raise PluginError(
            f"{where}: ctrl_type {code} must be in {PLUGIN_MIN_CTRL_TYPE}..{PLUGIN_MAX_CTRL_TYPE} "
            f"(0..{PLUGIN_MIN_CTRL_TYPE - 1} are the project's)"
        )
    params = getattr(cls, "PARAMS", ())
    if not isinstance(params, tuple) or not all(isinstance(s, ParamSpec) for s in params):
        raise PluginError(f"{where}: PARAMS must be a tuple of sitl_common.params.ParamSpec")


def install(cls: type[Controller], source: str | None = None) -> type[Controller]:
    """Add a plugin controller to the list (idempotent for the same class).

    ``source`` says where it came from (an entry point, ``module:Class``), for messages.
    Refused (:class:`PluginError`, nothing changed) when the class is no controller, its code is
    below 100, or its name, code or a parameter name is already taken: the message names both.
    """
    source = source or f"{cls.__module__}:{cls.__qualname__}"
    check_plugin(cls, source)
    if _BY_NAME.get(cls.name) is cls:
        return cls
    other = _BY_NAME.get(cls.name) or _BY_CODE.get(cls.ctrl_type)
    if other is not None:
        what = f"name {cls.name!r}" if other.name == cls.name else f"CTRL_TYPE {cls.ctrl_type}"
        raise PluginError(f"controller plugin {cls.name} ({source}) and {_label(other)} share the {what}")
    taken = {s.name: c for c in _BY_NAME.values() for s in c.PARAMS}
    for spec in cls.PARAMS:
        if spec.name in taken:
            raise PluginError(
                f"controller plugin {cls.name} ({source}) declares parameter {spec.name}, "
                f"already declared by {_label(taken[spec.name])}"
            )
    _BY_NAME[cls.name] = cls
    _BY_CODE[cls.ctrl_type] = cls
    _SOURCE[cls] = source
    return cls


def uninstall(cls: type[Controller]) -> None:
    """Remove an installed plugin (tests); the built-ins stay."""
    if cls in CONTROLLERS or _BY_NAME.get(cls.name) is not cls:
        return
    del _BY_NAME[cls.name], _BY_CODE[cls.ctrl_type], _SOURCE[cls]


def is_plugin(cls: type[Controller]) -> bool:
    return cls.ctrl_type >= PLUGIN_MIN_CTRL_TYPE


def controllers() -> tuple[type[Controller], ...]:
    """The built-ins and the installed plugins, in CTRL_TYPE order."""
    return tuple(_BY_CODE[k] for k in sorted(_BY_CODE))


def controller_names() -> tuple[str, ...]:
    return tuple(c.name for c in controllers())


def ctrl_type_names() -> dict[int, str]:
    return {c.ctrl_type: c.name for c in controllers()}


def controller_source(name: str) -> str:
    """'built-in', or where the plugin came from."""
    return _SOURCE[controller_class(name)]


def controller_class(name: str) -> type[Controller]:
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; choose one of {', '.join(controller_names())}") from None


def controller_name_for(ctrl_type) -> str:
    """The controller name of a CTRL_TYPE value (ValueError when there is none)."""
    try:
        return _BY_CODE[int(ctrl_type)].name
    except (KeyError, ValueError, TypeError):
        raise ValueError(f"CTRL_TYPE {ctrl_type!r} is not one of {ctrl_type_names()}") from None


def ctrl_type_of(name: str) -> int:
    return controller_class(name).ctrl_type


def make_controller(name: str, model: VehicleModel, params: Mapping[str, float], dt_s: float) -> Controller:
    """The controller registered under ``name``."""
    return controller_class(name)(model, params, dt_s)
