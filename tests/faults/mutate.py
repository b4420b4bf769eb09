"""Mutation fuzzing of recorded MAVLink traffic, from a fixed seed.

Most mutations keep the frame *valid*: the checksum is recomputed with the message's CRC_EXTRA
after the bytes are changed, so the mutant gets past framing and CRC into the decoders and the
handlers, which is where the interesting bugs live. The rest test the framing itself.

Mutations (one per datagram, chosen uniformly):
- ``payload``: 1-8 payload bytes replaced (random, 0x00, 0xFF, or the bytes of NaN/inf/huge
  floats), checksum fixed;
- ``field_extreme``: one aligned 4- or 8-byte slot of the payload set to NaN, +-inf, 2^64-1,
  2^63, -1 or 0, checksum fixed;
- ``msgid``: the payload re-labelled as another known message (its CRC_EXTRA), checksum fixed;
- ``ids``: source system/component set to ours (1/1), the simulator's (1/25) or random, fixed;
- ``length``: payload cut or zero-extended (MAVLink 2 trailing-zero truncation), fixed;
- ``bitflip``: 1-16 random bit flips anywhere, checksum *not* fixed;
- ``truncate``: cut at a random byte;
- ``splice``: 2-200 frames of the corpus back to back in one datagram (multi-frame);
- ``signed``: the incompat flag 'signed' with a random 13-byte trailer;
- ``garbage``: random bytes with a plausible start byte.
"""

from __future__ import annotations

import random
import struct

from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil_codec import crc16, split_frames

MAX_DATAGRAM = 65_000
_EXTREMES_4 = [struct.pack("<f", v) for v in (float("nan"), float("inf"), -float("inf"), 3.4e38, -1.0, 0.0)] + [
    b"\xff\xff\xff\xff",
    b"\x00\x00\x00\x80",
]
_EXTREMES_8 = [struct.pack("<Q", v) for v in (2**64 - 1, 2**63, 0, 1)] + [struct.pack("<d", float("nan"))]
_KNOWN_IDS = sorted(mavlink2.mavlink_map)
MUTATIONS = ("payload", "field_extreme", "msgid", "ids", "length", "bitflip", "truncate", "splice", "signed", "garbage")


def frames(datagrams) -> list[bytes]:
    """The whole unsigned MAVLink 2 frames of some datagrams."""
    out = []
    for data in datagrams:
        for _mid, a, b in split_frames(data) or ():
            out.append(bytes(data[a:b]))
    return out


def fix_crc(frame: bytearray) -> bytearray:
    """Recompute the checksum of a MAVLink 2 frame in place (unknown ids: a random-looking one)."""
    n = frame[1]
    mid = frame[7] | frame[8] << 8 | frame[9] << 16
    cls = mavlink2.mavlink_map.get(mid)
    extra = bytes([cls.crc_extra]) if cls is not None else b"\x00"
    crc = crc16(bytes(frame[1 : 10 + n]) + extra)
    frame[10 + n : 12 + n] = struct.pack("<H", crc)
    return frame


class Mutator:
    """Mutants of a corpus of whole MAVLink 2 frames; deterministic for a seed."""

    def __init__(self, corpus: list[bytes], seed: int):
        if not corpus:
            raise ValueError("empty corpus")
        self.corpus = corpus
        self.rng = random.Random(seed)
        self.counts = dict.fromkeys(MUTATIONS, 0)

    def __iter__(self):
        return self

    def __next__(self) -> bytes:
        kind = self.rng.choice(MUTATIONS)
        self.counts[kind] += 1
        return getattr(self, "_" + kind)(bytearray(self.rng.choice(self.corpus)))

    def _payload(self, f: bytearray) -> bytes:
        r = self.rng
        n = f[1]
        for _ in range(r.randint(1, 8)):
            if n == 0:
                break
            i = 10 + r.randrange(n)
            choice = r.random()
            if choice < 0.5:
                f[i] = r.randrange(256)
            elif choice < 0.75:
                f[i] = r.choice((0x00, 0xFF, 0x7F, 0x80))
            else:
                end = min(i + 4, 10 + n)  # same length: only payload bytes change
                f[i:end] = r.choice(_EXTREMES_4)[: end - i]
        return bytes(fix_crc(f))

    def _field_extreme(self, f: bytearray) -> bytes:
        r = self.rng
        n = f[1]
        width = 8 if n >= 8 and r.random() < 0.4 else 4
        if n < width:
            return self._payload(f)
        off = 10 + r.randrange(0, n - width + 1, width)
        f[off : off + width] = r.choice(_EXTREMES_8 if width == 8 else _EXTREMES_4)
        return bytes(fix_crc(f))

    def _msgid(self, f: bytearray) -> bytes:
        mid = self.rng.choice(_KNOWN_IDS)
        f[7:10] = bytes((mid & 0xFF, mid >> 8 & 0xFF, mid >> 16))
        return bytes(fix_crc(f))

    def _ids(self, f: bytearray) -> bytes:
        r = self.rng
        f[5], f[6] = r.choice(((1, 1), (1, 25), (255, 190), (r.randrange(256), r.randrange(256))))
        return bytes(fix_crc(f))

    def _length(self, f: bytearray) -> bytes:
        r = self.rng
        n = f[1]
        payload = f[10 : 10 + n]
        new_n = r.randint(0, 255)
        payload = payload[:new_n] + b"\x00" * max(0, new_n - len(payload))
        g = bytearray(f[:10]) + payload + b"\x00\x00"
        g[1] = new_n
        return bytes(fix_crc(g))

    def _bitflip(self, f: bytearray) -> bytes:
        r = self.rng
        for _ in range(r.randint(1, 16)):
            i = r.randrange(len(f))
            f[i] ^= 1 << r.randrange(8)
        return bytes(f)

    def _truncate(self, f: bytearray) -> bytes:
        return bytes(f[: self.rng.randrange(1, len(f))])

    def _splice(self, f: bytearray) -> bytes:
        r = self.rng
        out = bytearray(f)
        for _ in range(r.randint(1, 199)):
            nxt = r.choice(self.corpus)
            if len(out) + len(nxt) > MAX_DATAGRAM:
                break
            out += nxt
        return bytes(out)

    def _signed(self, f: bytearray) -> bytes:
        f[2] |= 0x01
        return bytes(f) + self.rng.randbytes(13)

    def _garbage(self, f: bytearray) -> bytes:
        r = self.rng
        return bytes([r.choice((0xFD, 0xFE, 0x00))]) + r.randbytes(r.randint(0, 300))
