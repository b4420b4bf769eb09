"""One sensor's timing and failure: its sample grid, its latency (a delay line of truth
samples) and its injected failure, around a pure model (:mod:`imu`, :mod:`mag`, :mod:`baro`,
:mod:`gps`) that turns a truth sample into a reading.

Pure: no sockets, no clocks. Time is the session's physics step index (an integer), so a rate
lands on the physics grid: a sensor at rate f is due at the first exchange at or after each
multiple of ``physics_rate / f`` steps (a 100 Hz compass with 4 ms exchanges: 12, 8, 12, 8 ms
apart, 100 Hz on average).
"""

from __future__ import annotations

from collections import deque

from simulator.sensors import failures as F


class Channel:
    """Args:
    unit: the FAILURE_UNIT_* code (:mod:`simulator.sensors.failures`).
    model: has ``measure(truth, dt_s, rng)``, ``garbage(rng)``, ``wrong(value)``.
    rng_noise, rng_fail: numpy Generators (the model's noise; garbage and intermittence).
    physics_rate_hz: steps per second of the step index.
    initial: the reading held before the first sample.
    """

    def __init__(self, unit: int, model, rng_noise, rng_fail, physics_rate_hz: float, initial):
        self.unit = unit
        self.model = model
        self.rng_noise, self.rng_fail = rng_noise, rng_fail
        self.physics_rate_hz = float(physics_rate_hz)
        self.value = initial  # the latest reading, held between samples
        self.failure = F.OK
        self.period_steps = 1
        self.lag_steps = 0
        self.next_step = 0
        self.last_step: int | None = None
        self._line: deque = deque()  # (step, truth), oldest first, while a latency is in force
        self._delay_steps = 0
        self.delayed = False  # a latency is in force: the truth must be given at every exchange

    def set_rate(self, rate_hz: float, min_steps: int = 1) -> None:
        """Sample at ``rate_hz`` [Hz] (at least every ``min_steps``: the exchange)."""
        self.period_steps = max(int(min_steps), int(round(self.physics_rate_hz / float(rate_hz))))
        self._refresh()

    def set_lag(self, lag_s: float) -> None:
        self.lag_steps = int(round(float(lag_s) * self.physics_rate_hz))
        self._refresh()

    def set_failure(self, failure_type: int) -> None:
        self.failure = failure_type
        self._refresh()

    def _refresh(self) -> None:
        extra = F.DELAYED_S[self.unit] if self.failure == F.DELAYED else 0.0
        self._delay_steps = self.lag_steps + int(round(extra * self.physics_rate_hz))
        self.delayed = self._delay_steps > 0
        if not self.delayed:
            self._line.clear()

    def due(self, step: int) -> bool:
        """``sample`` has something to do at ``step`` (a sample is due, or the delay line records)."""
        return step >= self.next_step or self.delayed

    def sample(self, step: int, truth) -> bool:
        """Take the truth at ``step``; True when a fresh reading (``self.value``) came of it."""
        delay = self._delay_steps
        line = self._line
        if delay:
            line.append((step, truth))
        if step < self.next_step:
            return False
        period = self.period_steps * (F.SLOW_FACTOR if self.failure == F.SLOW else 1)
        self.next_step = (step // period + 1) * period
        last = self.last_step
        dt_s = (step - last if last is not None and step > last else period) / self.physics_rate_hz
        self.last_step = step
        if delay:
            target = step - delay
            while len(line) > 1 and line[1][0] <= target:
                line.popleft()
            truth = line[0][1]  # the newest sample at least `delay` old (the oldest while filling)
        f = self.failure
        if f == F.OK or f == F.DELAYED or f == F.SLOW:
            self.value = self.model.measure(truth, dt_s, self.rng_noise)
            return True
        if f == F.OFF:
            return False
        if f == F.INTERMITTENT:
            if self.rng_fail.random() < F.INTERMITTENT_DROP:
                return False
            self.value = self.model.measure(truth, dt_s, self.rng_noise)
            return True
        if f == F.STUCK:
            return True  # the held reading again
        if f == F.GARBAGE:
            self.value = self.model.garbage(self.rng_fail)
            return True
        self.value = self.model.wrong(self.model.measure(truth, dt_s, self.rng_noise))  # WRONG
        return True
