"""The simulator's side of the HIL contract (``sitl_common.hil``): one :class:`Measurement` as
the value tuples of ODOMETRY, HIL_SENSOR, HIL_GPS and HIL_STATE_QUATERNION, in the codecs' wire
order.

Pure: the link packs these into frames, the in-process transport passes them (rounded as the
wire rounds them) straight to the autopilot's HIL adapter, so both paths share every conversion.
"""

from __future__ import annotations

import math

from sitl_common.hil import FRAME_LOCAL_NED

_NAN = float("nan")
_G0 = 9.80665
_MILLI_G = 1000.0 / _G0
_UNKNOWN_COVARIANCE = (_NAN,) + (0.0,) * 20  # NaN in the first element: unknown (MAVLink)
_ESTIMATOR_NAIVE = 1  # MAV_ESTIMATOR_TYPE_NAIVE: the truth, no estimator
# ODOMETRY's fields from pose_covariance on: the same every exchange (packed once by the link)
ODOMETRY_REST = (*_UNKNOWN_COVARIANCE, *_UNKNOWN_COVARIANCE, FRAME_LOCAL_NED, FRAME_LOCAL_NED, 0, _ESTIMATOR_NAIVE, 100)


def clip_int(value: float, lo: int, hi: int) -> int:
    """Round and clip into an integer field; NaN (a diverged plant) becomes 0, never an exception."""
    if value != value:
        return 0
    if value >= hi:
        return hi
    if value <= lo:
        return lo
    return int(round(value))


def odometry_head(meas) -> tuple:
    """ODOMETRY up to its twist: time [us], position NED [m], q body -> NED, velocity NED [m/s]
    (child frame LOCAL_NED), body rates FRD [rad/s]."""
    p, v, q, w = meas.position_ned_m, meas.velocity_ned_m_s, meas.q_wxyz, meas.omega_frd_rad_s
    return (meas.time_usec, p[0], p[1], p[2], q[0], q[1], q[2], q[3], v[0], v[1], v[2], w[0], w[1], w[2])


def odometry_values(meas) -> tuple:
    return odometry_head(meas) + ODOMETRY_REST


def sensor_values(meas) -> tuple:
    """HIL_SENSOR: specific force FRD [m/s^2], gyro FRD [rad/s], mag FRD [gauss], pressure [hPa],
    pressure altitude [m], temperature [degC]; fields_updated: the fresh ones
    (``simulator.sensors.suite``: IMU every exchange, compass and barometer at their rates)."""
    a, g, mg = meas.accel_frd_m_s2, meas.gyro_frd_rad_s, meas.mag_frd_gauss
    return (
        meas.time_usec, a[0], a[1], a[2], g[0], g[1], g[2], mg[0], mg[1], mg[2],
        meas.abs_pressure_hpa, 0.0, meas.pressure_alt_m, meas.temperature_c, meas.fields_updated, 0,
    )  # fmt: skip


_DEGE7 = 1e7


def gps_values(time_usec: int, fix) -> tuple:
    """HIL_GPS of a :class:`simulator.sensors.gps.GpsReading`, as PX4's simulator_mavlink reads it:
    lat/lon [degE7], alt AMSL [mm], eph/epv [cm] (1-sigma accuracy, PX4 takes them as metres x
    100), ground speed [cm/s], vn/ve/vd NED [cm/s], course over ground [cdeg, 0..35999], fix type
    (3 = 3D), satellites, id 0, yaw 0 (not available)."""
    vn, ve, vd = fix.vn_m_s, fix.ve_m_s, fix.vd_m_s
    cog = math.degrees(math.atan2(ve, vn)) % 360.0 if (vn == vn and ve == ve) else 0.0
    return (
        time_usec,
        clip_int(fix.lat_deg * _DEGE7, -900000000, 900000000),
        clip_int(fix.lon_deg * _DEGE7, -1800000000, 1800000000),
        clip_int(fix.alt_m * 1000.0, -2147483648, 2147483647),
        clip_int(fix.eph_m * 100.0, 0, 65534), clip_int(fix.epv_m * 100.0, 0, 65534),
        clip_int(math.hypot(vn, ve) * 100.0, 0, 65534),
        clip_int(vn * 100.0, -32768, 32767), clip_int(ve * 100.0, -32768, 32767), clip_int(vd * 100.0, -32768, 32767),
        clip_int(cog * 100.0, 0, 35999),
        fix.fix_type, min(max(int(fix.satellites), 0), 254), 0, 0,
    )  # fmt: skip


