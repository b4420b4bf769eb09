"""The autopilot's parameter table: every ``PARAMS`` declared beside the code that reads it,
gathered in a stable order (the MAVLink param_index order): the flight stack's ``CTRL_*``, each
controller's in CTRL_TYPE order, the commander's (with its automatic modes'), the failsafes', the land detector's, the
upload limits', the navigator's, Position mode's, failure injection's, the estimator's,
attitude offboard's, the geofence's, the failure detector's."""

from __future__ import annotations

from collections.abc import Mapping

from autopilot.estimation import estimator
from autopilot.laws import flight_stack
from autopilot.laws.controllers.registry import CONTROLLERS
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
    groups = [flight_stack.PARAMS]
    for cls in CONTROLLERS:
        if not any(cls.PARAMS is g for g in groups):  # subclasses may share their parent's
            groups.append(cls.PARAMS)
    groups += [commander.PARAMS, failsafes.PARAMS, land_detector.PARAMS, upload_limits.PARAMS]
    groups += [navigation.PARAMS, position.PARAMS, failure_injection.PARAMS, estimator.PARAMS]
    groups += [attitude_offboard.PARAMS, geofence.PARAMS, crash_detector.PARAMS]
    specs = tuple(s for g in groups for s in g)
    ParamStore(specs)  # raises on a name declared twice
    return specs


def make_param_store(values: Mapping[str, float] | None = None) -> ParamStore:
    """The autopilot's parameters at their defaults, with ``values`` applied (ParamError names a bad one)."""
    return ParamStore(all_param_specs(), values)
