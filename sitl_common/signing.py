"""MAVLink 2 message signing: the pieces the autopilot and the ground tools share.

Wire format (mavlink.io, "Message signing"): a signed MAVLink 2 frame has incompat flag 0x01
and a 13-byte trailer after the CRC: ``link_id`` (1 byte), ``timestamp`` (6 bytes, little
endian, units of 10 us since 2015-01-01 00:00:00 UTC) and the signature, the first 6 bytes of
``sha256(secret_key + header + payload + crc + link_id + timestamp)``. The CRC covers the
header with the flag set, so signing an unsigned frame recomputes it.

A receiver keeps the newest timestamp of each stream (system, component, link_id) and accepts a
frame only when it is newer; a stream seen for the first time is accepted only when its
timestamp is at most :data:`NEW_STREAM_MAX_AGE_S` behind local time. :class:`StreamVerifier`
checks the signature BEFORE it commits a timestamp: a frame with a forged signature and a huge
timestamp is rejected and leaves the genuine stream alone (pymavlink commits first, so one such
frame blocks the genuine sender until its own clock passes the forged value).

A stream seen for the first time is also refused when its timestamp is older than the
verifier's ``not_before_ts`` (the process start): a frame captured before a restart and replayed
to the restarted process is then an :data:`OLD_STREAM`, not a new stream (the spec's other way,
timestamps persisted beside the key, is not used).

:class:`SigningClock` is every signer's outgoing timestamp (wall clock, at least one more per
frame); :func:`clamp_initial_timestamp` bounds what a SETUP_SIGNING may move it to, so that it
never saturates at 2^48 - 1. :func:`strip_signature` turns a signed frame back into the
unsigned one (for a receiver that has checked it and forwards it elsewhere);
:func:`frame_crc_ok` checks any whole frame's checksum.

Key files hold the 32-byte secret as 64 hexadecimal characters (one line; an empty or missing
file means "no key yet"), written with mode 0600 (:func:`save_key`, :func:`write_new_key`).
MAVProxy derives its key as ``sha256(passphrase)`` (:func:`passphrase_key`).
"""

from __future__ import annotations

import collections
import hashlib
import hmac
import os
import secrets
from pathlib import Path

from pymavlink.dialects.v20 import common as _dialect

from sitl_common.hil_codec import crc16

KEY_BYTES = 32
KEY_HEX_CHARS = 2 * KEY_BYTES
EPOCH_2015_UNIX_S = 1420070400  # 2015-01-01 00:00:00 UTC, the signing epoch
TICKS_PER_S = 100_000  # timestamp unit: 10 us
MAX_TIMESTAMP = (1 << 48) - 1
NEW_STREAM_MAX_AGE_S = 60.0
INITIAL_TIMESTAMP_AHEAD_S = 10.0  # a SETUP_SIGNING may move our clock at most this far ahead of the wall clock
SIGNATURE_BLOCK = 13  # link_id + timestamp + signature
MAX_STREAMS = 256  # streams remembered by a verifier (least recently seen forgotten first)
_HEADER = 10
_IFLAG_SIGNED = 0x01
_MAX_KEY_FILE_BYTES = 4096

# verdicts of StreamVerifier.verify
OK = "ok"
UNSIGNED = "unsigned"
BAD_SIGNATURE = "bad signature"
REPLAY = "replay"  # a timestamp not newer than its stream's last one
OLD_STREAM = "old stream"  # a new stream more than NEW_STREAM_MAX_AGE_S in the past

_CRC_EXTRA = {mid: bytes([cls.crc_extra]) for mid, cls in _dialect.mavlink_map.items()}


class KeyFileError(ValueError):
    """A key file that is not 64 hexadecimal characters (the message names the file)."""


def timestamp_of_unix_us(unix_us: int) -> int:
    """The signing timestamp [10 us since 2015-01-01] of a Unix time [us], clipped to 48 bits."""
    ts = (int(unix_us) - EPOCH_2015_UNIX_S * 1_000_000) // 10
    return 0 if ts < 0 else MAX_TIMESTAMP if ts > MAX_TIMESTAMP else ts


