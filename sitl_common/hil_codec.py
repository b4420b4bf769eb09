"""A struct-based MAVLink 2 codec for the messages of the hot paths: the HIL exchange and the
control-rate telemetry.

The HIL messages (ODOMETRY 331, HIL_STATE_QUATERNION 115, HIL_SENSOR 107, HIL_GPS 113,
HIL_ACTUATOR_CONTROLS 93) are packed and unpacked every exchange, the telemetry of the control
step's outputs at up to the control rate. pymavlink builds a message object, a header object
and several intermediate buffers per frame; this codec packs the payload with one
``struct.Struct`` and frames it with a few byte operations (measured costs:
``bench/results.json``, keys ``mavlink_exchange_*``).

Wire format (MAVLink 2, unsigned): ``FD len incompat=0 compat=0 seq sys comp msgid(3, LE)
payload crc(2, LE)``; the payload is the fields in pymavlink's ``ordered_fieldnames`` order
(largest type first, extensions last), little endian, with trailing zero bytes trimmed (at least
one byte kept), exactly as pymavlink packs it. The CRC is CRC-16/MCRF4XX over everything after
the magic byte plus the message's CRC_EXTRA byte (fastcrc when installed, else pymavlink's
x25crc). Message ids, CRC_EXTRA, payload formats and field order all come from pymavlink's
dialect classes, never from constants here; :data:`FIELDS` pins the field order the HIL
contract codes against, and an import fails loudly if the dialect ever disagrees.

Values are flat tuples in wire order, numeric arrays expanded in place (``ODOMETRY.q`` is four
consecutive entries), a char array one bytes value; :meth:`HilCodec.index` gives a field's
position. Only the processes' MAVLink modules use this; everything else speaks pymavlink.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import common as _dialect


def _fast_crc() -> Callable[[Any, int], int] | None:
    """fastcrc's MCRF4XX, the same CRC implementation pymavlink picks when it is installed."""
    try:
        from fastcrc.crc16 import mcrf4xx
    except ImportError:  # pragma: no cover - fastcrc is a dependency of the project
        return None
    return mcrf4xx


_mcrf4xx = _fast_crc()

MAGIC_V2 = 0xFD
HEADER_LEN = 10  # magic + 9 bytes
FRAME_OVERHEAD = 12  # header + CRC (unsigned)
_IFLAG_SIGNED = 0x01
_HEAD = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sys, comp, msgid lo16, msgid hi8
_CRC = struct.Struct("<H")


def crc16(data) -> int:
    """CRC-16/MCRF4XX (MAVLink's X.25 checksum, init 0xFFFF) of a bytes-like object."""
    if _mcrf4xx is not None:
        return _mcrf4xx(data, 0xFFFF)
    return _dialect.x25crc(bytes(data)).crc


def _frame_crc(frame, end: int, crc_extra: bytes) -> int:
    """The MAVLink checksum of ``frame[1:end]`` followed by the message's CRC_EXTRA byte."""
    if _mcrf4xx is not None:  # chained: no copy of the frame
        return _mcrf4xx(crc_extra, _mcrf4xx(memoryview(frame)[1:end], 0xFFFF))
    return _dialect.x25crc(bytes(frame[1:end]) + crc_extra).crc


# The field order this project packs and reads, per message (checked against the dialect).
FIELDS = {
    "ODOMETRY": (
        "time_usec",
        "x",
        "y",
        "z",
        "q",
        "vx",
        "vy",
        "vz",
        "rollspeed",
        "pitchspeed",
        "yawspeed",
        "pose_covariance",
        "velocity_covariance",
        "frame_id",
        "child_frame_id",
        "reset_counter",
        "estimator_type",
        "quality",
    ),
    "HIL_STATE_QUATERNION": (
        "time_usec",
        "attitude_quaternion",
        "rollspeed",
        "pitchspeed",
        "yawspeed",
        "lat",
        "lon",
        "alt",
        "vx",
        "vy",
        "vz",
        "ind_airspeed",
        "true_airspeed",
        "xacc",
        "yacc",
        "zacc",
    ),
    "HIL_SENSOR": (
        "time_usec",
        "xacc",
        "yacc",
        "zacc",
        "xgyro",
        "ygyro",
        "zgyro",
        "xmag",
        "ymag",
        "zmag",
        "abs_pressure",
        "diff_pressure",
        "pressure_alt",
        "temperature",
        "fields_updated",
        "id",
    ),
    "HIL_ACTUATOR_CONTROLS": ("time_usec", "flags", "controls", "mode"),
    "HIL_GPS": (
        "time_usec",
        "lat",
        "lon",
        "alt",
        "eph",
        "epv",
        "vel",
        "vn",
        "ve",
        "vd",
        "cog",
        "fix_type",
        "satellites_visible",
        "id",
        "yaw",
    ),
}


