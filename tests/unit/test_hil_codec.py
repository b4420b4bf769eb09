"""sitl_common.hil_codec against pymavlink: byte-identical frames, both ways parseable, bad frames rejected."""

from __future__ import annotations

import math
import random
import struct

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil_codec import FIELDS, MSGID, HilCodec, codecs, crc16, split_frames

CLASSES = {
    "ODOMETRY": mavlink2.MAVLink_odometry_message,
    "HIL_STATE_QUATERNION": mavlink2.MAVLink_hil_state_quaternion_message,
    "HIL_SENSOR": mavlink2.MAVLink_hil_sensor_message,
    "HIL_ACTUATOR_CONTROLS": mavlink2.MAVLink_hil_actuator_controls_message,
    "HIL_GPS": mavlink2.MAVLink_hil_gps_message,
}
_INT_RANGES = {
    "B": (0, 255),
    "b": (-128, 127),
    "H": (0, 65535),
    "h": (-32768, 32767),
    "I": (0, 2**32 - 1),
    "i": (-(2**31), 2**31 - 1),
    "Q": (0, 2**64 - 1),
}


def _codes(cls) -> list[str]:
    """One struct code per flat value, wire order."""
    out, num = [], ""
    for ch in cls.unpacker.format[1:]:
        if ch.isdigit():
            num += ch
        else:
            out += [ch] * (int(num) if num else 1)
            num = ""
    return out


def _random_value(code: str, rng: random.Random):
    if code == "f":
        r = rng.random()
        if r < 0.15:
            return 0.0  # zeros exercise the trailing-zero trimming
        if r < 0.2:
            return math.nan
        return struct.unpack("<f", struct.pack("<f", rng.uniform(-1e4, 1e4)))[0]  # exactly representable
    lo, hi = _INT_RANGES[code]
    return 0 if rng.random() < 0.2 else rng.randint(lo, hi)


def _random_fields(cls, rng: random.Random, zero_tail: int = 0) -> tuple[dict, tuple]:
    """Random keyword fields for pymavlink's constructor and the same values flat in wire order;
    ``zero_tail`` last flat values forced to zero (extensions absent, trimmed payloads)."""
    codes = _codes(cls)
    flat = [_random_value(c, rng) for c in codes]
    for k in range(1, zero_tail + 1):
        flat[-k] = 0.0 if codes[-k] == "f" else 0
    kwargs, pos = {}, 0
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths):
        if n:
            kwargs[name] = flat[pos : pos + n]
            pos += n
        else:
            kwargs[name] = flat[pos]
            pos += 1
    return kwargs, tuple(flat)


def _same(a, b) -> bool:
    return all((x == y) or (isinstance(x, float) and math.isnan(x) and math.isnan(y)) for x, y in zip(a, b)) and len(
        a
    ) == len(b)


@pytest.mark.parametrize("name", list(FIELDS))
def test_frames_are_byte_identical_to_pymavlink_and_parse_both_ways(name):
    cls = CLASSES[name]
    rng = random.Random(hash(name) & 0xFFFF)
    sender = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    parser = mavlink2.MAVLink(None)
    codec = HilCodec(cls, 1, 25)
    assert codec.msgid == MSGID[name] == cls.id and codec.crc_extra == bytes((cls.crc_extra,))
    for trial in range(200):
        kwargs, flat = _random_fields(cls, rng, zero_tail=trial % 7)
        seq = rng.randint(0, 255)
        sender.seq = seq
        ref = cls(**{k: kwargs[k] for k in cls.fieldnames}).pack(sender)
        ours = codec.pack(seq, *flat)
        assert ours == ref, f"{name} trial {trial}"
        (msg,) = parser.parse_buffer(ours)  # pymavlink parses ours (CRC, length, trimming)
        assert msg.get_msgId() == cls.id and msg.get_seq() == seq
        assert (msg.get_srcSystem(), msg.get_srcComponent()) == (1, 25)
        back = codec.unpack(ref)  # ours parses pymavlink's
        assert back is not None and _same(back, flat)
        assert _same(codec.values_of(msg), flat)


