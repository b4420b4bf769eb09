"""Handler failures of a process's MAVLink side: counted, their traceback written to stderr, never
sent over the network (an exception's text is for the developer; the sender gets a fixed reason).

The same failure repeated by a hostile stream must not flood stderr: each key (e.g. the message
type) prints at most once per ``repeat_s`` of the caller's wall clock; the count covers all."""

from __future__ import annotations

import sys
import traceback

MAX_KEYS = 256  # distinct keys remembered (then forgotten all at once: a burst of prints at worst)


class ErrorLog:
    """Args: ``prog`` (the line prefix), ``repeat_s`` [s], ``stream`` (default ``sys.stderr``)."""

    def __init__(self, prog: str, repeat_s: float = 10.0, stream=None):
        self.prog = prog
        self.repeat_s = float(repeat_s)
        self.stream = stream
        self.count = 0
        self._last: dict[str, float] = {}

    def report(self, key: str, exc: BaseException, now_s: float) -> None:
        """One failure of ``key`` at wall time ``now_s`` [s]."""
        self.count += 1
        last = self._last.get(key)
        if last is not None and now_s - last < self.repeat_s:
            return
        if len(self._last) >= MAX_KEYS:
            self._last.clear()
        self._last[key] = now_s
        stream = sys.stderr if self.stream is None else self.stream
        try:
            text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
            stream.write(f"{self.prog}: internal error handling {key} ({self.count} so far):\n{text}")
            stream.flush()
        except (OSError, ValueError):  # stderr closed or full: the count is still kept
            pass
