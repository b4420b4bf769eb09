"""The sensors' SIM_* parameters, the two named sets (``ideal``, ``realistic``) and the scenario
keys that map onto them.

Pure: no sockets, no clocks. ``simulator.sim_params`` appends :data:`SENSOR_PARAMS` to its table
(so they are served, scheduled and set like every SIM_* parameter); the scenario key
``sensors:`` (:mod:`simulator.scenario`) becomes values of these parameters.

Every default is ``ideal``: no noise, no bias, no scale error, no lag, GPS on at 10 Hz, so that a
run without a ``sensors:`` key publishes the truth, as before. Noise densities are per sqrt(Hz):
a sample at rate f has the standard deviation density * sqrt(f).

``realistic`` is a small research quadrotor (docs/scenarios.md, "Sensors", has the table with
the sources): a Bosch BMI088 IMU, an MS5611 barometer, an HMC5883L-class compass and a u-blox M8
GPS behind 100 ms of latency.
"""

from __future__ import annotations

import math

from sitl_common.params import ParamSpec

_ONOFF = {0: "off", 1: "on"}
SEED_MAX = 10**7  # below 2^24: REAL32 on the wire holds each such integer exactly

SENSOR_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("SIM_GYR_NOISE", 0.0, 0.0, 1.0, "rad/s/sqrt(Hz)", "Gyroscope white noise density (per axis)."),
    ParamSpec("SIM_GYR_BIAS_RW", 0.0, 0.0, 1.0, "rad/s^2/sqrt(Hz)", "Gyroscope bias random walk (per axis)."),
    ParamSpec("SIM_GYR_SCALE", 0.0, -0.5, 0.5, "", "Gyroscope scale factor error (reading = (1 + s) x rate)."),
    ParamSpec("SIM_ACC_NOISE", 0.0, 0.0, 10.0, "m/s^2/sqrt(Hz)", "Accelerometer white noise density (per axis)."),
    ParamSpec("SIM_ACC_BIAS_RW", 0.0, 0.0, 10.0, "m/s^3/sqrt(Hz)", "Accelerometer bias random walk (per axis)."),
    ParamSpec("SIM_ACC_SCALE", 0.0, -0.5, 0.5, "", "Accelerometer scale factor error (reading = (1 + s) x force)."),
    ParamSpec("SIM_MAG_NOISE", 0.0, 0.0, 1.0, "gauss", "Magnetometer white noise, standard deviation per sample."),
    ParamSpec("SIM_MAG_RATE", 100.0, 1.0, 1000.0, "Hz", "Magnetometer sample rate (HIL_SENSOR mag bits)."),
    ParamSpec("SIM_BARO_NOISE", 0.0, 0.0, 100.0, "m", "Barometer white noise in altitude, per sample."),
    ParamSpec("SIM_BARO_DRIFT", 0.0, -10.0, 10.0, "m/s", "Barometer altitude drift rate (offset = rate x t)."),
    ParamSpec("SIM_BARO_RATE", 50.0, 1.0, 1000.0, "Hz", "Barometer sample rate (HIL_SENSOR baro bits)."),
    ParamSpec("SIM_GPS_ENABLE", 1, 0, 1, "", "GPS on: HIL_GPS at SIM_GPS_RATE.", type="int", values=_ONOFF),
    ParamSpec("SIM_GPS_RATE", 10.0, 0.1, 100.0, "Hz", "GPS fix rate (HIL_GPS per simulated second)."),
    ParamSpec("SIM_GPS_LAG_MS", 0.0, 0.0, 1000.0, "ms", "GPS latency: each fix reports the truth this much older."),
    ParamSpec("SIM_GPS_NOISE_H", 0.0, 0.0, 100.0, "m", "GPS horizontal position noise, std per axis and fix."),
    ParamSpec("SIM_GPS_NOISE_V", 0.0, 0.0, 100.0, "m", "GPS vertical position noise, std per fix."),
    ParamSpec("SIM_GPS_VNOISE", 0.0, 0.0, 10.0, "m/s", "GPS velocity noise, std per axis and fix."),
    ParamSpec("SIM_GPS_NUMSATS", 10, 0, 50, "", "GPS satellites visible (HIL_GPS.satellites_visible).", type="int"),
    ParamSpec(
        "SIM_SENS_SEED",
        0,
        0,
        SEED_MAX,
        "",
        "Seed of the sensors' noise and failures (set later: re-seeded).",
        type="int",
    ),
)
SENSOR_PARAM_NAMES: tuple[str, ...] = tuple(s.name for s in SENSOR_PARAMS)
IDEAL: dict[str, float] = {s.name: s.default for s in SENSOR_PARAMS}

