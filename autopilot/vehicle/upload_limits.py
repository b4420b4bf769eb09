"""How far an uploaded trajectory may move: the speed and acceleration implied between
consecutive upload samples. Pure: no sockets, no clocks.

An upload is flown as given (eq. 9 searches it for the nearest point and feeds its velocity
forward), so a sample no vehicle of this kind could follow (a teleport such as 10 km in 1 ms, a
corrupted position, a mis-stamped time) is refused with the reason instead of being flown.

Implied motion comes from the positions and the stamps only (velocity and acceleration fields
are optional in an upload): for samples i-1, i, i+1 at times t [s] and positions p [m],

- speed of a segment: ``|p_i - p_{i-1}| / (t_i - t_{i-1})`` [m/s];
- acceleration at a sample: ``|v_{i,i+1} - v_{i-1,i}| / ((t_{i+1} - t_{i-1}) / 2)`` [m/s^2],
  the three-point second difference (exact for a parabola);

each compared with ``COM_OF_UPL_V`` / ``COM_OF_UPL_A`` plus what the float32 rounding of the
positions in SET_POSITION_TARGET_LOCAL_NED can produce by itself (a half unit in the last place
per component: at 1 ms spacing 2 m from the origin that is ~4e-4 m/s and ~1 m/s^2; 8 km from
the origin ~2 m/s and ~3000 m/s^2, so far out the acceleration is checked only for spacings of
tens of ms and more). The velocity and acceleration fields of upload samples are held to the same
limits.

Why parameters and not the rotor thrust: a tether (the paper's case 2 carries 55 m/s^2 at
10.5 m/s on r = 2 m) or the ideal actuator carries loads the rotors cannot, and such flights are
this project's business. The defaults (50 m/s, 200 m/s^2) let the paper's 10.5 m/s on a 1 m
radius (110 m/s^2) and every scenario in config/scenarios pass, and refuse what is physically
meaningless; a user may tighten them to the vehicle at hand (the paper's quadrotor has a
thrust/weight ratio of ~4.1: ~30 m/s^2 beyond gravity without help).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from sitl_common.params import ParamSpec, read_param

MAX_UPLOAD_SPEED_M_S = 100.0  # the setpoint velocity limit (autopilot.vehicle.offboard)
MAX_UPLOAD_ACCEL_M_S2 = 200.0  # the setpoint acceleration limit

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "COM_OF_UPL_V",
        50.0,
        1.0,
        MAX_UPLOAD_SPEED_M_S,
        "m/s",
        "Offboard upload: largest speed implied between consecutive samples (and in their velocity "
        "fields); a sample beyond it is refused.",
    ),
    ParamSpec(
        "COM_OF_UPL_A",
        200.0,
        1.0,
        MAX_UPLOAD_ACCEL_M_S2,
        "m/s^2",
        "Offboard upload: largest acceleration implied by three consecutive samples (and in their "
        "acceleration fields); a sample beyond it is refused.",
    ),
)
_SPECS = {s.name: s for s in PARAMS}
_F32_HALF_ULP = 2.0**-24  # relative rounding of a float32 (round to nearest)
_ROUNDING = 2.0 * math.sqrt(3.0) * _F32_HALF_ULP  # a difference of two rounded 3-vectors, relative


def limits(params: Mapping[str, float] | None) -> tuple[float, float]:
    """(speed [m/s], acceleration [m/s^2]) limits from ``params`` (defaults when None)."""
    p = {} if params is None else params
    return float(read_param(_SPECS["COM_OF_UPL_V"], p)), float(read_param(_SPECS["COM_OF_UPL_A"], p))


def _rounding_m(*positions) -> float:
    """Bound [m] of the float32 rounding error of a difference of these positions."""
    return _ROUNDING * max(float(np.max(np.abs(p))) for p in positions)


def check_fields(velocity_ned_m_s, acceleration_ned_m_s2, speed_max: float, accel_max: float, what: str) -> None:
    """Velocity [m/s] / acceleration [m/s^2] fields, one sample's (3,) or an upload's (n, 3)
    (None = not given), against the limits; ValueError with the reason (and the sample index)."""
    for label, arr, limit, name, unit in (
        ("velocity", velocity_ned_m_s, speed_max, "COM_OF_UPL_V", "m/s"),
        ("acceleration", acceleration_ned_m_s2, accel_max, "COM_OF_UPL_A", "m/s^2"),
    ):
        if arr is None:
            continue
        arr = np.asarray(arr, dtype=float)
        norms = np.linalg.norm(np.atleast_2d(arr), axis=1)
        over = np.flatnonzero(norms > limit)
        if over.size:
            i = int(over[0])
            at = f" of sample {i}" if arr.ndim == 2 else ""
            raise ValueError(f"{what}: {label} field{at} {norms[i]:.4g} {unit} above {name} = {limit:g} {unit}")


def check_next(t_s: np.ndarray, position_ned_m: np.ndarray, t_new_s: float, p_new, speed_max: float,
               accel_max: float) -> None:  # fmt: skip
    """A new sample (``t_new_s`` [s] > the last of ``t_s``, ``p_new`` [m]) after the upload's
    samples so far (``t_s``, ``position_ned_m``: the filled arrays, at least one); ValueError
    with the reason when the implied speed or acceleration is beyond the limits."""
    n = len(t_s)
    t1, p1 = float(t_s[n - 1]), position_ned_m[n - 1]
    p2 = np.asarray(p_new, dtype=float)
    h2 = t_new_s - t1
    v2 = (p2 - p1) / h2
    tol2 = _rounding_m(p1, p2) / h2
    speed = float(np.linalg.norm(v2))
    if speed > speed_max + tol2:
        raise ValueError(
            f"upload: {np.linalg.norm(p2 - p1):.4g} m in {h2 * 1e3:.4g} ms after the last sample implies "
            f"{speed:.4g} m/s, above COM_OF_UPL_V = {speed_max:g} m/s"
        )
    if n < 2:
        return
    t0, p0 = float(t_s[n - 2]), position_ned_m[n - 2]
    h1 = t1 - t0
    v1 = (p1 - p0) / h1
    tol1 = _rounding_m(p0, p1) / h1
    half = 0.5 * (h1 + h2)
    accel = float(np.linalg.norm(v2 - v1)) / half
    if accel > accel_max + (tol1 + tol2) / half:
        raise ValueError(
            f"upload: the sample at {t_new_s * 1e3:.0f} ms implies {accel:.4g} m/s^2 at the previous one, "
            f"above COM_OF_UPL_A = {accel_max:g} m/s^2"
        )


def check_all(t_s: np.ndarray, position_ned_m: np.ndarray, speed_max: float, accel_max: float) -> None:
    """:func:`check_next` over a whole upload at once (strictly increasing ``t_s`` [s], (n, 3)
    positions [m]); ValueError naming the first offending sample."""
    n = len(t_s)
    if n < 2:
        return
    h = np.diff(t_s)
    dp = np.diff(position_ned_m, axis=0)
    v = dp / h[:, None]
    big = np.max(np.abs(position_ned_m), axis=1)
    tol = _ROUNDING * np.maximum(big[:-1], big[1:]) / h
    speed = np.linalg.norm(v, axis=1)
    bad = np.flatnonzero(speed > speed_max + tol)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"upload: samples {i} and {i + 1} ({h[i] * 1e3:.4g} ms apart) imply {speed[i]:.4g} m/s, "
            f"above COM_OF_UPL_V = {speed_max:g} m/s"
        )
    if n < 3:
        return
    half = 0.5 * (h[:-1] + h[1:])
    accel = np.linalg.norm(np.diff(v, axis=0), axis=1) / half
    bad = np.flatnonzero(accel > accel_max + (tol[:-1] + tol[1:]) / half)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(
            f"upload: samples {i - 1}..{i + 1} imply {accel[i - 1]:.4g} m/s^2 at sample {i}, "
            f"above COM_OF_UPL_A = {accel_max:g} m/s^2"
        )


def sample_problem(upload, t_new_s: float, sample, params: Mapping[str, float] | None) -> str | None:
    """Why one new sample at ``t_new_s`` [s] (``position_ned_m``, ``velocity_ned_m_s``,
    ``acceleration_ned_m_s2``; None = not given) cannot follow ``upload`` (a Trajectory, or None
    for the first sample) under ``params``' limits, or None when it can."""
    v_max, a_max = limits(params)
    try:
        check_fields(sample.velocity_ned_m_s, sample.acceleration_ned_m_s2, v_max, a_max, "upload")
        if upload is not None:
            check_next(upload.t_s, upload.position_ned_m, t_new_s, sample.position_ned_m, v_max, a_max)
    except ValueError as exc:
        return str(exc)
    return None


def batch_problem(t_s, position_ned_m, velocity_ned_m_s, acceleration_ned_m_s2,
                  params: Mapping[str, float] | None) -> str | None:  # fmt: skip
    """:func:`sample_problem` for a whole upload at once (arrays (n,), (n, 3))."""
    v_max, a_max = limits(params)
    try:
        check_fields(velocity_ned_m_s, acceleration_ned_m_s2, v_max, a_max, "upload")
        check_all(t_s, position_ned_m, v_max, a_max)
    except ValueError as exc:
        return str(exc)
    return None
