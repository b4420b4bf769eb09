"""Beyond the paper: the circle with wind and the mass change (issue 15, circle-wind-mass), its
targets as claims and paper-adaptive against the other controllers."""

from __future__ import annotations

import math
from collections.abc import Callable

from gcs_tools.claims.base import (
    Claim,
    _Builder,
    _fmt,
    _lt,
    adaptive_vs_others,
)

CIRCLE_WIND_MASS = "circle-wind-mass"  # beyond the paper (issue 15), config/scenarios/circle-wind-mass.yaml


def _hold_tilt_limit_deg(mass_kg: float | None) -> float | None:
    """Tilt [deg] beyond which the paper vehicle's rotors at full speed can no longer hold the
    weight of ``mass_kg``: acos(m g / f_max), f_max = n c_T w_max^2 (config/vehicles)."""
    if mass_kg is None:
        return None
    from sitl_common.vehicle_config import DEFAULT_VEHICLE, load_vehicle

    v = load_vehicle(DEFAULT_VEHICLE)
    f_max = v.airframe.n_motors * v.airframe.thrust_coefficient * v.motor.max_speed_rad_s**2
    return math.degrees(math.acos(min(1.0, mass_kg * v.gravity_m_s2 / f_max)))


def _circle_wind_mass(b: _Builder, scenario) -> None:
    """Issue 15's targets on a circle the paper did not fly (2 m/s, no tether, eq. (31) drag, 2 m/s
    wind, 4 -> 6 kg at 5 s), checked for every controller; the comparisons are in
    :func:`evaluate_comparisons`."""
    m = b.m
    fig = "beyond the paper"

    def missed(key: str, unit: str, target: str) -> Callable[[], str]:
        return lambda: f"measured {_fmt(m[key], unit)}; target {target}"

    b.add(
        "circle-wind-mass.path_0p05",
        fig,
        "target: mean path error below 0.05 m in the last 20 % (no tether: the law makes the 2 m/s^2 "
        "centripetal acceleration itself)",
        "< 0.05 m",
        m["path_err_final_m"],
        "m",
        _lt(0.05),
        missed("path_err_final_m", "m", "< 0.05 m"),
    )
    b.add(
        "circle-wind-mass.z_0p05",
        fig,
        "target: mean z error below 0.05 m in the last 20 % (the mass grew 4 -> 6 kg at 5 s)",
        "< 0.05 m",
        m["z_err_final_m"],
        "m",
        _lt(0.05),
        missed("z_err_final_m", "m", "< 0.05 m"),
    )
    b.add(
        "circle-wind-mass.z_peak_0p1",
        fig,
        "target: z error after the mass change peaks below 0.1 m",
        "< 0.1 m",
        m["z_err_after_event_peak_m"],
        "m",
        _lt(0.1),
        missed("z_err_after_event_peak_m", "m", "< 0.1 m"),
    )
    limit = _hold_tilt_limit_deg(m.get("mass_after_event_kg"))
    b.add(
        "circle-wind-mass.tilt",
        fig,
        "target: tilt stays within the vehicle's limit, the tilt at which full rotor thrust still "
        f"holds the final weight ({_fmt(limit, 'deg')})",
        f"< {_fmt(limit, 'deg')}",
        m["tilt_max_deg"],
        "deg",
        (lambda v: False) if limit is None else _lt(limit),
        missed("tilt_max_deg", "deg", f"< {_fmt(limit, 'deg')}"),
    )


def _circle_wind_mass_comparisons(get) -> list[Claim]:
    """Beyond the paper: paper-adaptive against paper, Lee and PID on circle-wind-mass."""
    return adaptive_vs_others(
        get,
        CIRCLE_WIND_MASS,
        "beyond the paper",
        (
            ("path_err_final_m", "mean path error (last 20 %)", "m"),
            ("z_err_after_event_peak_m", "z error peak after the mass change", "m"),
        ),
    )
