"""The autopilot's ``.tlog``: every message of the ground-side links, both directions, as
8-byte big-endian unix microseconds + the raw packet (the format mavlogdump.py and MAVExplorer read).

What it guarantees (docs/architecture.md, "The .tlog"):

- whole records only: records are gathered in a buffer of whole records and go to the file by
  :meth:`TlogWriter.flush` (the loop calls it every ``TLOG_FLUSH_S`` of wall time, and
  :meth:`TlogWriter.write` when the buffer passes ``BUFFER_BYTES``), one ``write()`` of whole
  records; a write that fails part-way is cut back to the last flush's end (``ftruncate``), so no
  torn record is ever left in the middle of a file. After a SIGKILL the file holds whole records
  up to the last flush (at most a torn last one if the kernel stopped a write in the middle);
- rotation: with ``max_bytes`` a file never grows beyond it; the record that would cross it
  starts the next file (``next_path()``, the same naming scheme, :func:`tlog_path`); with
  ``max_total_bytes`` too, each rotation deletes this writer's oldest files (never anyone
  else's) until the ones kept, with the new file at its largest, total at most that: the log
  of a long run is bounded (the newest records are kept, as a flight recorder does);
- a write error (EFBIG from RLIMIT_FSIZE, ENOSPC, EIO, any OSError; also when opening the next
  file) never raises: logging stops, the file is cut back to whole records and closed, and the
  reason is returned once by the next :meth:`flush` (the loop sends it as one STATUSTEXT) or
  :meth:`close`. The vehicle keeps flying.
"""

from __future__ import annotations

import errno
import os
import struct
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

_STAMP = struct.Struct(">Q")
BUFFER_BYTES = 1 << 16  # a buffer this full goes to the file at once (bounds memory between flushes)


class RawFile(Protocol):
    """What the writer needs of a file (an unbuffered binary file; tests hand it failing ones)."""

    def write(self, data: bytes | bytearray, /) -> int | None: ...

    def truncate(self, size: int, /) -> int: ...

    def close(self) -> None: ...


def _open_raw(path: Path) -> RawFile:
    """An unbuffered binary file: each :meth:`write` is one system call."""
    return open(path, "wb", buffering=0)  # noqa: SIM115 (closed by TlogWriter)


