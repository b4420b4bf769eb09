"""Sensor failure codes (PX4's MAV_CMD_INJECT_FAILURE numbering) and what each does here.

Pure. ``param1`` unit: GYRO 0, ACCEL 1, MAG 2, BARO 3, GPS 4 (the other FAILURE_UNIT_* codes are
not sensors of this simulator); ``param2`` type; ``param3`` instance: 0 = all, else 1-based, and
each sensor has one instance here. One failure per sensor at a time: a new one replaces it, OK
clears it. Every type is implemented for every sensor (:mod:`simulator.sensors.channel` applies
them):

============  ==================================================================================
OK 0          clears the sensor's failure
OFF 1         no fresh sample: HIL_SENSOR's fields_updated bits of the sensor stay clear (the
              fields hold the last reading), no HIL_GPS at all
STUCK 2       the last reading is repeated, reported fresh at the sensor's rate
GARBAGE 3     uniform random readings over the sensor's range, reported fresh (finite)
WRONG 4       a plausible but wrong reading: gyro +0.1 rad/s and accel +1 m/s^2 on each axis,
              compass turned 180 deg about z, baro 10 m high, GPS 20 m north
SLOW 5        the sensor's rate divided by :data:`SLOW_FACTOR` (10)
DELAYED 6     :data:`DELAYED_S` more latency (0.1 s; GPS 0.5 s on top of SIM_GPS_LAG_MS)
INTERMITTENT  each sample dropped (not fresh, no HIL_GPS) with probability
7             :data:`INTERMITTENT_DROP` (0.5), from the seeded failure generator
============  ==================================================================================
"""

from __future__ import annotations

UNIT_GYRO, UNIT_ACCEL, UNIT_MAG, UNIT_BARO, UNIT_GPS = 0, 1, 2, 3, 4
UNIT_NAMES = {UNIT_GYRO: "gyro", UNIT_ACCEL: "accel", UNIT_MAG: "mag", UNIT_BARO: "baro", UNIT_GPS: "gps"}
OK, OFF, STUCK, GARBAGE, WRONG, SLOW, DELAYED, INTERMITTENT = range(8)
TYPE_NAMES = {
    OK: "ok",
    OFF: "off",
    STUCK: "stuck",
    GARBAGE: "garbage",
    WRONG: "wrong",
    SLOW: "slow",
    DELAYED: "delayed",
    INTERMITTENT: "intermittent",
}
SLOW_FACTOR = 10
DELAYED_S = {UNIT_GYRO: 0.1, UNIT_ACCEL: 0.1, UNIT_MAG: 0.1, UNIT_BARO: 0.1, UNIT_GPS: 0.5}
INTERMITTENT_DROP = 0.5


def _code(value, what: str) -> int | str:
    """An integer code of a command parameter, or the reason it is not one."""
    try:
        f = float(value)
    except (TypeError, ValueError):
        return f"{what} {value!r} is not a number"
    if not (f == f and abs(f) < 2**31 and f == int(f)):
        return f"{what} {value!r} is not an integer"
    return int(f)


def check(unit, failure_type, instance) -> tuple[int, int] | str:
    """(unit, type) of a valid injection, or a short reason why it is not one here."""
    u, t, i = _code(unit, "unit"), _code(failure_type, "failure type"), _code(instance, "instance")
    if isinstance(u, str):
        return u
    if isinstance(t, str):
        return t
    if isinstance(i, str):
        return i
    if u not in UNIT_NAMES:
        return f"unit {u} is not a simulated sensor (gyro 0, accel 1, mag 2, baro 3, gps 4)"
    if t not in TYPE_NAMES:
        return f"failure type {t} unknown (ok 0 .. intermittent 7)"
    if i < 0 or i > 1:
        return f"{UNIT_NAMES[u]} instance {i}: this simulator has one (0 = all, 1)"
    return u, t


def describe(unit: int, failure_type: int) -> str:
    """'gps off', 'baro stuck', ... (for STATUSTEXT and reports)."""
    return f"{UNIT_NAMES.get(unit, unit)} {TYPE_NAMES.get(failure_type, failure_type)}"