class HilCodec:
    """Pack and unpack whole MAVLink 2 frames of one message class as flat value tuples.

    Args:
        msg_class: the pymavlink dialect class (e.g. ``MAVLink_hil_sensor_message``).
        system_id, component_id: the sender identity written into every packed frame.

    ``pack(seq, *values)`` -> frame bytes; ``unpack(frame)`` -> values, or None for anything
    that is not one whole, unsigned, CRC-valid frame of this message (trailing bytes, another
    message id, a truncated datagram, a flipped bit). Sequence numbers are the caller's: a
    process shares one counter between this codec and pymavlink on a link.
    """

    def __init__(self, msg_class, system_id: int, component_id: int):
        names = tuple(msg_class.ordered_fieldnames)
        expected = FIELDS.get(msg_class.msgname, names)  # the HIL messages' order is pinned
        if names != expected:
            raise ImportError(
                f"pymavlink's {msg_class.msgname} field order {names} is not the one "
                f"sitl_common.hil_codec codes against ({expected})"
            )
        self.name = msg_class.msgname
        self.msgid = int(msg_class.id)
        self.crc_extra = bytes((int(msg_class.crc_extra),))
        self.struct = struct.Struct(msg_class.unpacker.format)
        self.size = self.struct.size
        self.system_id = int(system_id)
        self.component_id = int(component_id)
        self._zeros = bytes(self.size)
        self._slots: dict[str, tuple[int, int]] = {}
        pos = 0
        types = dict(zip(msg_class.fieldnames, msg_class.fieldtypes))
        for name, n in zip(names, msg_class.array_lengths):
            count = 1 if types.get(name) == "char" else max(1, int(n))  # char[n] is one bytes value
            self._slots[name] = (pos, count)
            pos += count
        self.n_values = pos
        self._id_lo, self._id_hi = self.msgid & 0xFFFF, self.msgid >> 16
        self._id_bytes = bytes((self.msgid & 0xFF, (self.msgid >> 8) & 0xFF, self.msgid >> 16))

    def index(self, field: str) -> int:
        """Position of ``field`` (its first element for an array) in the flat value tuple."""
        return self._slot(field)[0]

    def _slot(self, field: str) -> tuple[int, int]:
        try:
            return self._slots[field]
        except KeyError:
            raise KeyError(f"{self.name} has no field {field!r}; fields: {', '.join(self._slots)}") from None

    def span(self, field: str) -> slice:
        """The slice of ``field`` in the flat value tuple (length 1 for a scalar)."""
        start, n = self._slot(field)
        return slice(start, start + n)

    def split(self, field: str) -> tuple[struct.Struct, struct.Struct]:
        """(head, rest) Structs of the fields before ``field`` and from it on, so that a caller can
        pack a constant rest once and only the head per frame: ``frame_payload(head.pack(...) + rest)``."""
        fmt = self.struct.format
        body = fmt[1:] if fmt[0] in "<>=!@" else fmt
        items = []  # (count, code) per struct item, in order
        num = ""
        for ch in body:
            if ch.isdigit():
                num += ch
            else:
                items.append((int(num) if num else 1, ch))
                num = ""
        start = self.index(field)
        pos, cut = 0, None
        for k, (count, _) in enumerate(items):
            if pos == start:
                cut = k
                break
            pos += count
        if cut is None:
            raise ValueError(f"{self.name}: cannot split at {field!r}")
        spell = lambda part: "<" + "".join(f"{c}{code}" if c > 1 else code for c, code in part)  # noqa: E731
        return struct.Struct(spell(items[:cut])), struct.Struct(spell(items[cut:]))

    def frame_payload(self, seq: int, payload: bytes) -> bytes:
        """One frame around an already packed full-length payload (trailing zeros trimmed here)."""
        body = payload.rstrip(b"\0") or b"\0"
        head = _HEAD.pack(
            MAGIC_V2, len(body), 0, 0, seq & 0xFF, self.system_id, self.component_id, self._id_lo, self._id_hi
        )
        frame = head + body
        return frame + _CRC.pack(_frame_crc(frame, len(frame), self.crc_extra))

    def pack(self, seq: int, *values) -> bytes:
        """One frame of the flat ``values`` (wire order, arrays expanded) with sequence ``seq``."""
        return self.frame_payload(seq, self.struct.pack(*values))

    def unpack(self, frame) -> tuple | None:
        """The flat values of one whole frame of this message, or None (see the class docstring).

        A payload shorter than the message (zero-trimmed, or from a dialect without the
        extensions) is zero-filled; a longer one (newer extensions) is cut, as pymavlink does."""
        n = len(frame)
        if (
            n < FRAME_OVERHEAD
            or frame[0] != MAGIC_V2
            or frame[1] + FRAME_OVERHEAD != n
            or frame[2] & _IFLAG_SIGNED
            or frame[7:10] != self._id_bytes
        ):
            return None
        crc = _frame_crc(frame, n - 2, self.crc_extra)
        if frame[n - 2] != (crc & 0xFF) or frame[n - 1] != (crc >> 8):
            return None
        if frame[1] >= self.size:
            return self.struct.unpack_from(frame, HEADER_LEN)
        return self.struct.unpack_from(frame[HEADER_LEN : n - 2] + self._zeros)

    def values_of(self, msg) -> tuple:
        """The flat values of a pymavlink message object of this type (e.g. one that arrived in a
        datagram of several frames and was parsed by pymavlink)."""
        out: list[Any] = []
        for name in self._slots:
            v = getattr(msg, name)
            if isinstance(v, (list, tuple)):
                out.extend(v)
            else:
                out.append(v)
        return tuple(out)

    @staticmethod
    def frame_msgid(frame) -> int:
        """The message id of a datagram holding exactly one whole unsigned MAVLink 2 frame, else -1."""
        n = len(frame)
        if n < FRAME_OVERHEAD or frame[0] != MAGIC_V2 or frame[1] + FRAME_OVERHEAD != n or frame[2] & _IFLAG_SIGNED:
            return -1
        return frame[7] | frame[8] << 8 | frame[9] << 16