def test_field_positions_and_split():
    c = codecs(1, 25)
    odom = c["ODOMETRY"]
    assert odom.index("time_usec") == 0 and odom.span("q") == slice(4, 8)
    assert odom.index("child_frame_id") == 1 + 3 + 4 + 6 + 42 + 1
    act = c["HIL_ACTUATOR_CONTROLS"]
    assert act.span("controls") == slice(2, 18) and act.index("mode") == 18 and act.n_values == 19
    head, rest = odom.split("pose_covariance")
    assert head.size + rest.size == odom.size
    values = tuple(range(14)) + tuple(float(k) for k in range(42)) + (1, 12, 0, 0, 100)
    values = (123,) + tuple(float(v) for v in values[1:14]) + values[14:]
    assert head.pack(*values[:14]) + rest.pack(*values[14:]) == odom.struct.pack(*values)
    with pytest.raises(KeyError, match="no_such_field"):
        odom.split("no_such_field")


def test_bad_frames_are_rejected():
    act = HilCodec(mavlink2.MAVLink_hil_actuator_controls_message, 1, 1)
    good = act.pack(9, 777, 1, *([0.25, 0.5] + [0.0] * 14), 128)
    assert act.unpack(good)[0] == 777
    for k in range(1, len(good)):  # a flipped bit anywhere after the magic byte
        bad = bytearray(good)
        bad[k] ^= 0x10
        assert act.unpack(bytes(bad)) is None, k
    assert act.unpack(good[:-1]) is None  # truncated
    assert act.unpack(good[:11]) is None
    assert act.unpack(b"") is None
    assert act.unpack(good + b"\0") is None  # trailing bytes: not one whole frame
    assert act.unpack(good + good) is None
    signed = bytearray(good)
    signed[2] |= 1
    assert act.unpack(bytes(signed)) is None
    sensor = HilCodec(mavlink2.MAVLink_hil_sensor_message, 1, 25)
    assert act.unpack(sensor.pack(0, 1, *([0.0] * 13), 0, 0)) is None  # another message
    assert HilCodec.frame_msgid(good) == 93 and HilCodec.frame_msgid(good[:-1]) == -1


def test_longer_payload_from_a_newer_dialect_is_cut():
    sensor = HilCodec(mavlink2.MAVLink_hil_sensor_message, 1, 25)
    full = sensor.struct.pack(5, *([1.5] * 13), 0x1FFF, 3) + b"\x07\x08"  # two unknown extension bytes
    frame = sensor.frame_payload(0, full)
    assert sensor.unpack(frame)[-1] == 3 and sensor.unpack(frame)[0] == 5


def test_crc_matches_pymavlink_x25():
    rng = random.Random(1)
    for n in (0, 1, 7, 300):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert crc16(data) == mavlink2.x25crc(data).crc


def test_dialect_field_order_is_checked():
    class Renamed(mavlink2.MAVLink_hil_sensor_message):
        ordered_fieldnames = ["time_usec", "yacc", "xacc"] + mavlink2.MAVLink_hil_sensor_message.ordered_fieldnames[3:]

    with pytest.raises(ImportError, match="field order"):
        HilCodec(Renamed, 1, 25)


def test_split_frames():
    c = codecs(1, 25)
    a = c["HIL_SENSOR"].pack(0, 1, *([0.5] * 13), 0x1FFF, 0)
    b = c["ODOMETRY"].pack(1, 1, *([0.0] * 55), 1, 12, 0, 0, 100)
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    nvf = mav.named_value_float_encode(5, b"TRUE_MASS", 4.0).pack(mav)
    frames = split_frames(b + a + nvf)
    assert frames == [
        (331, 0, len(b)),
        (107, len(b), len(b) + len(a)),
        (251, len(b) + len(a), len(b) + len(a) + len(nvf)),
    ]
    assert split_frames(a) == [(107, 0, len(a))]
    assert split_frames(b + a[:-1]) is None  # truncated last frame
    assert split_frames(b"") is None and split_frames(b"\xfe" + a[1:]) is None  # empty, not MAVLink 2
    signed = bytearray(a)
    signed[2] |= 1
    assert split_frames(b + bytes(signed)) is None
