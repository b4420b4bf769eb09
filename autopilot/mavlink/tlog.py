"""The autopilot's ``.tlog``: every message of the ground-side links, both directions, as
8-byte big-endian unix microseconds + the raw packet (the format mavlogdump.py and MAVExplorer read)."""

from __future__ import annotations

import struct
import time
from pathlib import Path

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Buffered; call :meth:`flush` regularly and :meth:`close` at exit."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb", buffering=1 << 16)  # noqa: SIM115 (closed by close())
        self.messages = 0

    def write(self, t_us: int, buf: bytes) -> None:
        if self._f is None:
            return
        self._f.write(_STAMP.pack(t_us & 0xFFFFFFFFFFFFFFFF) + buf)  # one record, one write
        self.messages += 1

    def flush(self) -> None:
        if self._f is not None:
            self._f.flush()

    def close(self) -> None:
        if self._f is not None:
            self._f.flush()
            self._f.close()
            self._f = None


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
