"""Beyond the paper (issue 26): the figure-eight, the Lissajous curve and the minimum-snap
polynomial (config/scenarios/figure8.yaml, lissajous.yaml, min-snap.yaml), their targets as claims.

The targets were written down before any of these runs was flown, on physical grounds, the same
for every controller:

- mean path error below 0.1 m in the last 20 % (5 % of the curves' 2 m scale: what a position
  controller with these gains holds on a circle of that size, docs/results.md);
- behind the schedule x_d(t) by less than 1 s (the paper's case-1 latency claim, carried over);
- tilt within the vehicle's limit (full rotor thrust still holds the weight, as circle-wind-mass);
- min-snap only: at rest on the last waypoint within 0.05 m (the settle band of the metrics) in
  the last 20 %, where x_d rests there.

A path claim that holds because the vehicle never left its start (on the path) is marked trivial.
"""

from __future__ import annotations

from dataclasses import replace

from gcs_tools.claims.base import _Builder, _fmt, _target
from gcs_tools.claims.beyond import _hold_tilt_limit_deg

FIGURE8, LISSAJOUS, MIN_SNAP = "figure8", "lissajous", "min-snap"


STAYED_NOTE = "the vehicle never tilted past 1 deg: it stayed where it started, which is on the path"


def _curve(b: _Builder, scenario) -> None:
    s = scenario.name
    _target(b, f"{s}.path_final", "mean path error below 0.1 m in the last 20 %", "path_err_final_m", 0.1, "m")
    tilt = b.m.get("tilt_max_deg")
    if b.claims[-1].holds and tilt is not None and tilt < 1.0:  # moving horizontally means tilting
        b.claims[-1] = replace(b.claims[-1], trivial=True, note=STAYED_NOTE)
    _target(b, f"{s}.lag", "trails x_d(t) by less than 1 s in the last 20 % (case 1's claim, carried over)",
            "lag_final_s", 1.0, "s")  # fmt: skip
    limit = _hold_tilt_limit_deg(b.m.get("mass_initial_kg"))
    _target(b, f"{s}.tilt", f"tilt within the vehicle's limit ({_fmt(limit, 'deg')}: full thrust holds the weight)",
            "tilt_max_deg", limit, "deg")  # fmt: skip
    if s == MIN_SNAP:
        _target(b, f"{s}.rest", "at rest on the last waypoint: mean |x - x_d| below 0.05 m in the last 20 %",
                "track_err_final_m", 0.05, "m")  # fmt: skip


CASES = {FIGURE8: _curve, LISSAJOUS: _curve, MIN_SNAP: _curve}