def split_frames(data, max_frames: int = 1 << 30) -> list[tuple[int, int, int]] | None:
    """[(message id, start, end)] of a datagram made only of whole unsigned MAVLink 2 frames
    (one or several, back to back), else None (MAVLink 1, signed, garbage, a truncated frame):
    such datagrams are for pymavlink's parser. Checks the framing only, not the CRCs.

    At most ``max_frames`` frames are looked at (a receiver's message budget: a 64 KB datagram
    can hold ~5000 tiny frames); when the list stops early its last ``end`` is < ``len(data)``
    and the rest of the datagram is unchecked, for the caller to drop."""
    n = len(data)
    out: list[tuple[int, int, int]] = []
    i = 0
    while i < n:
        if len(out) >= max_frames:
            break
        if n - i < FRAME_OVERHEAD or data[i] != MAGIC_V2 or data[i + 2] & _IFLAG_SIGNED:
            return None
        end = i + data[i + 1] + FRAME_OVERHEAD
        if end > n:
            return None
        out.append((data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16, i, end))
        i = end
    return out or None


def codecs(system_id: int, component_id: int) -> dict[str, HilCodec]:
    """The HIL codecs of one sender, by message name."""
    return {
        "ODOMETRY": HilCodec(_dialect.MAVLink_odometry_message, system_id, component_id),
        "HIL_STATE_QUATERNION": HilCodec(_dialect.MAVLink_hil_state_quaternion_message, system_id, component_id),
        "HIL_SENSOR": HilCodec(_dialect.MAVLink_hil_sensor_message, system_id, component_id),
        "HIL_ACTUATOR_CONTROLS": HilCodec(_dialect.MAVLink_hil_actuator_controls_message, system_id, component_id),
        "HIL_GPS": HilCodec(_dialect.MAVLink_hil_gps_message, system_id, component_id),
    }


MSGID = {name: int(getattr(_dialect, f"MAVLINK_MSG_ID_{name}")) for name in FIELDS}

__all__ = ["HilCodec", "codecs", "crc16", "split_frames", "FIELDS", "MSGID"]
