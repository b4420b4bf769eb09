"""Beyond the paper (issue 20): a lost rotor, unannounced, flown by the rotor-loss override
(autopilot/laws/fault_tolerant.py). The issue's targets as claims, for every controller (the
override takes over from whichever flies): hover at 5 m with motor k off, the 2 m/s circle with
motor 1 off mid-circle."""

from __future__ import annotations

from gcs_tools.claims.base import _Builder, _target

HOVER = tuple(f"hover-rotor-loss-{k}" for k in (1, 2, 3, 4))  # config/scenarios/hover-rotor-loss-k.yaml
CIRCLE = "circle-rotor-loss"  # config/scenarios/circle-rotor-loss.yaml


def _hover(b: _Builder, scenario) -> None:
    """Hold at 5 m, one motor off at 3 s, unannounced."""
    s = scenario.name
    _target(
        b, f"{s}.alt_loss", "altitude loss below 2 m (deepest point below the hold height)", "z_below_max_m", 2.0, "m"
    )
    _target(
        b, f"{s}.pos_final", "then within 1.0 m of the hover point (mean, last 20 %)", "track_err_final_m", 1.0, "m"
    )


def _circle(b: _Builder, scenario) -> None:
    """The 2 m/s circle at 5 m, motor 1 off at 6 s, unannounced."""
    _target(
        b, f"{CIRCLE}.above_1m", "never below 1 m above the ground (5 m start: falls < 4 m)", "z_below_max_m", 4.0, "m"
    )


CASES = {**{name: _hover for name in HOVER}, CIRCLE: _circle}
