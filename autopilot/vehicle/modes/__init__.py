"""The flight modes, one class each over a declared context (:mod:`.base`): takeoff, land, hold,
goto, offboard, position, rtl, mission, orbit. :func:`build_modes` is the one list the
commander's transition table uses; a new mode is one class here and one entry there.
:data:`PARAMS` gathers the automatic modes' parameters (each declared beside the mode that reads
it; the commander's table lists them with its own), Position mode's are :data:`.position.PARAMS`
(the parameter table lists them on their own, as before)."""

from __future__ import annotations

from autopilot.vehicle.manual import StickInput
from autopilot.vehicle.modes.base import FlightMode, ModeContext, Switch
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

__all__ = ["FlightMode", "ModeContext", "Switch", "build_modes", "PARAMS"]

MODE_CLASSES = (TakeoffMode, LandMode, HoldMode, GotoMode, OffboardMode, PositionMode, RtlMode, MissionMode, OrbitMode)
PARAMS: tuple[ParamSpec, ...] = tuple(s for cls in MODE_CLASSES if cls is not PositionMode for s in cls.PARAMS)


def build_modes(offboard: OffboardInput, sticks: StickInput) -> dict[str, FlightMode]:
    """One instance of every mode, by name, over the commander's inputs."""
    made = (
        TakeoffMode(),
        LandMode(),
        HoldMode(),
        GotoMode(),
        OffboardMode(offboard),
        PositionMode(sticks),
        RtlMode(),
        MissionMode(),
        OrbitMode(),
    )
    return {m.name: m for m in made}
