"""The autopilot's .tlog writer (autopilot.mavlink.tlog): whole records only, rotation, write
errors that stop logging instead of the process.

Criteria: after every flush the file ends on a record boundary and parses with pymavlink's
mavutil without BAD_DATA (the way mavlogdump.py reads it); with ``max_bytes`` no file exceeds it
and the files, in order, hold every record once; a disk-full (ENOSPC) or EFBIG failure, also
one that strikes in the middle of a write, raises nothing, leaves whole records only, and is
reported exactly once.
"""

from __future__ import annotations

import errno
import os

os.environ.setdefault("MAVLINK20", "1")

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.mavlink import tlog as tlog_mod  # noqa: E402
from autopilot.mavlink.tlog import TlogWriter  # noqa: E402

T0_US = 1_700_000_000_000_000
MAV = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)


def frame(k: int) -> bytes:
    """Frames of varied length: heartbeats and named values."""
    if k % 3 == 0:
        return MAV.heartbeat_encode(2, 12, 0, k & 0xFFFFFFFF, 3).pack(MAV)
    return MAV.named_value_float_encode(k, f"V{k % 97}".encode(), float(k)).pack(MAV)


def records(path) -> tuple[list[int], int]:
    """(the NAMED_VALUE_FLOAT values and HEARTBEAT custom modes in the file, BAD_DATA count)."""
    log = mavutil.mavlink_connection(str(path), dialect="common")
    out, bad = [], 0
    try:
        while (m := log.recv_msg()) is not None:
            if m.get_type() == "BAD_DATA":
                bad += 1
            elif m.get_type() == "HEARTBEAT":
                out.append(m.custom_mode)
            else:
                out.append(int(m.value))
    finally:
        log.close()
    return out, bad


class FakeFile:
    """A file that takes ``capacity`` bytes, then fails like a full disk (or an RLIMIT_FSIZE):
    the write that crosses it is cut short (a partial count), the next raises."""

    def __init__(self, capacity: int, err: int = errno.ENOSPC):
        self.data = bytearray()
        self.capacity = capacity
        self.err = err
        self.closed = False

    def write(self, b) -> int:
        room = self.capacity - len(self.data)
        if room <= 0:
            raise OSError(self.err, os.strerror(self.err))
        take = bytes(b[:room])
        self.data += take
        return len(take)

    def truncate(self, n: int) -> None:
        del self.data[n:]

    def close(self) -> None:
        self.closed = True


def whole_records(data: bytes) -> int:
    """How many records ``data`` holds, asserting it ends on a record boundary."""
    n, i = 0, 0
    while i < len(data):
        length = data[i + 8 + 1]  # stamp, then MAVLink 2: magic, payload length
        i += 8 + 12 + length
        n += 1
    assert i == len(data), "a torn record"
    return n


@pytest.mark.parametrize("err", [errno.ENOSPC, errno.EFBIG, errno.EIO])
def test_a_write_error_stops_logging_once_and_leaves_whole_records(tmp_path, err):
    fake = FakeFile(capacity=5000, err=err)
    w = TlogWriter(tmp_path / "x.tlog", opener=lambda _p: fake)
    reasons = []
    for k in range(2000):
        w.write(T0_US + k, frame(k))  # never raises
        if k % 50 == 49:
            reasons.append(w.flush())
    reasons.append(w.close())
    errors = [r for r in reasons if r]
    assert errors == [f"tlog stopped: {os.strerror(err)}"] and len(errors[0]) <= 50  # one STATUSTEXT
    assert not w.active and w.error == errors[0] and fake.closed
    kept = whole_records(bytes(fake.data))  # the partial write was cut back
    assert 0 < kept < 2000 and len(fake.data) <= 5000
    assert kept + w.lost == 2000  # each record either in the file or counted lost