class TlogWriter:
    """Buffered in whole records (module docstring); :meth:`flush` regularly, :meth:`close` at exit.

    Args:
        path: the first file (opened here: OSError if it cannot be, nothing else ever raises).
        max_bytes: rotate before a file would exceed this many bytes (None: never).
        max_total_bytes: with ``max_bytes``, delete the oldest files at a rotation so that all
            files kept total at most this many bytes (None: keep every file).
        next_path: the next file's path at a rotation (default: ``<first stem>_r<k>.tlog``).
        opener: ``path -> file`` with ``write(bytes) -> int``, ``truncate(int)``, ``close()``
            (default: an unbuffered ``open``; tests pass a failing one).

    Attributes: ``path`` (current file), ``paths`` (every file kept, in order), ``deleted``
    (files deleted for ``max_total_bytes``), ``messages`` (records accepted), ``lost`` (records
    dropped by a failure and after it), ``error`` (why logging stopped, or None).
    """

    def __init__(
        self,
        path: str | Path,
        max_bytes: int | None = None,
        next_path: Callable[[], Path] | None = None,
        opener: Callable[[Path], RawFile] = _open_raw,
        max_total_bytes: int | None = None,
    ):
        if max_total_bytes is not None and (max_bytes is None or max_total_bytes < 2 * max_bytes):
            raise ValueError("max_total_bytes needs max_bytes and at least twice it")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.paths = [self.path]
        self._first = self.path
        self.max_bytes = None if max_bytes is None else int(max_bytes)
        self._next_path = next_path or self._numbered
        self._opener = opener
        self._f: RawFile | None = opener(self.path)
        self._buf = bytearray()
        self._buf_records = 0
        self._file_bytes = 0  # bytes of whole records in the current file
        self._room: float = float("inf") if self.max_bytes is None else self.max_bytes  # for buffer + file
        self.max_total_bytes = None if max_total_bytes is None else int(max_total_bytes)
        self._sizes: dict[Path, int] = {}  # closed files kept: their sizes
        self.deleted = 0
        self.messages = 0
        self.lost = 0
        self.error: str | None = None
        self._report_pending = False

    @property
    def active(self) -> bool:
        return self._f is not None

    def write(self, t_us: int, buf: bytes) -> None:
        """One record (stamp ``t_us`` [us since the epoch], one packed frame)."""
        if self._f is None:
            self.lost += 1
            return
        record = _STAMP.pack(t_us & 0xFFFFFFFFFFFFFFFF) + buf
        if len(self._buf) + len(record) > self._room:
            self._rotate()
            if self._f is None:
                self.lost += 1
                return
        self._buf += record
        self._buf_records += 1
        self.messages += 1
        if len(self._buf) >= BUFFER_BYTES:
            self._write_out()

    def flush(self) -> str | None:
        """The buffer to the file; returns the failure reason once, the first time after logging
        stopped (for one STATUSTEXT), else None."""
        if self._f is not None:
            self._write_out()
        if self._report_pending:
            self._report_pending = False
            return self.error
        return None

    def close(self) -> str | None:
        """Flush and close; returns a failure reason not yet reported (as :meth:`flush`)."""
        reason = self.flush()
        if self._f is not None:
            try:
                self._f.close()
            except OSError as exc:
                self._fail(exc)
                reason = self.flush()
            self._f = None
        return reason

    # ------------------------------------------------------------------ internals
    def _write_out(self) -> None:
        buf, f = self._buf, self._f
        if not buf or f is None:  # nothing to write (after a failure the buffer is empty too)
            return
        done = 0
        try:
            while done < len(buf):  # one write, unless the kernel takes only part of it
                n = f.write(buf if done == 0 else buf[done:])
                if not n:  # a file that accepts nothing is as good as full
                    raise OSError(errno.EIO, "write accepted no bytes")
                done += n
        except OSError as exc:
            self._fail(exc)
            return
        self._file_bytes += done
        if self.max_bytes is not None:
            self._room = self.max_bytes - self._file_bytes
        self._buf = bytearray()
        self._buf_records = 0

    def _rotate(self) -> None:
        self._write_out()
        if self._f is None or self.max_bytes is None:  # stopped; or no size limit, never rotated
            return
        try:
            path = Path(self._next_path())
            new = self._opener(path)
        except OSError as exc:
            self._fail(exc)
            return
        old, self._f = self._f, new
        try:
            old.close()
        except OSError:
            pass  # unbuffered: everything was written already
        self._sizes[self.path] = self._file_bytes
        self.path = path
        self.paths.append(path)
        self._file_bytes = 0
        self._room = self.max_bytes
        if self.max_total_bytes is not None:
            self._trim()

    def _trim(self) -> None:
        """Delete the oldest closed files until the kept ones plus the current one at its largest
        fit max_total_bytes (a file that cannot be deleted is kept and counted no further)."""
        limit, total = self.max_bytes, self.max_total_bytes
        if limit is None or total is None:
            return
        while len(self.paths) > 1 and sum(self._sizes.values()) + limit > total:
            oldest = self.paths.pop(0)
            self._sizes.pop(oldest, None)
            try:
                oldest.unlink()
                self.deleted += 1
            except OSError:
                pass

    def _fail(self, exc: OSError) -> None:
        """Stop logging: cut the file back to whole records, close it, keep the reason."""
        why = os.strerror(exc.errno) if exc.errno else str(exc)
        self.error = f"tlog stopped: {why}"  # short: one STATUSTEXT (the loop names the file on stderr)
        self._report_pending = True
        self.lost += self._buf_records
        self._buf = bytearray()
        self._buf_records = 0
        f, self._f = self._f, None
        if f is None:
            return
        try:
            f.truncate(self._file_bytes)  # drop a partly written flush: whole records only
        except (OSError, ValueError):
            pass
        try:
            f.close()
        except (OSError, ValueError):
            pass

    def _numbered(self) -> Path:
        first = self._first
        k = len(self.paths) + self.deleted
        path = first.with_name(f"{first.stem}_r{k}.tlog")
        while path.exists():
            k += 1
            path = first.with_name(f"{first.stem}_r{k}.tlog")
        return path


def tlog_path(log_dir: str | Path, instance: int, local_time: time.struct_time) -> Path:
    """``<log_dir>/<YYYY-mm-dd_HH-MM-SS>_i<N>.tlog``, with a numeric suffix if it exists."""
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S", local_time)
    base = Path(log_dir) / f"{stamp}_i{instance}"
    path = base.with_suffix(".tlog")
    k = 1
    while path.exists():
        path = Path(f"{base}_{k}.tlog")
        k += 1
    return path
