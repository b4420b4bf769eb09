"""The autopilot's parameter table: every ``PARAMS`` declared beside the code that reads it,
gathered in a stable order (the MAVLink param_index order): the flight stack's ``CTRL_*``, each
controller's in CTRL_TYPE order (installed plugins last, ``laws.controllers.plugins``), the
commander's (with its modes'), the failsafes', the land detector's, the upload limits', the navigator's, Position
mode's, failure injection's, the estimator's, attitude offboard's, the geofence's, the failure
detector's, the rotor-loss override's."""

from __future__ import annotations

from collections.abc import Mapping

from autopilot.estimation import estimator
from autopilot.laws import fault_tolerant, flight_stack
from autopilot.laws.controllers import registry
from autopilot.vehicle import (
    attitude_offboard,
    commander,
    crash_detector,
    failsafes,
    failure_injection,
    geofence,
    land_detector,
    navigation,
    upload_limits,
)
from autopilot.vehicle.modes import position
from sitl_common.params import ParamSpec, ParamStore


def all_param_specs() -> tuple[ParamSpec, ...]:
    """Every autopilot parameter, in param_index order; ValueError if a name is declared twice."""
    groups = [flight_stack.stack_params()]
    for cls in registry.controllers():
        if not any(cls.PARAMS is g for g in groups):  # subclasses may share their parent's
            groups.append(cls.PARAMS)
    groups += [commander.PARAMS, failsafes.PARAMS, land_detector.PARAMS, upload_limits.PARAMS]
    groups += [navigation.PARAMS, position.PARAMS, failure_injection.PARAMS, estimator.PARAMS]
    groups += [attitude_offboard.PARAMS, geofence.PARAMS, crash_detector.PARAMS, fault_tolerant.PARAMS]
    specs = tuple(s for g in groups for s in g)
    _check_plugin_names(specs)
    ParamStore(specs)  # raises on a name declared twice
    return specs


def _check_plugin_names(specs: tuple[ParamSpec, ...]) -> None:
    """A plugin's parameter named as one of the autopilot's: refused naming both."""
    owner = {s.name: cls for cls in registry.controllers() if registry.is_plugin(cls) for s in cls.PARAMS}
    seen = set()
    for s in specs:
        if s.name in seen and s.name in owner:
            cls = owner[s.name]
            raise registry.PluginError(
                f"controller plugin {cls.name} ({registry.controller_source(cls.name)}) declares parameter "
                f"{s.name}, already an autopilot parameter"
            )
        seen.add(s.name)


def make_param_store(values: Mapping[str, float] | None = None) -> ParamStore:
    """The autopilot's parameters at their defaults, with ``values`` applied (ParamError names a bad one)."""
    return ParamStore(all_param_specs(), values)