_DEG = math.pi / 180.0
_G0 = 9.80665
# Sources: docs/scenarios.md, "Sensors". Random walks: PX4 SITL's gazebo IMU plugin defaults (a
# datasheet gives none); scale errors: what is left after a calibration (a choice).
REALISTIC: dict[str, float] = {
    **IDEAL,
    "SIM_GYR_NOISE": 0.014 * _DEG,  # BMI088: 0.014 deg/s/sqrt(Hz)
    "SIM_GYR_BIAS_RW": 3.8785e-5,  # PX4 gazebo_imu_plugin gyroscopeRandomWalk
    "SIM_GYR_SCALE": 0.005,
    "SIM_ACC_NOISE": 175e-6 * _G0,  # BMI088: 175 ug/sqrt(Hz)
    "SIM_ACC_BIAS_RW": 6.0e-3,  # PX4 gazebo_imu_plugin accelerometerRandomWalk
    "SIM_ACC_SCALE": 0.005,
    "SIM_MAG_NOISE": 0.002,  # HMC5883L: noise floor 2 milli-gauss
    "SIM_BARO_NOISE": 0.1,  # MS5611: 0.012 mbar RMS at OSR 4096, ~0.1 m
    "SIM_GPS_LAG_MS": 100.0,  # u-blox M8 navigation latency; ArduPilot SIM_GPS_LAG_MS default
    "SIM_GPS_NOISE_H": 0.5,  # the white part of u-blox M8's 2.0 m CEP (the slow bias is not modelled)
    "SIM_GPS_NOISE_V": 1.0,
    "SIM_GPS_VNOISE": 0.05,  # u-blox M8: velocity accuracy 0.05 m/s
}
PRESETS: dict[str, dict[str, float]] = {"ideal": IDEAL, "realistic": REALISTIC}

# scenario key of `sensors: {...}` -> SIM_* parameter (docs/scenarios.md renders this table)
SCENARIO_KEYS: dict[str, str] = {
    "gyro_noise": "SIM_GYR_NOISE",
    "gyro_bias_rw": "SIM_GYR_BIAS_RW",
    "gyro_scale": "SIM_GYR_SCALE",
    "accel_noise": "SIM_ACC_NOISE",
    "accel_bias_rw": "SIM_ACC_BIAS_RW",
    "accel_scale": "SIM_ACC_SCALE",
    "mag_noise": "SIM_MAG_NOISE",
    "mag_rate_hz": "SIM_MAG_RATE",
    "baro_noise_m": "SIM_BARO_NOISE",
    "baro_drift_m_s": "SIM_BARO_DRIFT",
    "baro_rate_hz": "SIM_BARO_RATE",
    "gps": "SIM_GPS_ENABLE",
    "gps_rate_hz": "SIM_GPS_RATE",
    "gps_lag_ms": "SIM_GPS_LAG_MS",
    "gps_noise_m": "SIM_GPS_NOISE_H",
    "gps_noise_v_m": "SIM_GPS_NOISE_V",
    "gps_vel_noise_m_s": "SIM_GPS_VNOISE",
    "gps_sats": "SIM_GPS_NUMSATS",
    "seed": "SIM_SENS_SEED",
}
if set(SCENARIO_KEYS.values()) != set(SENSOR_PARAM_NAMES):  # every parameter has its key
    raise ImportError("simulator.sensors.params: SCENARIO_KEYS and SENSOR_PARAMS differ")
