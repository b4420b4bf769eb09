"""The simulator's fixed-rate loops: lockstep (default) and real time, as separate functions.

The only place in ``simulator`` that reads the wall clock, through an injected ``clock`` with
``monotonic() -> float`` [s] (:class:`MonotonicClock` in production). Both loops return a
:class:`LoopStats` when ``stop()`` becomes true; every wait is bounded (<= ``IDLE_RESEND_S``) so a
stop request is seen within ~50 ms.

Lockstep (PX4's contract, with the field failures designed out):
- the simulator owns time; it advances one exchange only after the HIL_ACTUATOR_CONTROLS whose
  time_usec equals the current state's; older (stale) or other replies are ignored;
- the wait is bounded: with no matching reply after ``RESEND_S`` (10 ms) the same state (same
  time_usec) is sent again (further re-sends of it back off to ``MAX_RESEND_S``), so neither
  side can deadlock at start, at arming or after a restart;
  with no live autopilot (no reply for 1 s) it re-sends every ``IDLE_RESEND_S``, time frozen;
- SIM_SPEED (``session.speed``) caps the real-time factor; inf = as fast as possible. The pace
  is anchored to wall time and re-anchored after a pause, a speed change or a stall, so the
  factor does not decay or burst;
- paused: time frozen, the current state is re-sent every ``IDLE_RESEND_S``.

Real time: the simulator steps at the exchange rate times SIM_SPEED from the wall clock, sends
the state every exchange, and applies the newest reply not older than the last one applied (the
last command is held meanwhile).

Both loops collect garbage through :class:`GcPacer` right after a state went out (the processes
switch the automatic collector off after start-up, :func:`gc_after_startup`). Process tuning
shared with ``sitl-autopilot``: :func:`pin_cpu` (``--cpu``), :func:`set_rt_priority`
(``--rt-priority``), :func:`tighten_timer_slack` (real-time modes).
"""

from __future__ import annotations

import gc
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

RESEND_S = 0.010  # bounded wait for the reply before re-sending the same state
MAX_RESEND_S = 0.040  # later re-sends of the same state back off to this
IDLE_RESEND_S = 0.025  # no live autopilot, or paused: keep the peer fed at a low rate
PEER_ALIVE_S = 1.0  # a reply within this wall time means the autopilot is alive
HEARTBEAT_S = 1.0
REANCHOR_LAG_S = 0.2  # behind the speed schedule by more than this: do not try to catch up


GC_INTERVAL_S = 0.25  # manual young-generation collection period (the automatic GC is off)
GC_FULL_EVERY = 40  # every 40th manual collection is a full one (~10 s)
_PR_SET_TIMERSLACK = 29


# --- process tuning (shared by sitl-sim and sitl-autopilot) ---------------------------------
def gc_after_startup() -> None:
    """Move everything built at start-up (modules, compiled kernels, tables) out of the
    collector's reach and switch the automatic collector off: its pauses (up to ~80 ms for a
    full pass over numba's objects) landed inside control periods. The loop then collects the
    few young objects itself through :class:`GcPacer`, off the hot path."""
    gc.collect()
    gc.freeze()
    gc.disable()


class GcPacer:
    """Manual garbage collection at a wall-clock pace: call :meth:`maybe_collect` where a pause
    of a few hundred microseconds hurts least (right after a step or an exchange went out)."""

    def __init__(self, interval_s: float = GC_INTERVAL_S, full_every: int = GC_FULL_EVERY):
        self.interval_s = float(interval_s)
        self.full_every = max(1, int(full_every))
        self.next_s = -math.inf
        self.count = 0

    def maybe_collect(self, now_s: float) -> bool:
        if now_s < self.next_s or gc.isenabled():
            return False
        self.next_s = now_s + self.interval_s
        self.count += 1
        gc.collect(2 if self.count % self.full_every == 0 else 0)
        return True


