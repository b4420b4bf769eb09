"""The version and modes services QGroundControl asks for on connecting: PROTOCOL_VERSION, and the
standard modes protocol of PX4 1.15 (AVAILABLE_MODES, CURRENT_MODE, AVAILABLE_MODES_MONITOR,
MAV_CMD_DO_SET_STANDARD_MODE).

- PROTOCOL_VERSION (300), for MAV_CMD_REQUEST_PROTOCOL_VERSION (519) or REQUEST_MESSAGE 300:
  MAVLink 2 only (version = max = 200, min = 100 as PX4 says it), hashes zero (unknown);
  always sent in MAVLink 2 framing, which is what the client tests.
- AVAILABLE_MODES (435), for REQUEST_MESSAGE 435: param2 = 0 every mode, one message each, or
  param2 = i (1-based) the i-th; number_modes, mode_index 1-based. The list is the autopilot's
  own table of modes a ground station may ask for (:func:`autopilot.mavlink.modes.available_modes`),
  in its order, so a mode added there is listed here. standard_mode as PX4 maps its navigation
  states for a multicopter (Hold and Offboard are not standard); custom_mode in PX4's layout
  (the HEARTBEAT's); mode_name only for non-standard modes (the standard ones are named by the
  ground station); properties: none is advanced, and every listed mode can be selected.
- CURRENT_MODE (436): standard_mode and custom_mode of the mode the HEARTBEAT reports;
  intended_custom_mode the same (the commander keeps no separate "user intention": a failsafe's
  change of mode is told by STATUSTEXT). Sent at every change of mode (with the HEARTBEAT) and
  streamed at 1 Hz (:mod:`autopilot.mavlink.telemetry`), also on request.
- AVAILABLE_MODES_MONITOR (437): seq = a checksum of the mode list (the list never changes while
  the process runs, so the seq changes only between builds with different modes); on request.
- MAV_CMD_DO_SET_STANDARD_MODE (262): param1 = a standard mode of the list: that mode, as
  DO_SET_MODE would set it (QGroundControl selects standard modes this way).

pymavlink 2.4.50's common dialect has none of these four messages: their classes, and their
registration into it, are :mod:`sitl_common.mavlink_messages`.
"""

from __future__ import annotations

import zlib

from autopilot.mavlink import modes
from autopilot.vehicle.decisions import Decision, Outcome
from sitl_common import mavlink_messages as mm
from sitl_common import px4

MSGID_PROTOCOL_VERSION, MSGID_AVAILABLE_MODES = mm.MSGID_PROTOCOL_VERSION, mm.MSGID_AVAILABLE_MODES
MSGID_CURRENT_MODE, MSGID_AVAILABLE_MODES_MONITOR = mm.MSGID_CURRENT_MODE, mm.MSGID_AVAILABLE_MODES_MONITOR

MAV_CMD_DO_SET_STANDARD_MODE = 262
MAV_CMD_REQUEST_PROTOCOL_VERSION = 519
PROTOCOL_VERSION, PROTOCOL_MIN, PROTOCOL_MAX = 200, 100, 200
_ZERO_HASH = [0] * 8

STANDARD_NON_STANDARD, STANDARD_POSITION_HOLD, STANDARD_ALTITUDE_HOLD = 0, 1, 4
STANDARD_SAFE_RECOVERY, STANDARD_MISSION, STANDARD_LAND, STANDARD_TAKEOFF = 5, 6, 7, 8
STANDARD_ORBIT = 2  # MAV_STANDARD_MODE_ORBIT: reported while orbiting (entered by DO_ORBIT only)
# PX4's mode_util::getStandardModeFromNavState for a multicopter
_STANDARD = {
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_RTL): STANDARD_SAFE_RECOVERY,
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_MISSION): STANDARD_MISSION,
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_LAND): STANDARD_LAND,
    (px4.PX4_MAIN_AUTO, px4.PX4_SUB_AUTO_TAKEOFF): STANDARD_TAKEOFF,
    (px4.PX4_MAIN_ALTCTL, 0): STANDARD_ALTITUDE_HOLD,
    (px4.PX4_MAIN_POSCTL, 0): STANDARD_POSITION_HOLD,
    (px4.PX4_MAIN_POSCTL, px4.PX4_SUB_POSCTL_ORBIT): STANDARD_ORBIT,
}
# the names QGroundControl shows for PX4's non-standard modes
_NAMES = {"HOLD": "Hold", "OFFBOARD": "Offboard", "MANUAL": "Manual", "ACRO": "Acro", "STABILIZED": "Stabilized"}


