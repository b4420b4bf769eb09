"""Wall-clock timing of the autopilot's control loop (measured by the loop, published by the node)."""

from __future__ import annotations

import math


class LoopTiming:
    """Wall-clock timing of the control steps: the step period [us] (time between the starts of
    consecutive control steps), missed deadlines, and the busy share of the wall time.

    :meth:`step` per control step and :meth:`busy` per handled exchange / step cost a list append
    and an add; :meth:`window` (once per REPORT_S) sorts the window's periods. The whole run's
    periods go into 1-us bins (up to HIST_US) for the exit summary, so memory stays constant.
    In wall-clock mode the period error |period - 1/rate| is the loop's jitter.
    """

    REPORT_S = 1.0
    HIST_US = 20000
    GAP_US = 1e6

    def __init__(self, period_s: float, start_s: float):
        self.period_us = period_s * 1e6
        self._last: float | None = None
        self._periods: list[float] = []
        self._window_start = start_s
        self._busy_s = 0.0
        self._missed = 0
        self._hist = [0] * (self.HIST_US + 1)
        self.max_us = 0.0
        self.steps = 0
        self.missed_total = 0
        self.latest: dict | None = None  # the last window's figures

    def step(self, wall_s: float) -> None:
        last = self._last
        self._last = wall_s
        if last is None:
            return
        us = (wall_s - last) * 1e6
        if us > self.GAP_US:  # time stood still (paused simulator, no simulator): not a period
            return
        self._periods.append(us)
        self.steps += 1
        self._hist[min(int(us), self.HIST_US)] += 1
        if us > self.max_us:
            self.max_us = us

    def busy(self, seconds: float) -> None:
        self._busy_s += seconds

    def missed(self, n: int) -> None:
        self._missed += n
        self.missed_total += n

    def window(self, wall_s: float) -> dict | None:
        """The figures of the window that ended, once per REPORT_S; else None. Keys: p50_us,
        p99_us, max_us, jit99_us (p99 of |period - 1/rate|), missed, load (busy share, 0-1)."""
        span = wall_s - self._window_start
        if span < self.REPORT_S:
            return None
        periods = sorted(self._periods)
        nominal = self.period_us
        errors = sorted(abs(p - nominal) for p in periods)
        out = {
            "p50_us": _quantile(periods, 0.5),
            "p99_us": _quantile(periods, 0.99),
            "max_us": periods[-1] if periods else math.nan,
            "jit99_us": _quantile(errors, 0.99),
            "missed": self._missed,
            "load": min(1.0, self._busy_s / span),
            "n": len(periods),
        }
        self._periods = []
        self._busy_s = 0.0
        self._missed = 0
        self._window_start = wall_s
        self.latest = out
        return out

    def summary(self) -> dict:
        """The whole run: p50/p99 [us] from the 1-us histogram, exact max, missed deadlines."""
        n = sum(self._hist)
        out = {
            "p50_us": math.nan,
            "p99_us": math.nan,
            "max_us": self.max_us if n else math.nan,
            "missed": self.missed_total,
            "n": n,
        }
        if n:
            marks = {"p50_us": 0.5 * (n - 1), "p99_us": 0.99 * (n - 1)}
            seen = 0
            for us, count in enumerate(self._hist):
                seen += count
                for key, mark in list(marks.items()):
                    if seen > mark:
                        out[key] = float(us)
                        del marks[key]
                if not marks:
                    break
        return out


def _quantile(sorted_values: list, q: float) -> float:
    if not sorted_values:
        return math.nan
    return sorted_values[min(len(sorted_values) - 1, int(round(q * (len(sorted_values) - 1))))]
