"""Flight safety as PX4's failure detector has it: flip, free fall and crash (ground impact), and the
attitude checks before arming and take-off. Pure: the commander calls it with its clock and the
vehicle state.

Three detectors, each with its parameters (``FD_*``, after PX4's failure detector ``FD_FAIL_R`` /
``FD_FAIL_P`` / ``FD_FAIL_R_TTRI``):

* flip: the tilt (angle between the body z axis and down, ``acos(R[2, 2])``) above
  ``FD_FAIL_TILT`` [rad] for ``FD_FAIL_TTRI`` [s] while flying;
* free fall: the IMU's specific force below ``LNDMC_FFALL_THR`` (the land detector's cue) for
  ``FD_FFALL_TTRI`` [s] while flying with the motors commanded (a vehicle whose thrust is gone);
* crash (the ground impact's outcome): tilted beyond ``FD_FAIL_TILT``, slower than
  ``LNDMC_VEL_MAX`` and held up by something (not in free fall) for ``FD_CRASH_TTRI`` [s]: a
  vehicle lying on its side or upside down. Thrust only pushes along the body axis, so nothing
  but the ground (or a tether) keeps a vehicle tilted that far still.

What a detection does (``FD_ACT``): 0 = say it only (and no attitude check before arming);
1 (default) = disarm (motors off) when the flight began on the ground, say it only when it began
in the air; 2 = always disarm. A crash always disarms unless ``FD_ACT`` is 0. Why 1 by default: a
flight armed in the air is an experiment on the controller's recovery (the paper's case 3 starts
upside down, the sweeps start from any attitude), which the detector must not end; a vehicle that
took off from the ground and flips is lost, and its spinning rotors are what a person must be
protected from (PX4 terminates the same way; it keeps ``CBRK_FLIGHTTERM`` as the switch). Each
detection is said once per flight, with the measured value, as a CRITICAL event (STATUSTEXT).

Pre-arm and take-off: a vehicle on the ground tilted beyond ``FD_FAIL_TILT`` (upside down after a
crash) may not arm nor take off (:meth:`CrashDetector.tilt_problem`), unless ``FD_ACT`` is 0.
Scenario runs set ``FD_ACT`` 0 (``gcs_tools.scenario_flight.SCENARIO_PARAMS``: the detector's
texts are in the report, its actions stay out of the results).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

from sitl_common.params import ParamSpec, read_param

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "FD_FAIL_TILT",
        math.radians(60.0),
        math.radians(10.0),
        math.radians(180.0),
        "rad",
        "Failure detector: tilt beyond this (FD_FAIL_TTRI long) is a flip; no arming or take-off beyond it "
        "(PX4 FD_FAIL_R / FD_FAIL_P, 60 deg).",
    ),
    ParamSpec("FD_FAIL_TTRI", 0.3, 0.02, 5.0, "s", "Failure detector: tilt beyond FD_FAIL_TILT this long is a flip."),
    ParamSpec(
        "FD_FFALL_TTRI",
        1.0,
        0.1,
        10.0,
        "s",
        "Failure detector: flying in free fall (IMU below LNDMC_FFALL_THR) this long is a loss of thrust.",
    ),
    ParamSpec(
        "FD_CRASH_TTRI",
        1.0,
        0.1,
        10.0,
        "s",
        "Failure detector: still and tilted beyond FD_FAIL_TILT this long is a crash (lying on the ground).",
    ),
    ParamSpec(
        "FD_ACT",
        1,
        0,
        2,
        "",
        "Failure detector action: 0 = tell only (no attitude pre-arm check), 1 = disarm when the flight "
        "began on the ground, 2 = always disarm (a crash disarms unless 0).",
        type="int",
        values={0: "tell only", 1: "disarm, flights from the ground", 2: "always disarm"},
    ),
)
_SPECS = {s.name: s for s in PARAMS}


def tilt_rad(R) -> float:
    """Angle [rad] between the body z axis (FRD, down through the rotors' thrust) and NED down."""
    return math.acos(max(-1.0, min(1.0, float(R[2][2]))))


class Detection(NamedTuple):
    """What was detected (``kind``: 'flip', 'free fall', 'crash'), the text to say, and whether
    the commander must disarm."""

    kind: str
    text: str
    disarm: bool


class CrashDetector:
    """See the module docstring. ``params`` is read at each call, so changes apply at once."""

    def __init__(self, params: Mapping[str, float]):
        self.params = params
        self.reset()

    def _p(self, name: str) -> float:
        return float(read_param(_SPECS[name], self.params))

    def reset(self) -> None:
        """A new flight: every detector starts again and may be said again."""
        self._since: dict[str, float | None] = {"flip": None, "free fall": None, "crash": None}
        self._said: set[str] = set()
        self._peak_tilt = 0.0

    @property
    def crashed(self) -> bool:
        """A crash was detected in this flight (the vehicle lies on the ground: it may be disarmed)."""
        return "crash" in self._said

    def tilt_problem(self, R) -> str | None:
        """Pre-arm / take-off: the reason a vehicle on the ground at attitude ``R`` may not fly
        (None with FD_ACT 0: the detector only tells)."""
        if int(self._p("FD_ACT")) == 0:
            return None
        tilt = tilt_rad(R)
        limit = self._p("FD_FAIL_TILT")
        if tilt > limit:
            return f"vehicle tilted {math.degrees(tilt):.0f} deg (FD_FAIL_TILT {math.degrees(limit):.0f} deg)"
        return None

    def _held(self, key: str, on: bool, now_s: float, ttri_s: float) -> bool:
        """``on`` continuously for ``ttri_s`` [s] (per detector ``key``)."""
        if not on:
            self._since[key] = None
            return False
        since = self._since[key]
        if since is None:
            since = self._since[key] = now_s
        return now_s - since >= ttri_s

    def check(
        self, now_s: float, R, speed_m_s: float, free_fall: bool, still_m_s: float, began_on_ground: bool
    ) -> Detection | None:
        """One control step while flying: the first detection due (each is said once per flight).

        ``R``: attitude body FRD -> NED; ``speed_m_s``: |v| [m/s]; ``free_fall``: the IMU says nothing
        holds the vehicle up; ``still_m_s``: the land detector's LNDMC_VEL_MAX [m/s];
        ``began_on_ground``: this flight was armed on the ground (FD_ACT 1)."""
        tilt = tilt_rad(R)
        limit = self._p("FD_FAIL_TILT")
        act = int(self._p("FD_ACT"))
        tilted = tilt > limit
        self._peak_tilt = max(self._peak_tilt, tilt) if tilted else 0.0
        found = []
        if self._held("crash", tilted and speed_m_s < still_m_s and not free_fall, now_s, self._p("FD_CRASH_TTRI")):
            found.append(
                Detection(
                    "crash",
                    f"crash detected: still at {math.degrees(tilt):.0f} deg tilt for {self._p('FD_CRASH_TTRI'):g} s"
                    + (": disarming" if act else ""),
                    act > 0,
                )
            )
        disarm = act == 2 or (act == 1 and began_on_ground)
        end = ": disarming" if disarm else ""
        if self._held("flip", tilted, now_s, self._p("FD_FAIL_TTRI")):
            found.append(
                Detection(
                    "flip",
                    f"flip detected: tilt {math.degrees(self._peak_tilt):.0f} deg > FD_FAIL_TILT "
                    f"{math.degrees(limit):.0f} deg for {self._p('FD_FAIL_TTRI'):g} s{end}",
                    disarm,
                )
            )
        if self._held("free fall", free_fall, now_s, self._p("FD_FFALL_TTRI")):
            found.append(
                Detection(
                    "free fall",
                    f"free fall detected for {self._p('FD_FFALL_TTRI'):g} s: no thrust holds it up{end}",
                    disarm,
                )
            )
        for d in found:
            if d.kind not in self._said:
                self._said.add(d.kind)
                return d
        return None


__all__ = ["PARAMS", "CrashDetector", "Detection", "tilt_rad"]
