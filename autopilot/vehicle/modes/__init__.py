"""The flight modes, one class each over a declared context (:mod:`.base`): takeoff, land, hold,
goto, offboard, position, rtl, mission, orbit. :func:`build_modes` is the one list the
commander's transition table uses; a new mode is one class here and one entry there.
:data:`PARAMS` gathers the automatic modes' parameters (each declared beside the mode that reads
it; the commander's table lists them with its own), Position mode's are :data:`.position.PARAMS`
(the parameter table lists them on their own, as before)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from autopilot.vehicle.manual import StickInput
from autopilot.vehicle.modes.base import FlightContext, FlightMode, ModeContext, Switch
from autopilot.vehicle.modes.goto import GotoMode
from autopilot.vehicle.modes.hold import HoldMode
from autopilot.vehicle.modes.land import LandMode
from autopilot.vehicle.modes.mission import MissionMode
from autopilot.vehicle.modes.offboard import OffboardMode
from autopilot.vehicle.modes.orbit import OrbitMode
from autopilot.vehicle.modes.position import PositionMode
from autopilot.vehicle.modes.rtl import RtlMode
from autopilot.vehicle.modes.takeoff import TakeoffMode
from autopilot.vehicle.offboard import OffboardInput
from sitl_common.params import ParamSpec

__all__ = ["FlightContext", "FlightMode", "ModeContext", "ModeSet", "Switch", "build_modes", "PARAMS"]

MODE_CLASSES = (TakeoffMode, LandMode, HoldMode, GotoMode, OffboardMode, PositionMode, RtlMode, MissionMode, OrbitMode)
PARAMS: tuple[ParamSpec, ...] = tuple(s for cls in MODE_CLASSES if cls is not PositionMode for s in cls.PARAMS)


@dataclass(frozen=True)
class ModeSet:
    """One instance of every mode, each under its own type (the commander's), by name in
    :meth:`table`."""

    takeoff: TakeoffMode
    land: LandMode
    hold: HoldMode
    goto: GotoMode
    offboard: OffboardMode
    position: PositionMode
    rtl: RtlMode
    mission: MissionMode
    orbit: OrbitMode

    @classmethod
    def build(cls, offboard: OffboardInput, sticks: StickInput) -> ModeSet:
        """Every mode over the commander's inputs."""
        return cls(TakeoffMode(), LandMode(), HoldMode(), GotoMode(), OffboardMode(offboard), PositionMode(sticks),
                   RtlMode(), MissionMode(), OrbitMode())  # fmt: skip

    def table(self) -> dict[str, FlightMode[Any]]:
        """The modes by name."""
        made: list[FlightMode[Any]] = [getattr(self, f.name) for f in fields(self)]
        return {m.name: m for m in made}


def build_modes(offboard: OffboardInput, sticks: StickInput) -> dict[str, FlightMode[Any]]:
    """One instance of every mode, by name, over the commander's inputs."""
    return ModeSet.build(offboard, sticks).table()
