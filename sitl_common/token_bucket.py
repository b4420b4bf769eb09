"""A token bucket: at most ``rate_per_s`` events per second on average, ``burst`` at once.

Pure (the caller passes its clock reading), so a link can bound the work it does for senders it
does not trust without a clock of its own.
"""

from __future__ import annotations


class TokenBucket:
    """Ask :meth:`allows` before the work, pay with :meth:`spend` after it (the cost may be
    known only then, e.g. the frames a datagram held; the balance may go negative, so a large
    piece of work is paid for by a later wait)."""

    __slots__ = ("rate_per_s", "burst", "_tokens", "_t_s")

    def __init__(self, rate_per_s: float, burst: float):
        if not (rate_per_s > 0.0 and burst >= 1.0):
            raise ValueError(f"token bucket needs rate > 0 and burst >= 1, got {rate_per_s}, {burst}")
        self.rate_per_s = rate_per_s
        self.burst = burst
        self._tokens = float(burst)
        self._t_s = -float("inf")

    def allows(self, now_s: float) -> bool:
        """True if at least one token is left at ``now_s`` [s, monotonic; earlier readings than
        the latest are taken as the latest]."""
        if now_s > self._t_s:
            self._tokens = min(self.burst, self._tokens + (now_s - self._t_s) * self.rate_per_s)
            self._t_s = now_s
        return self._tokens >= 1.0

    def wait_s(self, now_s: float) -> float:
        """Seconds from ``now_s`` until a token is left (0 when one is now)."""
        if self.allows(now_s):
            return 0.0
        return (1.0 - self._tokens) / self.rate_per_s

    def spend(self, n: float = 1.0) -> None:
        self._tokens -= n
