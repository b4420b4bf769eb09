"""MAVLink messages of the current common set that the installed pymavlink (2.4.50) lacks in
its common dialect, registered into it so that every parser of the project decodes them.

The autopilot sends them (``autopilot.mavlink.standard_modes``); QGroundControl asks for them:

- AVAILABLE_MODES (435), CURRENT_MODE (436), AVAILABLE_MODES_MONITOR (437): in pymavlink 2.4.50
  only in the development dialect (the standard moved them to common later): its classes, the
  same definitions;
- PROTOCOL_VERSION (300): in none of 2.4.50's dialects: :class:`ProtocolVersionMessage`, the
  common.xml definition in pymavlink's generated form (CRC extra 217).

Importing this module registers them in ``pymavlink.dialects.v20.common.mavlink_map`` (a
pymavlink that has them already keeps its own). Without it a parser sees ``UNKNOWN_<id>``
messages with no source system; clients on their own pymavlink (MAVProxy, mavlogdump.py) do, as
they do with PX4 1.15, and go on. None of them has target fields, so routing is unchanged.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink2
from pymavlink.dialects.v20 import development

MSGID_PROTOCOL_VERSION = 300
MSGID_AVAILABLE_MODES = 435
MSGID_CURRENT_MODE = 436
MSGID_AVAILABLE_MODES_MONITOR = 437

AvailableModesMessage = development.MAVLink_available_modes_message
CurrentModeMessage = development.MAVLink_current_mode_message
AvailableModesMonitorMessage = development.MAVLink_available_modes_monitor_message
MAV_MODE_PROPERTY_NOT_USER_SELECTABLE = development.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE


class ProtocolVersionMessage(mavlink2.MAVLink_message):
    """PROTOCOL_VERSION (300) of common.xml, in pymavlink's generated form."""

    id = MSGID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    ordered_fieldnames = fieldnames
    fieldtypes = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    fielddisplays_by_name: dict = {}
    fieldenums_by_name: dict = {}
    fieldunits_by_name: dict = {}
    native_format = bytearray(b"<HHHBB")
    orders = [0, 1, 2, 3, 4]
    lengths = [1, 1, 1, 8, 8]
    array_lengths = [0, 0, 0, 8, 8]
    crc_extra = 217
    unpacker = struct.Struct("<HHH8B8B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version: int, min_version: int, max_version: int, spec_version_hash, library_version_hash):
        mavlink2.MAVLink_message.__init__(self, MSGID_PROTOCOL_VERSION, "PROTOCOL_VERSION")
        self._fieldnames = ProtocolVersionMessage.fieldnames
        self._instance_field, self._instance_offset = None, -1
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash, self.library_version_hash = list(spec_version_hash), list(library_version_hash)

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(
            self.version, self.min_version, self.max_version, *self.spec_version_hash, *self.library_version_hash
        )
        return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)


MESSAGES = (ProtocolVersionMessage, AvailableModesMessage, CurrentModeMessage, AvailableModesMonitorMessage)
for _cls in MESSAGES:
    mavlink2.mavlink_map.setdefault(_cls.id, _cls)