def standard_mode(custom: int) -> int:
    """MAV_STANDARD_MODE of a PX4 custom_mode (0: not a standard mode)."""
    return _STANDARD.get(px4.main_sub(custom), STANDARD_NON_STANDARD)


def mode_list() -> tuple[tuple[int, int, str], ...]:
    """(custom_mode, standard_mode, mode_name) of every mode a ground station may ask for."""
    out = []
    for main, sub in modes.available_modes():
        custom = px4.custom_mode(main, sub)
        std = standard_mode(custom)
        name = "" if std else _NAMES.get(px4.mode_name(custom), px4.mode_name(custom).title())
        out.append((custom, std, name))
    return tuple(out)


def modes_seq() -> int:
    """AVAILABLE_MODES_MONITOR.seq: a checksum of the mode list (uint8)."""
    return zlib.crc32(repr(mode_list()).encode()) & 0xFF


def protocol_version(e, s=None) -> tuple:
    return (e.message(mm.ProtocolVersionMessage(PROTOCOL_VERSION, PROTOCOL_MIN, PROTOCOL_MAX, _ZERO_HASH, _ZERO_HASH)),)


def current_mode(e, s) -> tuple:
    """CURRENT_MODE of the snapshot's custom_mode."""
    c = int(s.custom_mode)
    return (e.message(mm.CurrentModeMessage(standard_mode(c), c, c)),)


def available_modes_monitor(e, s=None) -> tuple:
    return (e.message(mm.AvailableModesMonitorMessage(modes_seq())),)


def available_modes(e, index) -> tuple[Decision, tuple]:
    """REQUEST_MESSAGE 435 with param2 = ``index`` (None or 0: all): the decision and the frames."""
    listed = mode_list()
    n = len(listed)
    i = 0 if index is None else int(index)
    if not 0 <= i <= n:
        return Decision(Outcome.DENIED, f"AVAILABLE_MODES: no mode {i} (1..{n}, 0 = all)"), ()
    picks = range(1, n + 1) if i == 0 else (i,)
    frames = []
    for k in picks:
        custom, std, name = listed[k - 1]
        msg = mm.AvailableModesMessage(n, k, std, custom, 0, name.encode("ascii"))
        frames.append(e.message(msg))
    return Decision(Outcome.ACCEPTED), tuple(frames)


class StandardModes:
    """The command handlers of the module docstring for :class:`autopilot.mavlink.commands.Commands`
    (``commands``: its ``node`` and its ``_mode(main, sub)``)."""

    def __init__(self, commands):
        self.commands = commands

    def handlers(self) -> dict:
        return {
            MAV_CMD_REQUEST_PROTOCOL_VERSION: self._protocol_version,
            MAV_CMD_DO_SET_STANDARD_MODE: self._set_standard_mode,
        }

    def _protocol_version(self, p):
        return Decision(Outcome.ACCEPTED), protocol_version(self.commands.node.encoder)

    def _set_standard_mode(self, p):
        std = -1 if p[0] is None else int(p[0])
        for custom, s, _ in mode_list():
            if s == std and std != STANDARD_NON_STANDARD:
                return self.commands._mode(*px4.main_sub(custom)), None
        return Decision(Outcome.DENIED, f"standard mode {std} unsupported here"), None

    def request(self, mid: int, p):
        """REQUEST_MESSAGE of a message that takes parameters (AVAILABLE_MODES): (decision, frames),
        or None for the others."""
        if mid == MSGID_AVAILABLE_MODES:
            return available_modes(self.commands.node.encoder, p[1])
        return None
