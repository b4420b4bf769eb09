"""The link failsafes of OFFBOARD: what the loss of the ground station or of the setpoint stream
asks the commander to do. Pure: wall times are arguments.

- GCS heartbeats silent for ``COM_DL_LOSS_T`` (wall clock), once a GCS heartbeat has been seen:
  ``COM_DLL_ACT`` (none / hold / land), announced once until the link comes back;
- the live setpoint stream silent for ``COM_OF_LOSS_T``: ``COM_OBL_ACT`` (hold / land);
- no setpoint source at all: hold.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

from autopilot.vehicle.decisions import Level
from sitl_common.params import ParamSpec, read_param

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "COM_OBL_ACT",
        1,
        1,
        2,
        "",
        "Offboard stream loss action: 1 = hold, 2 = land.",
        type="int",
        values={1: "hold", 2: "land"},
    ),
    ParamSpec(
        "COM_DL_LOSS_T",
        5.0,
        1.0,
        300.0,
        "s",
        "GCS heartbeats silent this long (wall clock) while in offboard triggers COM_DLL_ACT.",
    ),
    ParamSpec(
        "COM_DLL_ACT",
        1,
        0,
        2,
        "",
        "GCS link loss action in offboard: 0 = none, 1 = hold, 2 = land.",
        type="int",
        values={0: "none", 1: "hold", 2: "land"},
    ),
)
_SPECS = {s.name: s for s in PARAMS}
HOLD, LAND = "hold", "land"


class Failsafe(NamedTuple):
    """An event to tell the operator and the action it asks for (None, HOLD or LAND)."""

    level: Level
    text: str
    action: str | None


class LinkFailsafes:
    """The ground station's heartbeat bookkeeping and the checks (module docstring)."""

    def __init__(self, params: Mapping[str, float]):
        self.params = params
        self._gcs_seen_wall: float | None = None
        self._gcs_lost = False

    def _p(self, name: str):
        return read_param(_SPECS[name], self.params)

    def gcs_heartbeat(self, wall_s: float) -> str | None:
        """A ground-station heartbeat at ``wall_s``; the text to announce when the link came back."""
        regained = self._gcs_lost
        self._gcs_seen_wall = wall_s
        self._gcs_lost = False
        return "GCS link regained" if regained else None

    def rearm(self) -> None:
        """A new OFFBOARD episode (arming, entering OFFBOARD): a lost link may be announced again."""
        self._gcs_lost = False

    def check(self, offboard, wall_s: float, stream_loss_s: float) -> list[Failsafe]:
        """The failsafes due in OFFBOARD at ``wall_s`` (``offboard``: the setpoint source), in
        order; the first with an action is the one to act on (a lost GCS link that asks for
        none still lets the stream's failsafe act)."""
        out = []
        if (
            not self._gcs_lost
            and self._gcs_seen_wall is not None
            and wall_s - self._gcs_seen_wall > float(self._p("COM_DL_LOSS_T"))
        ):
            self._gcs_lost = True
            act = int(self._p("COM_DLL_ACT"))
            text = "GCS link lost" + {0: "", 1: ": holding", 2: ": landing"}[act]
            out.append(Failsafe(Level.CRITICAL, text, {0: None, 1: HOLD, 2: LAND}[act]))
            if act:
                return out
        if offboard.source == "live" and offboard.stream_lost(wall_s, stream_loss_s):
            land = int(self._p("COM_OBL_ACT")) == 2
            text = "offboard setpoints lost: " + ("landing" if land else "holding")
            out.append(Failsafe(Level.WARNING, text, LAND if land else HOLD))
        elif offboard.source is None:
            out.append(Failsafe(Level.WARNING, "offboard: no setpoint source: holding", HOLD))
        return out
