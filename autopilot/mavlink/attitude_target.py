"""SET_ATTITUDE_TARGET (82) -> the vehicle's
:class:`~autopilot.vehicle.attitude_offboard.AttitudeSetpoint`: the MAVLink side of attitude and
rate offboard, as :mod:`autopilot.mavlink.position_target` is of position offboard. The vehicle
layer never sees a type_mask.

What is accepted (PX4's mavlink_receiver takes the same two kinds; type_mask bit set = field
ignored: 1, 2, 4 roll/pitch/yaw rate, 32 thrust_body set, 64 throttle ignored, 128 attitude
ignored):

* **attitude + thrust**: bit 128 clear. ``q`` (w, x, y, z, body FRD -> NED) must be finite and of
  unit norm within :data:`QUAT_NORM_TOL` (it is then normalised). Body rates are not used (PX4 flies
  the quaternion; MAVSDK's ``set_attitude`` sends mask 7). Mask 0 (attitude and rates given) is
  accepted the same way.
* **body rates + thrust**: bit 128 set and all three rate bits clear (MAVSDK's
  ``set_attitude_rate`` sends mask 128); each rate finite and within
  :data:`~autopilot.vehicle.attitude_offboard.MAX_RATE_RAD_S`.
* the thrust: ``thrust`` in [0, 1] (normalised, PX4's collective thrust), or with bit 32 the
  ``thrust_body`` vector, of which a multicopter flies only -z: x and y must be (nearly) zero and
  -thrust_body[2] in [0, 1].

Refused with the reason (:class:`AttitudeError`; nothing changes): unknown bits (8, 16, >= 256),
throttle ignored (bit 64: nothing to lift with), rates partly ignored without an attitude,
attitude and all rates ignored, non-finite or out-of-range values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.vehicle.attitude_offboard import MAX_RATE_RAD_S, AttitudeSetpoint

# type_mask bits (MAVLink ATTITUDE_TARGET_TYPEMASK): set = ignore the field
IGNORE_ROLL_RATE = mavlink2.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
IGNORE_PITCH_RATE = mavlink2.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
IGNORE_YAW_RATE = mavlink2.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
THRUST_BODY_SET = 32  # ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET: newer than pymavlink 2.4.50's dialect
IGNORE_THROTTLE = mavlink2.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
IGNORE_ATTITUDE = mavlink2.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
_RATE_BITS = IGNORE_ROLL_RATE | IGNORE_PITCH_RATE | IGNORE_YAW_RATE
_KNOWN_BITS = _RATE_BITS | THRUST_BODY_SET | IGNORE_THROTTLE | IGNORE_ATTITUDE
QUAT_NORM_TOL = 1e-3  # |q| within this of 1 (ArduPilot's is_unit_length is as strict)
THRUST_BODY_XY_TOL = 1e-3  # a multicopter flies only the z component of thrust_body


class AttitudeError(ValueError):
    """A SET_ATTITUDE_TARGET was refused; nothing changed. The message is the reason."""


@dataclass(frozen=True)
class AttitudeFields:
    """One SET_ATTITUDE_TARGET as received (units of the message)."""

    type_mask: int
    q: tuple = (1.0, 0.0, 0.0, 0.0)
    body_roll_rate: float = 0.0
    body_pitch_rate: float = 0.0
    body_yaw_rate: float = 0.0
    thrust: float = 0.0
    thrust_body: tuple = (0.0, 0.0, 0.0)

    @classmethod
    def of(cls, msg) -> AttitudeFields:
        """The fields of a pymavlink SET_ATTITUDE_TARGET (thrust_body: a MAVLink 2 extension)."""
        return cls(
            msg.type_mask, tuple(msg.q), msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate, msg.thrust,
            tuple(getattr(msg, "thrust_body", (0.0, 0.0, 0.0))),
        )  # fmt: skip


def _finite(values, what: str) -> np.ndarray:
    a = np.array([float(v) for v in values])
    if not np.all(np.isfinite(a)):
        raise AttitudeError(f"attitude target: {what} is not finite")
    return a


def _thrust(f: AttitudeFields) -> float:
    if f.type_mask & THRUST_BODY_SET:
        tb = _finite(f.thrust_body, "thrust_body")
        if abs(tb[0]) > THRUST_BODY_XY_TOL or abs(tb[1]) > THRUST_BODY_XY_TOL:
            raise AttitudeError(
                f"attitude target: thrust_body {np.round(tb, 3).tolist()} has x/y: a quadrotor flies z only"
            )
        t = -float(tb[2])
    else:
        t = float(_finite([f.thrust], "thrust")[0])
    if not 0.0 <= t <= 1.0:
        raise AttitudeError(f"attitude target: thrust {t:g} outside [0, 1]")
    return t


def decode_attitude_target(f: AttitudeFields) -> AttitudeSetpoint:
    """Validate one SET_ATTITUDE_TARGET (module docstring); raises :class:`AttitudeError`."""
    mask = int(f.type_mask)
    if mask & ~_KNOWN_BITS:
        raise AttitudeError(f"attitude target: type_mask {mask} has unknown bits (8, 16 or above 128)")
    if mask & IGNORE_THROTTLE:
        raise AttitudeError(f"attitude target: type_mask {mask} ignores the thrust; PX4 needs one")
    thrust = _thrust(f)
    if not mask & IGNORE_ATTITUDE:
        q = _finite(f.q, "quaternion")
        n = float(np.linalg.norm(q))
        if abs(n - 1.0) > QUAT_NORM_TOL:
            raise AttitudeError(f"attitude target: quaternion norm {n:.4f} is not 1")
        return AttitudeSetpoint(q / n, None, thrust)
    if mask & _RATE_BITS:
        raise AttitudeError(
            f"attitude target: type_mask {mask} ignores the attitude and some body rates: give all three rates"
        )
    w = _finite((f.body_roll_rate, f.body_pitch_rate, f.body_yaw_rate), "body rate")
    if float(np.max(np.abs(w))) > MAX_RATE_RAD_S:
        raise AttitudeError(f"attitude target: body rate {np.round(w, 3).tolist()} exceeds {MAX_RATE_RAD_S:g} rad/s")
    return AttitudeSetpoint(None, w, thrust)
