"""SET_POSITION_TARGET_LOCAL_NED -> the vehicle's :class:`~autopilot.vehicle.offboard.Setpoint`
(LOCAL NED): the MAVLink side of offboard control. The vehicle layer
(:mod:`autopilot.vehicle.offboard`) never sees a type_mask or a MAV_FRAME.

MAVLink semantics (type_mask bit set = field ignored; frames LOCAL_NED 1, LOCAL_OFFSET_NED 7,
BODY_NED 8, BODY_OFFSET_NED 9; combinations pos, vel, acc, pos+vel, pos+vel+acc as PX4; bit 512
(force) is accepted when the acceleration fields are ignored, as ArduPilot does, so that the
position-only mask 0b0000111111111000 = 4088 of dronekit and ArduPilot tutorials works). Body
frames are PX4's heading frame: vectors rotated by the vehicle's current yaw only (not roll and
pitch); BODY_NED positions are absolute like LOCAL_NED, BODY_OFFSET_NED positions are offsets
from the vehicle. ``yaw`` is always absolute [rad]; ``yaw_rate`` [rad/s] turns the yaw along the
live path (ignored in uploads, whose yaw is per sample). A setpoint in any frame but LOCAL_NED
is marked ``vehicle_relative`` (it depends on the vehicle's pose at arrival): live only.

Any rejection raises :class:`~autopilot.vehicle.offboard.SetpointError` with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.vehicle.offboard import (
    MAX_ACCEL_M_S2,
    MAX_POSITION_M,
    MAX_VELOCITY_M_S,
    MAX_YAW_RATE_RAD_S,
    Setpoint,
    SetpointError,
)

# type_mask bits (MAVLink POSITION_TARGET_TYPEMASK): set = ignore the field.
IGNORE_X = mavlink2.POSITION_TARGET_TYPEMASK_X_IGNORE
IGNORE_Y = mavlink2.POSITION_TARGET_TYPEMASK_Y_IGNORE
IGNORE_Z = mavlink2.POSITION_TARGET_TYPEMASK_Z_IGNORE
IGNORE_VX = mavlink2.POSITION_TARGET_TYPEMASK_VX_IGNORE
IGNORE_VY = mavlink2.POSITION_TARGET_TYPEMASK_VY_IGNORE
IGNORE_VZ = mavlink2.POSITION_TARGET_TYPEMASK_VZ_IGNORE
IGNORE_AX = mavlink2.POSITION_TARGET_TYPEMASK_AX_IGNORE
IGNORE_AY = mavlink2.POSITION_TARGET_TYPEMASK_AY_IGNORE
IGNORE_AZ = mavlink2.POSITION_TARGET_TYPEMASK_AZ_IGNORE
FORCE_SET = mavlink2.POSITION_TARGET_TYPEMASK_FORCE_SET
IGNORE_YAW = mavlink2.POSITION_TARGET_TYPEMASK_YAW_IGNORE
IGNORE_YAW_RATE = mavlink2.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
_POS_BITS = IGNORE_X | IGNORE_Y | IGNORE_Z
_VEL_BITS = IGNORE_VX | IGNORE_VY | IGNORE_VZ
_ACC_BITS = IGNORE_AX | IGNORE_AY | IGNORE_AZ
_KNOWN_BITS = 0x0FFF

FRAME_LOCAL_NED = mavlink2.MAV_FRAME_LOCAL_NED
FRAME_LOCAL_OFFSET_NED = mavlink2.MAV_FRAME_LOCAL_OFFSET_NED
FRAME_BODY_NED = mavlink2.MAV_FRAME_BODY_NED
FRAME_BODY_OFFSET_NED = mavlink2.MAV_FRAME_BODY_OFFSET_NED
FRAME_NAMES = {
    FRAME_LOCAL_NED: "LOCAL_NED",
    FRAME_LOCAL_OFFSET_NED: "LOCAL_OFFSET_NED",
    FRAME_BODY_NED: "BODY_NED",
    FRAME_BODY_OFFSET_NED: "BODY_OFFSET_NED",
}


@dataclass(frozen=True)
class SetpointFields:
    """The fields of one SET_POSITION_TARGET_LOCAL_NED as received (units of the message)."""

    time_boot_ms: int
    coordinate_frame: int
    type_mask: int
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    afx: float = 0.0
    afy: float = 0.0
    afz: float = 0.0
    yaw: float = 0.0
    yaw_rate: float = 0.0

    @classmethod
    def of(cls, msg) -> SetpointFields:
        """The fields of a pymavlink SET_POSITION_TARGET_LOCAL_NED."""
        return cls(
            msg.time_boot_ms, msg.coordinate_frame, msg.type_mask, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz,
            msg.afx, msg.afy, msg.afz, msg.yaw, msg.yaw_rate,
        )  # fmt: skip


def _group(mask: int, bits: int, name: str) -> bool:
    """True when the field group is used; partial groups are rejected."""
    ignored = mask & bits
    if ignored == bits:
        return False
    if ignored:
        raise SetpointError(f"setpoint: type_mask {mask} ignores only part of the {name} fields")
    return True


def _vector(fields: SetpointFields, names: tuple[str, str, str], label: str, limit: float) -> np.ndarray:
    v = np.array([float(getattr(fields, n)) for n in names])
    if not np.all(np.isfinite(v)):
        raise SetpointError(f"setpoint: {label} is not finite")
    if float(np.max(np.abs(v))) > limit:
        raise SetpointError(f"setpoint: {label} {np.round(v, 3).tolist()} exceeds {limit:g}")
    return v


def _rotate_yaw(v: np.ndarray, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def decode_setpoint(
    fields: SetpointFields, position_ned_m: np.ndarray | None = None, yaw_rad: float | None = None
) -> Setpoint:
    """Validate ``fields`` and express them in LOCAL NED.

    ``position_ned_m`` [m] and ``yaw_rad`` [rad] are the vehicle's, needed by the offset and body
    frames (None when unknown: those frames are then rejected). Raises :class:`SetpointError`.
    """
    mask = int(fields.type_mask)
    frame = int(fields.coordinate_frame)
    if frame not in FRAME_NAMES:
        raise SetpointError(f"setpoint: coordinate_frame {frame} unsupported (use 1, 7, 8 or 9)")
    if mask & ~_KNOWN_BITS:
        raise SetpointError(f"setpoint: type_mask {mask} has unknown bits")
    use_p = _group(mask, _POS_BITS, "position")
    use_v = _group(mask, _VEL_BITS, "velocity")
    use_a = _group(mask, _ACC_BITS, "acceleration")
    if mask & FORCE_SET and use_a:
        raise SetpointError("setpoint: force setpoints (type_mask bit 512 with accelerations used) unsupported")
    if (use_p, use_v, use_a) not in (
        (True, False, False),
        (False, True, False),
        (False, False, True),
        (True, True, False),
        (True, True, True),
    ):
        raise SetpointError(
            f"setpoint: type_mask {mask} combination unsupported (use pos, vel, acc, pos+vel or pos+vel+acc)"
        )
    p = _vector(fields, ("x", "y", "z"), "position", MAX_POSITION_M) if use_p else None
    v = _vector(fields, ("vx", "vy", "vz"), "velocity", MAX_VELOCITY_M_S) if use_v else None
    a = _vector(fields, ("afx", "afy", "afz"), "acceleration", MAX_ACCEL_M_S2) if use_a else None
    yaw = None
    if not mask & IGNORE_YAW:
        yaw = float(fields.yaw)
        if not math.isfinite(yaw):
            raise SetpointError("setpoint: yaw is not finite")
    yaw_rate = None
    if not mask & IGNORE_YAW_RATE:
        yaw_rate = float(fields.yaw_rate)
        if not math.isfinite(yaw_rate) or abs(yaw_rate) > MAX_YAW_RATE_RAD_S:
            raise SetpointError(
                f"setpoint: yaw_rate {fields.yaw_rate} not finite or above {MAX_YAW_RATE_RAD_S:g} rad/s"
            )
    if frame != FRAME_LOCAL_NED:
        if position_ned_m is None or yaw_rad is None:
            raise SetpointError(f"setpoint: frame {FRAME_NAMES[frame]} needs the vehicle state, none yet")
        here = np.asarray(position_ned_m, dtype=float)
        if frame in (FRAME_BODY_NED, FRAME_BODY_OFFSET_NED):
            v = None if v is None else _rotate_yaw(v, yaw_rad)
            a = None if a is None else _rotate_yaw(a, yaw_rad)
        if p is not None:
            if frame == FRAME_LOCAL_OFFSET_NED:
                p = here + p
            elif frame == FRAME_BODY_OFFSET_NED:
                p = here + _rotate_yaw(p, yaw_rad)
            if float(np.max(np.abs(p))) > MAX_POSITION_M:
                raise SetpointError(f"setpoint: position {np.round(p, 3).tolist()} exceeds {MAX_POSITION_M:g}")
    return Setpoint(p, v, a, yaw, yaw_rate, int(fields.time_boot_ms), vehicle_relative=frame != FRAME_LOCAL_NED)
