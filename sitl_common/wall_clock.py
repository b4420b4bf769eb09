"""The production wall clock of both processes: the one place outside tests and tools that reads
the system time. Each loop takes a clock as an argument (tests inject a fake one); this is the
one they are given in production. Never simulated time."""

from __future__ import annotations

import time


class WallClock:
    """``monotonic()`` [s], ``unix_us()`` [us since the epoch: signing timestamps], ``local_time()``
    (log file names)."""

    @staticmethod
    def monotonic() -> float:
        return time.monotonic()

    @staticmethod
    def unix_us() -> int:
        return time.time_ns() // 1000

    @staticmethod
    def local_time() -> time.struct_time:
        return time.localtime()