def pin_cpu(spec: str | None, key: int = 0) -> int | None:
    """Pin this process to one CPU (``os.sched_setaffinity``); returns it, or None for no pinning.

    ``spec``: None / 'none', a CPU number among those this process may use, or 'auto': the
    ``key``-th allowed CPU modulo their count. Both processes of one lockstep pair pass the
    simulator's UDP port as ``key``, so 'auto' puts them on the same CPU (in lockstep they never
    compute at the same time, and a wake-up on the same CPU avoids a cross-CPU wake-up, the
    largest cost of an exchange on virtual machines) and spreads instances over the CPUs.
    Raises ValueError naming the problem for a CPU that is not available.
    """
    if spec is None or str(spec).lower() == "none":
        return None
    allowed = sorted(os.sched_getaffinity(0))
    if str(spec).lower() == "auto":
        cpu = allowed[int(key) % len(allowed)]
    else:
        try:
            cpu = int(spec)
        except ValueError:
            raise ValueError(f"--cpu must be a CPU number, 'auto' or 'none', got {spec!r}") from None
        if cpu not in allowed:
            raise ValueError(f"--cpu {cpu}: not one of the CPUs this process may use {allowed}")
    os.sched_setaffinity(0, {cpu})
    return cpu


def set_rt_priority(priority: int | None) -> None:
    """SCHED_FIFO at ``priority`` for this process (None: leave the scheduler alone).

    Raises ValueError for a priority outside the system's SCHED_FIFO range and PermissionError
    with what to do when the process may not use real-time scheduling."""
    if priority is None:
        return
    lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not lo <= int(priority) <= hi:
        raise ValueError(f"--rt-priority must be in {lo}..{hi} (SCHED_FIFO), got {priority}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except PermissionError:
        raise PermissionError(
            f"--rt-priority {priority}: SCHED_FIFO not permitted for this user (needs root, CAP_SYS_NICE "
            f"or an RLIMIT_RTPRIO >= {priority}, e.g. 'ulimit -r {priority}' or rtprio in limits.conf)"
        ) from None


def tighten_timer_slack() -> bool:
    """Timer slack 1 ns (prctl PR_SET_TIMERSLACK) so that select() wakes at its deadline, not up to
    50 us late (Linux's default slack for normal threads). False where unsupported."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


class MonotonicClock:
    """The wall clock of production runs."""

    @staticmethod
    def monotonic() -> float:
        return time.monotonic()


@dataclass
class LoopStats:
    exchanges: int = 0  # physics exchanges run
    resends: int = 0  # the same state sent again
    stale: int = 0  # replies ignored (time_usec not the current state's)
    overruns: int = 0  # real time: ticks that came too late
    wall_s: float = 0.0
    sim_s: float = 0.0

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else 0.0


class _Publisher:
    """Sends the current state; on a state's first send on the truth grid, truth as well."""

    def __init__(self, link, session, truth_every: int):
        self.link, self.session, self.truth_every = link, session, max(1, int(truth_every))
        self.meas = session.measure()

    def refresh(self) -> None:
        self.meas = self.session.measure()

    def send(self, first: bool) -> None:
        s = self.session
        on_grid = first and (s.step_index // s.steps_per_exchange) % self.truth_every == 0
        self.link.send_state(self.meas, to_clients=on_grid)
        if on_grid:
            self.link.send_truth(self.meas.time_usec // 1000, s.truth())


def _drain(link, session) -> None:
    """Operator messages of the session (failed scheduled change, diverged physics) as STATUSTEXT."""
    while session.messages:
        link.send_statustext(session.messages.pop(0))


def _apply(link, session, reply) -> None:
    problem = session.apply_actuators(reply.controls, reply.ideal_wrench)
    if problem is not None:
        link.send_statustext(problem)


def run_lockstep(link, session, clock, stop: Callable[[], bool], *, truth_every: int = 1) -> LoopStats:
    """Lockstep loop (see module docstring). ``truth_every``: publish truth every N exchanges."""
    stats = LoopStats()
    pub = _Publisher(link, session, truth_every)
    gc_pacer = GcPacer()
    start = now = clock.monotonic()
    next_heartbeat = now
    sent_at = -math.inf
    fresh = True  # the current state has not been sent yet
    repeats = 0  # re-sends of the current state
    last_reply = -math.inf
    anchor_wall, anchor_sim, anchor_speed = now, session.t_s, session.speed
    t_start = session.t_s
    while not stop():
        now = clock.monotonic()
        if now >= next_heartbeat:
            link.send_heartbeat(now)
            next_heartbeat = max(next_heartbeat + HEARTBEAT_S, now + 0.5 * HEARTBEAT_S)
        if fresh:
            repeats = 0
        if now - last_reply < PEER_ALIVE_S and not session.paused:
            # 10, 20, 40, 40 ... ms: quick recovery from a lost datagram, no duplicate flood
            # into an autopilot that is merely slow (a loaded machine, a JIT warm-up).
            interval = min(RESEND_S * (1 << min(repeats, 8)), MAX_RESEND_S)
        else:
            interval = IDLE_RESEND_S
        if fresh or now - sent_at >= interval:
            if not fresh:
                stats.resends += 1
                repeats += 1
            pub.send(fresh)
            fresh = False
            sent_at = now
            gc_pacer.maybe_collect(now)  # the autopilot is computing now: our pause costs nothing
        timeout = min(sent_at + interval, next_heartbeat) - now
        replies = link.receive(max(timeout, 0.0), now, session)
        if not replies:
            continue
        current = session.time_usec
        match = None
        for r in replies:
            if r.time_usec == current:
                match = r
            else:
                stats.stale += 1
        if match is None:
            continue
        first = last_reply == -math.inf
        if first:  # the real-time factor counts from the first exchange
            start, t_start = now, session.t_s
        last_reply = now
        _apply(link, session, match)
        if session.paused:
            continue  # time frozen; the same state goes out again at the idle rate
        if session.advance():
            stats.exchanges += 1
        _drain(link, session)
        pub.refresh()
        fresh = True
        # Speed cap: wall time must not run ahead of simulated time / speed.
        speed = session.speed
        if first or repeats or speed != anchor_speed or math.isinf(speed):
            # A stall (waiting for the autopilot) is not lag to catch up: pace from here.
            anchor_wall, anchor_sim, anchor_speed = clock.monotonic(), session.t_s, speed
            continue
        target = anchor_wall + (session.t_s - anchor_sim) / speed
        now = clock.monotonic()
        if now - target > REANCHOR_LAG_S:
            anchor_wall, anchor_sim = now, session.t_s
            continue
        while now < target and not stop():
            # Keep serving requests while waiting; a reply here is for no new state: ignore.
            stats.stale += len(link.receive(min(target - now, IDLE_RESEND_S), now, session))
            now = clock.monotonic()
    _finish(stats, session, start, clock, t_start)
    return stats


def _finish(stats: LoopStats, session, start: float, clock, t_start: float) -> None:
    stats.wall_s = clock.monotonic() - start
    stats.sim_s = session.t_s - t_start


def run_realtime(link, session, clock, stop: Callable[[], bool], *, truth_every: int = 1) -> LoopStats:
    """Real-time loop (see module docstring): wall-clock stepping, last command held."""
    stats = LoopStats()
    pub = _Publisher(link, session, truth_every)
    gc_pacer = GcPacer()
    start = now = clock.monotonic()
    t_start = session.t_s
    next_heartbeat = now
    next_tick = now
    last_applied = -1
    while not stop():
        now = clock.monotonic()
        if now >= next_heartbeat:
            link.send_heartbeat(now)
            next_heartbeat = max(next_heartbeat + HEARTBEAT_S, now + 0.5 * HEARTBEAT_S)
        if now >= next_tick:
            if session.paused:
                pub.send(False)
                next_tick = now + IDLE_RESEND_S
            else:
                if session.advance():
                    stats.exchanges += 1
                _drain(link, session)
                pub.refresh()
                pub.send(True)
                gc_pacer.maybe_collect(now)
                speed = session.speed
                period = 0.0 if math.isinf(speed) else session.exchange_period_s / speed
                next_tick += period
                if now - next_tick > REANCHOR_LAG_S:
                    stats.overruns += 1
                    next_tick = now + period
        timeout = min(next_tick, next_heartbeat) - clock.monotonic()
        replies = link.receive(max(timeout, 0.0), now, session)
        current = session.time_usec
        newest = None
        for r in replies:
            if last_applied <= r.time_usec <= current:
                newest, last_applied = r, r.time_usec
            else:
                stats.stale += 1
        if newest is not None:
            _apply(link, session, newest)
    _finish(stats, session, start, clock, t_start)
    return stats