def test_a_failure_inside_a_big_buffer_write_is_cut_back(tmp_path):
    """The buffer passes BUFFER_BYTES and is written by write() itself; the disk fills mid-way."""
    fake = FakeFile(capacity=tlog_mod.BUFFER_BYTES // 2 + 7)
    w = TlogWriter(tmp_path / "x.tlog", opener=lambda _p: fake)
    k = 0
    while w.active:
        w.write(T0_US + k, frame(k))
        k += 1
        assert k < 100_000
    assert fake.data == b""  # the first write failed part-way: nothing torn is left
    assert w.flush() is not None and w.flush() is None


def test_every_flush_ends_on_a_record_boundary_and_parses(tmp_path):
    path = tmp_path / "x.tlog"
    w = TlogWriter(path)
    n = 0
    for burst in range(20):
        for _ in range(37 * (burst + 1)):
            w.write(T0_US + n, frame(n))
            n += 1
        assert w.flush() is None
        assert whole_records(path.read_bytes()) == n  # what a SIGKILL now would leave
    w.close()
    values, bad = records(path)
    assert bad == 0 and values == list(range(n))


def test_rotation_keeps_every_file_under_the_limit_and_every_record_once(tmp_path):
    limit = 3000
    names = iter(f"log_{i:02d}.tlog" for i in range(1, 1000))
    w = TlogWriter(tmp_path / "log_00.tlog", max_bytes=limit, next_path=lambda: tmp_path / next(names))
    for k in range(1500):
        w.write(T0_US + k, frame(k))
        if k % 40 == 0:
            w.flush()
    assert w.close() is None
    assert len(w.paths) > 5 and w.paths == sorted(tmp_path.glob("*.tlog"))
    seen = []
    for p in w.paths:
        assert 0 < p.stat().st_size <= limit, (p, p.stat().st_size)
        values, bad = records(p)
        assert bad == 0
        seen += values
    assert seen == list(range(1500)) and w.messages == 1500 and w.lost == 0


def test_default_rotation_names_and_a_failing_next_file(tmp_path):
    opened = []

    def opener(p):
        if len(opened) == 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        opened.append(p)
        return open(p, "wb", buffering=0)  # noqa: SIM115

    w = TlogWriter(tmp_path / "a_i0.tlog", max_bytes=1000, opener=opener)
    for k in range(200):
        w.write(T0_US + k, frame(k))
    assert [p.name for p in opened] == ["a_i0.tlog", "a_i0_r1.tlog"]
    assert not w.active and "No space left on device" in w.flush()
    assert w.close() is None  # reported once
    for p in opened:
        assert records(p)[1] == 0


def test_tlog_path_names_follow_the_scheme(tmp_path):
    import time

    t = time.struct_time((2026, 1, 10, 12, 30, 5, 5, 10, 0))
    first = tlog_mod.tlog_path(tmp_path, 3, t)
    assert first.name == "2026-01-10_12-30-05_i3.tlog"
    first.write_bytes(b"")
    assert tlog_mod.tlog_path(tmp_path, 3, t).name == "2026-01-10_12-30-05_i3_1.tlog"


@pytest.mark.parametrize("value", ["0", "-1", "0.001", "nan", "inf"])
def test_a_bad_log_max_mb_is_a_clear_error(value, capsys):
    from autopilot.__main__ import main

    assert main(["--log-max-mb", value, "--no-log", "--duration", "0"]) == 2
    assert "--log-max-mb" in capsys.readouterr().err


def test_a_total_limit_deletes_the_oldest_files_and_keeps_the_newest_records(tmp_path):
    limit, total = 3000, 10_000
    names = iter(f"log_{i:02d}.tlog" for i in range(1, 1000))
    other = tmp_path / "someone_else.tlog"
    other.write_bytes(b"x" * 50_000)  # not this writer's: never deleted
    w = TlogWriter(
        tmp_path / "log_00.tlog", max_bytes=limit, next_path=lambda: tmp_path / next(names), max_total_bytes=total
    )
    for k in range(1500):
        w.write(T0_US + k, frame(k))
        if k % 40 == 0:
            w.flush()
    assert w.close() is None
    mine = sorted(p for p in tmp_path.glob("log_*.tlog"))
    assert mine == w.paths and w.deleted > 5 and other.exists()
    assert sum(p.stat().st_size for p in mine) <= total
    seen = []
    for p in mine:
        values, bad = records(p)
        assert bad == 0
        seen += values
    assert seen == list(range(1500 - len(seen), 1500))  # the newest records, none twice, none missing between


@pytest.mark.parametrize("args", [["--log-max-total-mb", "1"], ["--log-max-mb", "1", "--log-max-total-mb", "1.5"]])
def test_a_bad_log_max_total_mb_is_a_clear_error(args, capsys):
    from autopilot.__main__ import main

    assert main([*args, "--no-log", "--duration", "0"]) == 2
    assert "--log-max-total-mb" in capsys.readouterr().err


def test_a_total_limit_needs_a_file_limit(tmp_path):
    with pytest.raises(ValueError):
        TlogWriter(tmp_path / "a.tlog", max_total_bytes=10_000)