def clamp_initial_timestamp(initial_ts: int, now_ts: int) -> int:
    """A SETUP_SIGNING's initial_timestamp bounded to at most :data:`INITIAL_TIMESTAMP_AHEAD_S`
    ahead of ``now_ts`` (local time in signing units): a sender's clock a little ahead is
    followed, a value such as 2^48 - 1 (which would stick every later frame at the maximum,
    rejected as replays) is not."""
    return max(0, min(int(initial_ts), int(now_ts) + int(INITIAL_TIMESTAMP_AHEAD_S * TICKS_PER_S)))


class SigningClock:
    """Outgoing signing timestamps: the wall clock ``unix_us`` [us since the epoch] in signing
    units, at least one more than the previous one (the wall clock may step back)."""

    def __init__(self, unix_us):
        self.unix_us = unix_us
        self.last = 0

    def now(self) -> int:
        """Local time in signing units (for the new-stream check)."""
        return max(timestamp_of_unix_us(self.unix_us()), self.last)

    def next(self) -> int:
        ts = max(timestamp_of_unix_us(self.unix_us()), self.last + 1)
        self.last = min(ts, MAX_TIMESTAMP)
        return self.last

    def advance_to(self, ts: int) -> None:
        """Never below the wall clock, never more than :data:`INITIAL_TIMESTAMP_AHEAD_S` ahead."""
        self.last = max(self.last, clamp_initial_timestamp(ts, timestamp_of_unix_us(self.unix_us())))


def passphrase_key(passphrase: str) -> bytes:
    """MAVProxy's key of a passphrase (``signing setup PASSPHRASE``): sha256 of its ASCII bytes."""
    return hashlib.sha256(passphrase.encode("ascii")).digest()


def fingerprint(key: bytes) -> str:
    """8 hex characters that identify a key in messages without revealing it."""
    return hashlib.sha256(b"difftraj-sitl key fingerprint" + bytes(key)).hexdigest()[:8]


def generate_key() -> bytes:
    return secrets.token_bytes(KEY_BYTES)


def parse_key(text: str, source: str = "key") -> bytes | None:
    """The key written in ``text`` (64 hex characters, surrounding white space ignored), None
    when ``text`` is empty; KeyFileError otherwise."""
    t = text.strip()
    if not t:
        return None
    if len(t) != KEY_HEX_CHARS:
        raise KeyFileError(f"{source}: expected {KEY_HEX_CHARS} hexadecimal characters, found {len(t)} characters")
    try:
        return bytes.fromhex(t)
    except ValueError:
        raise KeyFileError(f"{source}: not hexadecimal (expected {KEY_HEX_CHARS} characters 0-9a-f)") from None


