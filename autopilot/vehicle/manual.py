"""A ground station's sticks (MANUAL_CONTROL) as the input of Position mode
(:mod:`autopilot.vehicle.modes.position`): checked, normalised, and centred when stale. Pure: the
wall clock (stick freshness) is an argument.

Sticks, as MANUAL_CONTROL scales them: x forward, y right, r yaw right in [-1000, 1000]; z
thrust in [0, 1000], 500 = hold altitude. A stick within MAN_DEADZONE of centre is centred. Input
older than :data:`STALE_S` of wall time counts as centred sticks (a lost joystick brakes and
holds). An axis at INT16_MAX is "not used" (MAVLink) and counts as centred; any other value
outside its range makes the whole message ignored, counted by reason (:attr:`StickInput.rejected`).
"""

from __future__ import annotations

import math

STALE_S = 0.5  # wall time after which the last stick input counts as centred
AXIS_UNUSED = 32767  # INT16_MAX: MAVLink's "this axis is not used"


class StickInput:
    """The latest valid sticks, normalised: (forward, right, up, yaw) in [-1, 1], and the wall
    time they came; rejected messages counted by reason."""

    def __init__(self) -> None:
        self.sticks = (0.0, 0.0, 0.0, 0.0)
        self.wall_s = -math.inf
        self.rejected: dict[str, int] = {}
        self.accepted = 0

    def submit(self, x: int, y: int, z: int, r: int, wall_s: float) -> str | None:
        """One MANUAL_CONTROL's axes; None, or the reason it was ignored."""
        axes: list[int | None] = []
        for name, value, lo in (("x", x, -1000), ("y", y, -1000), ("z", z, 0), ("r", r, -1000)):
            if value == AXIS_UNUSED:
                axes.append(None)
                continue
            if not (isinstance(value, int) and lo <= value <= 1000):
                reason = f"MANUAL_CONTROL ignored: {name}={value} not in [{lo}, 1000]"
                key = f"{name} out of range"
                self.rejected[key] = self.rejected.get(key, 0) + 1
                return reason
            axes.append(value)
        fx, fy, fz, fr = axes
        self.sticks = (
            0.0 if fx is None else fx / 1000.0,
            0.0 if fy is None else fy / 1000.0,
            0.0 if fz is None else (fz - 500) / 500.0,
            0.0 if fr is None else fr / 1000.0,
        )
        self.wall_s = float(wall_s)
        self.accepted += 1
        return None

    def now(self, wall_s: float, deadzone: float) -> tuple[float, float, float, float]:
        """The sticks at ``wall_s``: centred when stale, each within ``deadzone`` centred (the
        rest rescaled so that full deflection stays full)."""
        if wall_s - self.wall_s > STALE_S:
            return (0.0, 0.0, 0.0, 0.0)

        def centred(s: float) -> float:
            a = abs(s)
            return 0.0 if a <= deadzone else math.copysign((a - deadzone) / (1.0 - deadzone), s)

        fx, fy, fz, fr = self.sticks
        return (centred(fx), centred(fy), centred(fz), centred(fr))
