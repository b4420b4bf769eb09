"""ORBIT_EXECUTION_STATUS (360) while the vehicle orbits (DO_ORBIT, ``autopilot.vehicle.orbit``):
the signed radius [m] (> 0 clockwise), the centre in MAV_FRAME_GLOBAL (latitude / longitude
[deg * 1e7], altitude AMSL [m]) as PX4 sends it; nothing in the other modes. A telemetry builder
(``telemetry.BUILDERS``)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

MSGID_ORBIT_EXECUTION_STATUS = mavlink2.MAVLINK_MSG_ID_ORBIT_EXECUTION_STATUS
RATE_HZ = 2.0


def orbit_execution_status(e, s) -> tuple:
    """The frames of ORBIT_EXECUTION_STATUS for snapshot ``s`` (empty when not orbiting)."""
    spec = s.orbit
    if spec is None:
        return ()
    c = spec.centre_ned_m
    lat, lon, alt = s.ltp.to_geodetic(float(c[0]), float(c[1]), float(c[2]))
    return (
        e.message(
            mavlink2.MAVLink_orbit_execution_status_message(
                s.time_usec, float(spec.radius_m), mavlink2.MAV_FRAME_GLOBAL, int(round(lat * 1e7)),
                int(round(lon * 1e7)), float(alt),
            )
        ),
    )  # fmt: skip
