"""The sensor samples the estimator takes, and their validation: HIL_SENSOR's and HIL_GPS's
values (from the network, hostile) -> checked records in the project's frames and units, or
None. Pure; the HIL adapter (``autopilot.mavlink.hil``) calls these once per message.

HIL_SENSOR (``fields_updated`` bits: accel 0-2, gyro 3-5, mag 6-8, abs_pressure 9,
pressure_alt 11): only the quantities whose bits are set are taken; a set quantity that is not
finite or beyond its physical range (:data:`LIMITS`) is dropped (the sample keeps the others).
Without accelerometer and gyroscope there is no sample.

HIL_GPS (PX4's format): lat, lon [degE7], alt [mm] AMSL, eph, epv [cm] (UINT16_MAX: unknown),
vel [cm/s] (UINT16_MAX: no velocity), vn, ve, vd [cm/s] NED, fix_type (>= 3: a 3D fix).
Rejected: latitude beyond +-90 deg, longitude beyond +-180 deg, altitude outside
[-1 km, 50 km], a fix further than :data:`MAX_GPS_RANGE_M` from home (the local tangent plane
would be wrong), a fix_type < 3 (no position: :attr:`GpsSample.fix` False, nothing to fuse).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sitl_common.geodesy import LocalTangentPlane

LIMITS = {"accel": 16 * 9.81, "gyro": 35.0, "mag": 4.0}  # largest |component|: m/s^2, rad/s, gauss
ALT_RANGE_M = (-1000.0, 50000.0)  # the altitudes taken as real [m]
MAX_GPS_RANGE_M = 100_000.0
UNKNOWN_U16 = 65535
FIX_3D = 3

# HIL_SENSOR value positions (sitl_common.hil_codec.FIELDS order)
_ACC, _GYR, _MAG, _PABS, _PALT, _FIELDS = 1, 4, 7, 10, 12, 14


class ImuSample(NamedTuple):
    """One HIL_SENSOR, checked: time [us]; specific force and rate FRD [m/s^2], [rad/s]; the
    field FRD [gauss] or None; pressure altitude AMSL [m] or None."""

    time_usec: int
    accel_frd_m_s2: tuple
    gyro_frd_rad_s: tuple
    mag_frd_gauss: tuple | None
    pressure_alt_m: float | None


class GpsSample(NamedTuple):
    """One HIL_GPS, checked: position and velocity NED of the home tangent plane [m], [m/s]
    (velocity None when not given), eph/epv [m] (None: unknown), 3D fix or not."""

    time_usec: int
    position_ned_m: tuple
    velocity_ned_m_s: tuple | None
    eph_m: float | None
    epv_m: float | None
    fix: bool


def _vec_ok(v: tuple, limit: float) -> bool:
    """Three finite components, each within +-``limit``."""
    a, b, c = v
    return math.isfinite(a + b + c) and abs(a) <= limit and abs(b) <= limit and abs(c) <= limit


def imu_sample(values: tuple) -> ImuSample | None:
    """HIL_SENSOR's codec values -> :class:`ImuSample`, or None (no valid accel and gyro)."""
    fu = values[_FIELDS]
    if fu & 0x3F != 0x3F:
        return None
    acc = values[_ACC : _ACC + 3]
    gyr = values[_GYR : _GYR + 3]
    if not (_vec_ok(acc, LIMITS["accel"]) and _vec_ok(gyr, LIMITS["gyro"])):
        return None
    mag = values[_MAG : _MAG + 3] if fu & 0x1C0 == 0x1C0 else None
    if mag is not None and not (_vec_ok(mag, LIMITS["mag"]) and mag[0] * mag[0] + mag[1] * mag[1] > 1e-8):
        mag = None
    alt = values[_PALT] if fu & 0x800 else None
    lo, hi = ALT_RANGE_M
    if alt is not None and not (lo <= alt <= hi):  # NaN fails
        alt = None
    return ImuSample(values[0], tuple(acc), tuple(gyr), mag, alt)


def gps_sample(msg, ltp: LocalTangentPlane) -> GpsSample | None:
    """A HIL_GPS (pymavlink message or anything with its fields) -> :class:`GpsSample`, or None."""
    try:
        lat, lon, alt = int(msg.lat) * 1e-7, int(msg.lon) * 1e-7, int(msg.alt) * 1e-3
        eph, epv, vel = int(msg.eph), int(msg.epv), int(msg.vel)
        vn, ve, vd = int(msg.vn) * 0.01, int(msg.ve) * 0.01, int(msg.vd) * 0.01
        fix = int(msg.fix_type) >= FIX_3D
        t = int(msg.time_usec)
    except (AttributeError, TypeError, ValueError, OverflowError):
        return None
    lo, hi = ALT_RANGE_M
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and lo <= alt <= hi) or t < 0:
        return None
    n, e, d = ltp.to_ned(lat, lon, alt)
    if not (math.isfinite(n + e + d) and math.hypot(n, e) <= MAX_GPS_RANGE_M):
        return None
    velocity = None if vel == UNKNOWN_U16 else (vn, ve, vd)
    return GpsSample(
        t, (n, e, d), velocity,
        None if eph == UNKNOWN_U16 else eph * 0.01, None if epv == UNKNOWN_U16 else epv * 0.01, fix,
    )  # fmt: skip
