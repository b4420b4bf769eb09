"""The link failsafes of OFFBOARD: what the loss of the ground station or of the setpoint stream
asks the commander to do; and the battery's. Pure: wall times are arguments.

- GCS heartbeats silent for ``COM_DL_LOSS_T`` (wall clock), once a GCS heartbeat has been seen:
  ``COM_DLL_ACT`` (none / hold / land), announced once until the link comes back;
- the live setpoint stream silent for ``COM_OF_LOSS_T``: ``COM_OBL_ACT`` (hold / land);
- no setpoint source at all: hold;
- the simulator link (the commander's health): no HIL_SENSOR for ``COM_SIM_LOSS_T`` of wall time
  (the loop judges it) is CRITICAL; invalid simulator states for ``COM_SIM_BAD_T`` of autopilot
  time while flying land from the last good state (:class:`StateFailsafe`);
- the battery (:class:`BatteryFailsafe`, PX4's parameters): remaining charge at or below
  ``BAT_LOW_THR`` a warning, ``BAT_CRIT_THR`` critical, ``BAT_EMERGEN_THR`` emergency, each said
  once; ``COM_LOW_BAT_ACT`` says what critical and emergency do while flying (0 warn only, 1 return
  at critical, 2 land at critical, 3 return at critical and land at emergency; "return" is RTL
  where the autopilot has it, else land).

Every failsafe event's text begins with :data:`FAILSAFE_PREFIX` (as the commander's own
"failsafe: landing" and "failsafe: disarmed (...)" do), whatever its severity: a ground station
recognises a failsafe STATUSTEXT by it (``gcs_tools.log_to_runlog``, the report's list).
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
BATTERY_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("BAT_LOW_THR", 0.15, 0.12, 0.5, "", "Battery remaining at or below this fraction: low (a warning)."),
    ParamSpec(
        "BAT_CRIT_THR", 0.07, 0.05, 0.5, "", "Battery remaining at or below this fraction: critical (COM_LOW_BAT_ACT)."
    ),
    ParamSpec("BAT_EMERGEN_THR", 0.05, 0.03, 0.5, "", "Battery remaining at or below this fraction: emergency."),
    ParamSpec(
        "COM_LOW_BAT_ACT",
        2,
        0,
        3,
        "",
        "Battery failsafe while flying: 0 = warn only, 1 = return (RTL, else land) at critical, 2 = land at "
        "critical, 3 = return at critical and land at emergency.",
        type="int",
        values={0: "warning", 1: "return", 2: "land", 3: "return, then land"},
    ),
)
PARAMS = PARAMS + BATTERY_PARAMS
COM_SIM_LOSS_T = ParamSpec(
    "COM_SIM_LOSS_T",
    0.5,
    0.05,
    10.0,
    "s",
    "No HIL_SENSOR for this long (wall clock): simulator link lost, system status CRITICAL.",
)
COM_SIM_BAD_T = ParamSpec(
    "COM_SIM_BAD_T",
    1.0,
    0.0,
    60.0,
    "s",
    "Flying on an invalid simulator state (no pose, not finite) this long of autopilot time: "
    "failsafe land from the last good state (as PX4 descends when its estimate is lost, "
    "COM_POS_FS_DELAY); 0 = never.",
)
_SPECS = {s.name: s for s in PARAMS}
HOLD, LAND, RTL = "hold", "land", "rtl"


class BatteryReport(NamedTuple):
    """A battery's state as its monitor reports it: terminal voltage [V], current [A] (NaN:
    unknown), remaining charge (fraction 0..1, NaN: unknown), charge drawn [Ah], energy drawn
    [J], its cell voltages [V] (empty: unknown), time left at this current [s] (0: unknown)."""

    voltage_v: float
    current_a: float
    remaining: float
    consumed_ah: float
    energy_j: float
    cell_voltages_v: tuple
    time_left_s: float = 0.0


FAILSAFE_PREFIX = "failsafe: "  # the opening of every failsafe event's text (module docstring)


class Failsafe(NamedTuple):
    """An event to tell the operator and the action it asks for (None, HOLD or LAND)."""

    level: Level
    text: str
    action: str | None


def _failsafe(level: Level, what: str, action: str | None) -> Failsafe:
    """A :class:`Failsafe` whose text is ``what`` after :data:`FAILSAFE_PREFIX`."""
    return Failsafe(level, FAILSAFE_PREFIX + what, action)


class StateFailsafe:
    """COM_SIM_BAD_T of invalid simulator states (module docstring): :meth:`check` each step."""

    def __init__(self, params: Mapping[str, float]) -> None:
        self.params = params
        self._bad_since_s: float | None = None  # autopilot time the state went bad [s]

    def check(self, now_s: float, state_ok: bool) -> str | None:
        """The failsafe's text when the state has been bad for COM_SIM_BAD_T at ``now_s`` [s]
        (again at every step until it is good), else None; 0 = never."""
        if state_ok:
            self._bad_since_s = None
            return None
        if self._bad_since_s is None:
            self._bad_since_s = now_s
        bad_s, limit = now_s - self._bad_since_s, float(read_param(COM_SIM_BAD_T, self.params))
        if limit <= 0.0 or bad_s < limit:
            return None
        return f"{FAILSAFE_PREFIX}simulator state invalid for {bad_s:.1f} s: landing"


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
            out.append(_failsafe(Level.CRITICAL, text, {0: None, 1: HOLD, 2: LAND}[act]))
            if act:
                return out
        if offboard.source in ("live", "attitude") and offboard.stream_lost(wall_s, stream_loss_s):
            land = int(self._p("COM_OBL_ACT")) == 2
            text = "offboard setpoints lost: " + ("landing" if land else "holding")
            out.append(_failsafe(Level.WARNING, text, LAND if land else HOLD))
        elif offboard.source is None:
            out.append(_failsafe(Level.WARNING, "offboard: no setpoint source: holding", HOLD))
        return out


_BATTERY_LEVELS = ("ok", "low", "critical", "emergency")
BATTERY_HYSTERESIS = 0.03  # a level is left only this far above its threshold (noise, rounding)


class BatteryFailsafe:
    """The battery's levels and the action each asks for (module docstring).

    :meth:`check` takes the remaining charge (fraction) of each battery report; every level is
    announced once on the way down and forgotten only when the charge comes back above its
    threshold + :data:`BATTERY_HYSTERESIS` (a fresh battery); each action is asked for once,
    while flying (a critical battery found on the ground acts once airborne)."""

    def __init__(self, params: Mapping[str, float]):
        self.params = params
        self.level = 0  # index in _BATTERY_LEVELS
        self._last_action: str | None = None

    def _p(self, name: str):
        return read_param(_SPECS[name], self.params)

    def _thresholds(self) -> tuple[float, float, float]:
        return float(self._p("BAT_LOW_THR")), float(self._p("BAT_CRIT_THR")), float(self._p("BAT_EMERGEN_THR"))

    @property
    def level_name(self) -> str:
        return _BATTERY_LEVELS[self.level]

    def check(self, remaining: float, flying: bool) -> list[Failsafe]:
        """The events and the action due for ``remaining`` (0..1; NaN: unknown, nothing)."""
        if not remaining == remaining:
            return []
        thr = self._thresholds()
        level = sum(1 for t in thr if remaining <= t)
        while self.level > level and remaining > thr[self.level - 1] + BATTERY_HYSTERESIS:
            self.level -= 1  # recharged or replaced: the level may be announced again
        if self.level < 2:
            self._last_action = None
        out = []
        if level > self.level:
            self.level = level
            pct = f"{100.0 * remaining:.0f} % remaining"
            text = {1: f"battery low: {pct}", 2: f"battery critical: {pct}", 3: f"battery emergency: {pct}"}[level]
            out.append(_failsafe(Level.WARNING if level == 1 else Level.CRITICAL, text, None))
        action = self._action(self.level)
        if flying and action is not None and action != self._last_action:
            self._last_action = action
            out.append(_failsafe(Level.CRITICAL, f"battery: {'returning' if action == RTL else 'landing'}", action))
        return out

    def _action(self, level: int) -> str | None:
        act = int(self._p("COM_LOW_BAT_ACT"))
        if level < 2 or act == 0:
            return None
        if act == 1:
            return RTL
        if act == 2:
            return LAND
        return LAND if level >= 3 else RTL
