"""What the estimator is told about the sensors: the EST_* values that match a scenario's
simulated sensors, set by the ground tools on both paths (in process: the parameter store;
through the processes: PARAM_SET before EST_TYPE, so that the noise densities, read at the
filter's reset, take effect).

Where the truth lives: the simulator's SIM_* sensor parameters (``simulator.sensors.params``,
the ``ideal`` / ``realistic`` sets and a scenario's ``sensors:``) say what the sensors *are*;
the autopilot's EST_* say what its filter *believes* they are, as a real autopilot is configured
for its hardware. Only the ground tool knows both (the autopilot and the simulator never import
each other), so a scenario with ``estimator: ekf`` gets its EST_* from its sensors here; an
explicit ``params`` / ``--param`` still wins. Matched:

- EST_GPS_DELAY = SIM_GPS_LAG_MS (latency compensation on the true lag);
- EST_MAG_DECL / EST_MAG_INCL = the simulator's Earth field at its home
  (``sitl_common.geodesy.earth_field_ned_gauss``, a dipole, not the World Magnetic Model);
- the white-noise figures (gyro, accelerometer, compass, barometer, GPS velocity): the
  simulator's values, never below :data:`NOISE_FLOOR` (the estimator's own defaults: a filter told
  that a sensor is perfect trusts it for ever, and the unmodelled parts, scale errors,
  baro drift, the slow GPS error, need the margin); the bias random walks likewise.

EST_GPS_P_NOISE is not matched: the simulator's HIL_GPS carries its accuracy (eph/epv), which the
filter uses.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.estimation.estimator import PARAMS as EST_PARAMS
from simulator.sensors.params import IDEAL
from sitl_common.geodesy import DEFAULT_HOME, earth_field_ned_gauss

_DEFAULTS = {p.name: p.default for p in EST_PARAMS}
# EST_* <- SIM_*, floored at the estimator's default (see the module docstring)
NOISE_MATCH: dict[str, str] = {
    "EST_GYR_NOISE": "SIM_GYR_NOISE",
    "EST_ACC_NOISE": "SIM_ACC_NOISE",
    "EST_GYR_BIAS_RW": "SIM_GYR_BIAS_RW",
    "EST_ACC_BIAS_RW": "SIM_ACC_BIAS_RW",
    "EST_MAG_NOISE": "SIM_MAG_NOISE",
    "EST_BARO_NOISE": "SIM_BARO_NOISE",
    "EST_GPS_V_NOISE": "SIM_GPS_VNOISE",
}
NOISE_FLOOR: dict[str, float] = {name: _DEFAULTS[name] for name in NOISE_MATCH}


def magnetic_field_params(home=DEFAULT_HOME) -> dict[str, float]:
    """EST_MAG_DECL, EST_MAG_INCL [rad] of the simulator's field at ``home`` (lat, lon, ...)."""
    n, e, d = earth_field_ned_gauss(home[0], home[1])
    return {"EST_MAG_DECL": math.atan2(e, n), "EST_MAG_INCL": math.atan2(d, math.hypot(n, e))}


def estimator_params(scenario, home=DEFAULT_HOME) -> dict[str, float]:
    """The EST_* values matching ``scenario``'s sensors ({} unless it flies on the estimator)."""
    if scenario.estimator != "ekf":
        return {}
    sim = {**IDEAL, **dict(scenario.sensors)}
    out = {name: max(NOISE_FLOOR[name], float(sim[source])) for name, source in NOISE_MATCH.items()}
    out["EST_GPS_DELAY"] = float(sim["SIM_GPS_LAG_MS"])
    out.update(magnetic_field_params(home))
    # as PARAM_SET carries them (REAL32), so that both paths give the autopilot the same numbers
    return {name: float(np.float32(value)) for name, value in out.items()}


__all__ = ["estimator_params", "magnetic_field_params", "NOISE_MATCH", "NOISE_FLOOR"]