def load_key(path: str | Path) -> bytes | None:
    """The key in ``path``; None when the file is missing or empty (no key yet). KeyFileError
    for anything else in it, OSError when it cannot be read."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = f.read(_MAX_KEY_FILE_BYTES + 1)
    except FileNotFoundError:
        return None
    if len(raw) > _MAX_KEY_FILE_BYTES:
        raise KeyFileError(f"{p}: too large for a key file")
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        raise KeyFileError(f"{p}: not a text key file (expected {KEY_HEX_CHARS} hexadecimal characters)") from None
    return parse_key(text, str(p))


def loose_permissions(path: str | Path) -> bool:
    """Whether group or others may read or write the key file."""
    try:
        return bool(os.stat(path).st_mode & 0o077)
    except OSError:
        return False


def save_key(path: str | Path, key: bytes | None) -> None:
    """Write ``key`` (None: an empty file, i.e. no key) to ``path`` with mode 0600, atomically
    (a temporary file in the same directory, then rename): a crash leaves the old key or the
    new one, never half of one."""
    p = Path(path)
    if key is not None and len(key) != KEY_BYTES:
        raise ValueError(f"a signing key is {KEY_BYTES} bytes, got {len(key)}")
    tmp = p.with_name(f".{p.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        os.fchmod(fd, 0o600)  # whatever the umask
        os.write(fd, b"" if key is None else key.hex().encode("ascii") + b"\n")
        os.fsync(fd)
    except BaseException:
        os.close(fd)
        os.unlink(tmp)
        raise
    os.close(fd)
    try:
        os.replace(tmp, p)
    except BaseException:
        os.unlink(tmp)
        raise


def write_new_key(path: str | Path, force: bool = False) -> bytes:
    """A new random key written to ``path`` (mode 0600); FileExistsError when ``path`` exists
    and not ``force``."""
    p = Path(path)
    if p.exists() and not force:
        raise FileExistsError(f"{p} exists: not overwritten (--force replaces it)")
    key = generate_key()
    save_key(p, key)
    return key


def signature(key: bytes, signed_part) -> bytes:
    """The 6-byte signature of a frame whose bytes up to the signature are ``signed_part``."""
    return hashlib.sha256(bytes(key) + bytes(signed_part)).digest()[:6]


def sign_frame(frame, key: bytes, link_id: int, timestamp: int) -> bytes:
    """One whole unsigned MAVLink 2 frame, signed: flag set, CRC recomputed, trailer appended.
    ValueError for a frame that is not one (or of an unknown message id)."""
    n = len(frame)
    if n < _HEADER + 2 or frame[0] != 0xFD or n != _HEADER + frame[1] + 2:
        raise ValueError("not one whole MAVLink 2 frame")
    if frame[2] & _IFLAG_SIGNED:
        raise ValueError("already signed")
    extra = _CRC_EXTRA.get(frame[7] | frame[8] << 8 | frame[9] << 16)
    if extra is None:
        raise ValueError("unknown message id: no CRC_EXTRA to recompute the checksum")
    body = bytearray(frame[: n - 2])
    body[2] |= _IFLAG_SIGNED
    crc = crc16(bytes(body[1:]) + extra)
    body += crc.to_bytes(2, "little")
    body.append(link_id & 0xFF)
    body += (int(timestamp) & MAX_TIMESTAMP).to_bytes(6, "little")
    body += signature(key, body)
    return bytes(body)


def sign_datagram(data, key: bytes, link_id: int, next_timestamp) -> bytes:
    """Every unsigned MAVLink 2 frame of a datagram signed, each with ``next_timestamp()``;
    frames already signed (forwarded from a signing sender) and MAVLink 1 frames (which cannot
    be signed) pass unchanged, as do bytes that are not a whole frame."""
    n = len(data)
    out = []
    i = 0
    while i < n:
        magic = data[i]
        if magic == 0xFD and i + _HEADER <= n:
            end = i + _HEADER + data[i + 1] + 2 + (SIGNATURE_BLOCK if data[i + 2] & _IFLAG_SIGNED else 0)
        elif magic == 0xFE and i + 6 <= n:
            end = i + 8 + data[i + 1]
        else:
            out.append(bytes(data[i:]))
            break
        if end > n:
            out.append(bytes(data[i:]))
            break
        frame = data[i:end]
        if magic == 0xFD and not data[i + 2] & _IFLAG_SIGNED:
            try:
                frame = sign_frame(frame, key, link_id, next_timestamp())
            except ValueError:
                pass
        out.append(bytes(frame))
        i = end
    return out[0] if len(out) == 1 else b"".join(out)


def frame_crc_ok(frame) -> bool:
    """Whether one whole MAVLink 2 frame (signed or not) of a known message id has a correct
    checksum (a receiver that forwards frames undecoded checks this first)."""
    n = len(frame)
    if n < _HEADER + 2 or frame[0] != 0xFD:
        return False
    end = _HEADER + frame[1]
    if n != end + 2 + (SIGNATURE_BLOCK if frame[2] & _IFLAG_SIGNED else 0):
        return False
    extra = _CRC_EXTRA.get(frame[7] | frame[8] << 8 | frame[9] << 16)
    if extra is None:
        return False
    return crc16(bytes(frame[1:end]) + extra) == (frame[end] | frame[end + 1] << 8)


def strip_signature(frame) -> bytes:
    """A signed frame as the unsigned one: flag cleared, trailer dropped, CRC recomputed
    (ValueError for a frame that is not one signed frame of a known id)."""
    n = len(frame)
    if n < _HEADER + 2 + SIGNATURE_BLOCK or frame[0] != 0xFD or not frame[2] & _IFLAG_SIGNED:
        raise ValueError("not one signed MAVLink 2 frame")
    end = _HEADER + frame[1]
    extra = _CRC_EXTRA.get(frame[7] | frame[8] << 8 | frame[9] << 16)
    if extra is None or n != end + 2 + SIGNATURE_BLOCK:
        raise ValueError("not one signed MAVLink 2 frame of a known message id")
    body = bytearray(frame[:end])
    body[2] &= ~_IFLAG_SIGNED & 0xFF
    body += crc16(bytes(body[1:]) + extra).to_bytes(2, "little")
    return bytes(body)


def frame_timestamp(frame) -> int:
    """The signing timestamp of a signed frame."""
    return int.from_bytes(bytes(frame[-12:-6]), "little")


class StreamVerifier:
    """Checks signed frames against one key and the streams seen so far (module docstring).

    ``verify(frame, now_ts)`` -> :data:`OK`, :data:`UNSIGNED`, :data:`BAD_SIGNATURE`,
    :data:`REPLAY` or :data:`OLD_STREAM`; only :data:`OK` commits the frame's timestamp.
    ``frame`` is one whole frame as received (its CRC already checked by the parser); ``now_ts``
    local time in signing units (:func:`timestamp_of_unix_us` of the wall clock). At most
    ``max_streams`` streams are remembered, the least recently seen forgotten first (only
    correctly signed frames create streams, so only key holders fill the table). A new stream
    older than ``not_before_ts`` (signing units; e.g. the process start) is an OLD_STREAM.
    """

    def __init__(self, key: bytes, max_streams: int = MAX_STREAMS, not_before_ts: int = 0):
        if len(key) != KEY_BYTES:
            raise ValueError(f"a signing key is {KEY_BYTES} bytes, got {len(key)}")
        self.key = bytes(key)
        self.max_streams = int(max_streams)
        self.not_before_ts = int(not_before_ts)
        self.streams: collections.OrderedDict[tuple[int, int, int], int] = collections.OrderedDict()

    def verify(self, frame, now_ts: int) -> str:
        n = len(frame)
        if n < _HEADER + 2 + SIGNATURE_BLOCK or frame[0] != 0xFD or not frame[2] & _IFLAG_SIGNED:
            return UNSIGNED
        if not hmac.compare_digest(signature(self.key, frame[: n - 6]), bytes(frame[n - 6 :])):
            return BAD_SIGNATURE
        stream = (frame[5], frame[6], frame[n - 13])
        ts = frame_timestamp(frame)
        last = self.streams.get(stream)
        if last is None:
            if ts + int(NEW_STREAM_MAX_AGE_S * TICKS_PER_S) < now_ts or ts < self.not_before_ts:
                return OLD_STREAM
        elif ts <= last:
            return REPLAY
        self.streams[stream] = ts
        self.streams.move_to_end(stream)
        if len(self.streams) > self.max_streams:
            self.streams.popitem(last=False)
        return OK


__all__ = [
    "KeyFileError",
    "SigningClock",
    "StreamVerifier",
    "clamp_initial_timestamp",
    "frame_crc_ok",
    "strip_signature",
    "fingerprint",
    "frame_timestamp",
    "generate_key",
    "load_key",
    "loose_permissions",
    "parse_key",
    "passphrase_key",
    "save_key",
    "sign_datagram",
    "sign_frame",
    "signature",
    "timestamp_of_unix_us",
    "write_new_key",
    "OK",
    "UNSIGNED",
    "BAD_SIGNATURE",
    "REPLAY",
    "OLD_STREAM",
]
