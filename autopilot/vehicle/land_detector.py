"""The land detector: in the air or on the ground, from the velocity and the IMU. Pure.

Three cues, each with its threshold as a parameter (``LNDMC_*``, after PX4's land detector):

* moving: |v| above ``LNDMC_AIR_VEL`` [m/s] counts as in the air (armed while moving: hold);
* airborne by the IMU: the specific force (HIL_SENSOR xacc/yacc/zacc) reads ~1 g upward on a
  vehicle resting on the ground (the ground's reaction) and ~0 in free fall; below
  ``LNDMC_FFALL_THR`` [m/s^2] nothing holds the vehicle up, i.e. it is airborne even at v = 0
  (a scenario that starts in the air, paused); ``LNDMC_FFALL_TTRI`` [s] confirms it while the
  motors idle;
* landed: during a landing, slower than ``LNDMC_VEL_MAX`` [m/s] while the descent reference
  lies ``LNDMC_BLOCK`` [m] or more below the vehicle (the ground holds it), for
  ``COM_DISARM_LAND`` [s] (the commander's parameter).

Without IMU data only the speed counts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from sitl_common.params import ParamSpec, read_param

STANDARD_G_M_S2 = 9.80665

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("LNDMC_VEL_MAX", 0.25, 0.01, 5.0, "m/s", "Landing: slower than this counts as still (landed)."),
    ParamSpec(
        "LNDMC_BLOCK",
        0.3,
        0.05,
        5.0,
        "m",
        "Landing: the descent reference this far below the vehicle means the ground holds it.",
    ),
    ParamSpec("LNDMC_AIR_VEL", 0.5, 0.05, 10.0, "m/s", "Faster than this counts as in the air (armed: hold)."),
    ParamSpec(
        "LNDMC_FFALL_THR",
        0.3 * STANDARD_G_M_S2,
        0.1,
        9.0,
        "m/s^2",
        "IMU specific force below this: nothing supports the vehicle, it is airborne.",
    ),
    ParamSpec(
        "LNDMC_FFALL_TTRI",
        0.02,
        0.0,
        5.0,
        "s",
        "Armed on idle: airborne by the IMU this long (autopilot time) before holding.",
    ),
)
_SPECS = {s.name: s for s in PARAMS}


class LandDetector:
    """See the module docstring. ``params`` is read at each call, so changes apply at once."""

    def __init__(self, params: Mapping[str, float]):
        self.params = params
        self._free_fall_since_s: float | None = None

    def _p(self, name: str) -> float:
        return float(read_param(_SPECS[name], self.params))

    def reset(self) -> None:
        self._free_fall_since_s = None

    def on_imu(self, now_s: float, fx: float, fy: float, fz: float) -> None:
        """The IMU's specific force [m/s^2, FRD] at ``now_s`` [s]; a non-finite one is ignored."""
        # three floats per exchange: plain arithmetic (numpy costs microseconds on this hot path)
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not math.isfinite(norm):
            return
        if norm < self._p("LNDMC_FFALL_THR"):
            if self._free_fall_since_s is None:
                self._free_fall_since_s = float(now_s)
        else:
            self._free_fall_since_s = None

    @property
    def airborne(self) -> bool:
        """The latest IMU reading says nothing supports the vehicle."""
        return self._free_fall_since_s is not None

    def airborne_confirmed(self, now_s: float) -> bool:
        """Airborne for at least LNDMC_FFALL_TTRI."""
        since = self._free_fall_since_s
        return since is not None and now_s - since >= self._p("LNDMC_FFALL_TTRI")

    def moving(self, speed_m_s: float) -> bool:
        """Faster than LNDMC_AIR_VEL: in the air."""
        return speed_m_s > self._p("LNDMC_AIR_VEL")

    @property
    def still_speed_m_s(self) -> float:
        """LNDMC_VEL_MAX [m/s]: slower counts as still."""
        return self._p("LNDMC_VEL_MAX")

    def still(self, speed_m_s: float) -> bool:
        """Slower than LNDMC_VEL_MAX."""
        return speed_m_s < self._p("LNDMC_VEL_MAX")

    def held_by_ground(self, reference_z_ned_m: float, z_ned_m: float) -> bool:
        """The descent reference lies LNDMC_BLOCK or more below the vehicle (NED z grows down)."""
        return reference_z_ned_m - z_ned_m > self._p("LNDMC_BLOCK")
