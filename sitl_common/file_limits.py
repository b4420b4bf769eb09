"""The size limits of every input file (scenario, sweep, mission, vehicle), in one table.

Checked where a file is loaded, on the parsed values and before anything is built from them
(a run's arrays, a sweep's runs, a mission's messages), so an absurd file is refused in one line
naming the file and the key (``FILE: key: reason``) instead of hanging, running out of memory or
failing deep inside with a bare ``OverflowError``. The numbers are generous for this project's
flights (the paper's runs last 15-20 s at <= 10.5 m/s within a few metres) and far below what
would exhaust the machine. Limits that are the autopilot's own (mission items, distance from
home, speeds) stay where the autopilot declares them and the ground side reads them there.
"""

from __future__ import annotations

import math
from pathlib import Path

MAX_FILE_BYTES = 1_000_000  # any input file; the largest shipped one is a few KB

# scenario (simulator.scenario): (section, key) -> largest magnitude, per component for vectors
MAX_DURATION_S = 3600.0
MAX_EVENTS = 100  # simulator.session keeps at most 256 pending SIM_* changes
MAX_POSITION_M = 10_000.0  # as the autopilot's upload and mission limits
MAX_SPEED_M_S = 100.0  # the setpoint velocity limit (autopilot.vehicle.offboard)
MAX_INITIAL_SPEED_M_S = 1000.0  # a start state (divergence tests start falling at 200 m/s)
MAX_RATE_RAD_S = 100.0  # body rates and circle rates
SCENARIO_LIMITS: dict[tuple[str, str], tuple[float, str]] = {
    ("", "duration_s"): (MAX_DURATION_S, "s"),
    ("", "preroll_s"): (MAX_DURATION_S, "s"),
    ("initial", "position_ned"): (MAX_POSITION_M, "m"),
    ("initial", "velocity_ned"): (MAX_INITIAL_SPEED_M_S, "m/s"),
    ("initial", "omega_frd"): (MAX_RATE_RAD_S, "rad/s"),
    ("trajectory", "radius_m"): (MAX_POSITION_M, "m"),
    ("trajectory", "omega_rad_s"): (MAX_RATE_RAD_S, "rad/s"),
    ("trajectory", "center_ned"): (MAX_POSITION_M, "m"),
    ("trajectory", "position_ned"): (MAX_POSITION_M, "m"),
}

# vehicle (sitl_common.vehicle_config): far beyond any multirotor, far below float overflow
VEHICLE_LIMITS: dict[tuple[str, str], tuple[float, str]] = {
    ("", "mass_kg"): (1000.0, "kg"),
    ("", "gravity_m_s2"): (100.0, "m/s^2"),
    ("", "arm_length_m"): (10.0, "m"),
    ("", "thrust_coefficient_n_per_rad2_s2"): (1.0, "N/(rad/s)^2"),
    ("", "moment_coefficient_nm_per_rad2_s2"): (1.0, "N m/(rad/s)^2"),
    ("motors", "max_speed_rad_s"): (1e5, "rad/s"),
    ("motors", "min_speed_rad_s"): (1e5, "rad/s"),
    ("motors", "time_constant_s"): (10.0, "s"),
    ("drag", "mu1_n_s_per_m"): (1000.0, "N s/m"),
    ("drag", "mu2_n_s2_per_m2"): (1000.0, "N s^2/m^2"),
    ("tether", "length_m"): (MAX_POSITION_M, "m"),
}

# sweep (gcs_tools.sweep.spec)
MAX_RUNS = 10_000  # scenarios x controllers x grid points x samples
MAX_CONTROL_RATE_HZ = 2000.0
MAX_PHYSICS_RATE_HZ = 20_000.0


class FileTooLarge(ValueError):
    """A file above MAX_FILE_BYTES (the message names it)."""


def check_size(path: str | Path, shown: str | None = None) -> None:
    """Refuse a file above :data:`MAX_FILE_BYTES` before reading it (a missing file is left to
    the reader's own error)."""
    try:
        size = Path(path).stat().st_size
    except OSError:
        return
    if size > MAX_FILE_BYTES:
        raise FileTooLarge(f"{shown or path}: (file): {size} bytes, at most {MAX_FILE_BYTES} (an input file, not data)")


def magnitude_problem(value, bound: float, unit: str) -> str | None:
    """Why a parsed number or list of numbers exceeds ``bound`` in magnitude, or None (anything
    that is not a number is left to the loader's own type checks)."""
    items = value if isinstance(value, (list, tuple)) else [value]
    for i, x in enumerate(items):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            continue
        if math.isfinite(x) and abs(x) > bound:  # NaN and inf: the loader says "must be finite"
            where = f"component {i}: " if isinstance(value, (list, tuple)) else ""
            return f"{where}magnitude at most {bound:g} {unit}, got {x:g}"
    return None


def check_scenario(top) -> None:
    """The :data:`SCENARIO_LIMITS` and :data:`MAX_EVENTS` of a parsed scenario file (``top``: its
    :class:`~sitl_common.vehicle_config.ConfigSection`), before the scenario is built; raises
    ``ConfigError`` (``FILE: key: reason``)."""
    events = top.raw("events", None)
    if isinstance(events, list) and len(events) > MAX_EVENTS:
        top.fail("events", f"{len(events)} events, at most {MAX_EVENTS}")
    check_table(top, SCENARIO_LIMITS)


def check_table(top, table: dict) -> None:
    """Every (section, key) of ``table`` present in ``top`` within its magnitude; raises
    ``ConfigError`` (``FILE: key: reason``)."""
    for (section, key), (bound, unit) in table.items():
        sec = top
        if section:
            if not isinstance(top.raw(section, None), dict):
                continue  # missing or not a mapping: the loader says so
            sec = top.section(section)
        if not sec.has(key):
            continue
        problem = magnitude_problem(sec.raw(key), bound, unit)
        if problem is not None:
            sec.fail(key, problem)
