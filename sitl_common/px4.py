"""The PX4 interface conventions this project follows on every MAVLink link.

Ground stations (QGroundControl, MAVProxy, MAVSDK) decode an autopilot that reports
``MAV_AUTOPILOT_PX4`` in PX4's layout, so the autopilot speaks it and ``sitl-gcs`` reads it:

- custom_mode: main mode in bits 16-23, sub mode in bits 24-31 (``px4_custom_mode.h``);
- integer parameters travel bytewise: the int32's four bytes reinterpreted as the float32
  ``param_value`` (``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE``);
- MAV_CMD_COMPONENT_ARM_DISARM param2 = 21196 forces (dis)arming.
"""

from __future__ import annotations

import struct

PX4_MAIN_MANUAL, PX4_MAIN_ALTCTL, PX4_MAIN_POSCTL, PX4_MAIN_AUTO = 1, 2, 3, 4
PX4_MAIN_ACRO, PX4_MAIN_OFFBOARD, PX4_MAIN_STABILIZED = 5, 6, 7
PX4_SUB_AUTO_TAKEOFF, PX4_SUB_AUTO_LOITER, PX4_SUB_AUTO_MISSION = 2, 3, 4
PX4_SUB_AUTO_RTL, PX4_SUB_AUTO_LAND = 5, 6
PX4_SUB_POSCTL_ORBIT = 1
FORCE_ARM_MAGIC = 21196

MODE_NAMES = {
    (PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER): "HOLD",
    (PX4_MAIN_AUTO, PX4_SUB_AUTO_TAKEOFF): "TAKEOFF",
    (PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND): "LAND",
    (PX4_MAIN_AUTO, PX4_SUB_AUTO_RTL): "RTL",
    (PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION): "MISSION",
    (PX4_MAIN_OFFBOARD, 0): "OFFBOARD",
    (PX4_MAIN_MANUAL, 0): "MANUAL",
    (PX4_MAIN_ALTCTL, 0): "ALTCTL",
    (PX4_MAIN_POSCTL, 0): "POSCTL",
    (PX4_MAIN_POSCTL, PX4_SUB_POSCTL_ORBIT): "ORBIT",
    (PX4_MAIN_ACRO, 0): "ACRO",
    (PX4_MAIN_STABILIZED, 0): "STABILIZED",
}


def custom_mode(main: int, sub: int = 0) -> int:
    """PX4's custom_mode of a (main, sub) mode."""
    return (int(main) & 0xFF) << 16 | (int(sub) & 0xFF) << 24


def main_sub(custom: int) -> tuple[int, int]:
    """(main, sub) of a PX4 custom_mode."""
    return (int(custom) >> 16) & 0xFF, (int(custom) >> 24) & 0xFF


def mode_name(custom: int) -> str:
    """The PX4 name of a custom_mode ('HOLD', 'OFFBOARD', ...), else 'main.sub'."""
    main, sub = main_sub(custom)
    return MODE_NAMES.get((main, sub), MODE_NAMES.get((main, 0), f"{main}.{sub}"))


HOLD_MODE = custom_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LOITER)  # 50593792
TAKEOFF_MODE = custom_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_TAKEOFF)  # 33816576
LAND_MODE = custom_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_LAND)  # 100925440
OFFBOARD_MODE = custom_mode(PX4_MAIN_OFFBOARD)  # 393216
RTL_MODE = custom_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_RTL)  # 84148224
POSCTL_MODE = custom_mode(PX4_MAIN_POSCTL)  # 196608
MISSION_MODE = custom_mode(PX4_MAIN_AUTO, PX4_SUB_AUTO_MISSION)  # 67371008
ORBIT_MODE = custom_mode(PX4_MAIN_POSCTL, PX4_SUB_POSCTL_ORBIT)  # 16973824

# MAV_PARAM_TYPE_* integer types and their struct codes (bytewise encoding)
_INT_PARAM_FORMATS = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}
PARAM_TYPE_INT32, PARAM_TYPE_REAL32 = 6, 9


def is_int_param_type(param_type: int) -> bool:
    """MAV_PARAM_TYPE_* of an integer (sent bytewise)."""
    return int(param_type) in _INT_PARAM_FORMATS


def encode_param_value(value, is_int: bool) -> float:
    """PARAM_VALUE / PARAM_SET ``param_value``: the float itself, or an int32's bytes as a float."""
    if is_int:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def decode_param_value(raw: float, param_type: int) -> float:
    """The number a ``param_value`` of ``param_type`` stands for (bytewise for integer types)."""
    fmt = _INT_PARAM_FORMATS.get(int(param_type))
    if fmt is None:
        return float(raw)
    return float(struct.unpack(fmt, struct.pack("<f", raw)[: struct.calcsize(fmt)])[0])


def param_set_candidates(raw: float, param_type: int) -> list:
    """Values a PARAM_SET may mean, most likely first: bytewise for integer types (PX4), then the
    float itself (clients that send an integer parameter as a plain float)."""
    out = []
    fmt = _INT_PARAM_FORMATS.get(int(param_type))
    if fmt is not None:
        out.append(struct.unpack(fmt, struct.pack("<f", raw)[: struct.calcsize(fmt)])[0])
    out.append(raw)
    return out