def state_quaternion_values(meas) -> tuple:
    """HIL_STATE_QUATERNION for tools: lat/lon [degE7], alt [mm], NED velocity [cm/s], airspeed
    [cm/s], specific force [mG]."""
    q, w, v, a = meas.q_wxyz, meas.omega_frd_rad_s, meas.velocity_ned_m_s, meas.accel_frd_m_s2
    airspeed = clip_int(meas.airspeed_m_s * 100.0, 0, 65535)
    return (
        meas.time_usec, q[0], q[1], q[2], q[3], w[0], w[1], w[2],
        clip_int(meas.lat_deg * 1e7, -900000000, 900000000),
        clip_int(meas.lon_deg * 1e7, -1800000000, 1800000000),
        clip_int(meas.alt_m * 1000.0, -2147483648, 2147483647),
        clip_int(v[0] * 100.0, -32768, 32767), clip_int(v[1] * 100.0, -32768, 32767),
        clip_int(v[2] * 100.0, -32768, 32767),
        airspeed, airspeed,
        clip_int(a[0] * _MILLI_G, -32768, 32767), clip_int(a[1] * _MILLI_G, -32768, 32767),
        clip_int(a[2] * _MILLI_G, -32768, 32767),
    )  # fmt: skip


_UINT16_UNKNOWN, _INT16_MAX = 65535, 32767
BATTERY_FUNCTION_ALL, BATTERY_TYPE_LIPO = 1, 1  # MAV_BATTERY_FUNCTION_ALL, MAV_BATTERY_TYPE_LIPO
CHARGE_STATE_OK, CHARGE_STATE_EMPTY = 1, 4  # MAV_BATTERY_CHARGE_STATE_OK, _EMERGENCY


def battery_status_values(reading) -> tuple:
    """BATTERY_STATUS (battery 0) of a :class:`simulator.physics.battery.BatteryReading`, in
    pymavlink's ``battery_status_encode`` order: each cell's voltage [mV] (cells 1-10, then
    voltages_ext for 11-14), current [cA], charge drawn [mAh], energy drawn [hJ], remaining [%],
    time left at this current [s] (0 = unknown), charge state (OK; EMERGENCY when empty)."""
    n = reading.cells
    cell_mv = clip_int(reading.voltage_v / n * 1000.0, 0, _UINT16_UNKNOWN - 1)
    voltages = [cell_mv] * min(n, 10) + [_UINT16_UNKNOWN] * (10 - min(n, 10))
    ext = [cell_mv] * max(n - 10, 0) + [0] * (4 - max(n - 10, 0))
    i = reading.current_a
    left_s = reading.remaining * reading.capacity_ah * 3600.0 / i if i > 0.1 else 0.0
    state = CHARGE_STATE_EMPTY if reading.remaining <= 0.0 else CHARGE_STATE_OK
    return (
        0, BATTERY_FUNCTION_ALL, BATTERY_TYPE_LIPO, _INT16_MAX, voltages,
        clip_int(i * 100.0, -1, _INT16_MAX), clip_int(reading.consumed_ah * 1000.0, 0, 2**31 - 1),
        clip_int(reading.energy_j / 100.0, 0, 2**31 - 1), clip_int(reading.remaining * 100.0, 0, 100),
        clip_int(left_s, 0, 2**31 - 1), state, ext,
    )  # fmt: skip
