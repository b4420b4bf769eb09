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
- paused: time frozen, the current state is re-sent every ``IDLE_RESEND_S``; a pause whose
  owner stopped heartbeating ends at the next heartbeat tick (``link.release_stale_pause``,
  :mod:`simulator.pause_lease`).

Real time: the simulator steps at the exchange rate times SIM_SPEED from the wall clock, sends
the state every exchange, and applies the newest reply not older than the last one applied (the
last command is held meanwhile).

Both loops collect garbage through :class:`GcPacer` right after a state went out (the processes
switch the automatic collector off after start-up, :func:`gc_after_startup`). Process tuning
shared with ``sitl-autopilot``: :func:`pin_cpu` (``--cpu``), :func:`set_rt_priority`
(``--rt-priority``), :func:`tighten_timer_slack` (real-time modes).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from sitl_common.process_tuning import GcPacer
from sitl_common.wall_clock import WallClock

RESEND_S = 0.010  # bounded wait for the reply before re-sending the same state
MAX_RESEND_S = 0.040  # later re-sends of the same state back off to this
IDLE_RESEND_S = 0.025  # no live autopilot, or paused: keep the peer fed at a low rate
PEER_ALIVE_S = 1.0  # a reply within this wall time means the autopilot is alive
HEARTBEAT_S = 1.0
REANCHOR_LAG_S = 0.2  # behind the speed schedule by more than this: do not try to catch up


MonotonicClock = WallClock  # the wall clock of production runs (sitl_common.wall_clock)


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
        if first and s.battery_due():  # a few per simulated second, not per exchange
            self.link.send_battery(s.battery_reading())


def _drain(link, session) -> None:
    """Operator messages of the session (failed scheduled change, diverged physics) as STATUSTEXT."""
    while session.messages:
        link.send_statustext(session.messages.pop(0))


def _apply(link, session, reply) -> None:
    problem = session.apply_actuators(reply.controls, reply.layout)
    if problem is not None:
        link.send_statustext(problem)


def _heartbeat(link, session, now: float, due: float) -> float:
    """The 1 Hz housekeeping of both loops (once per wall second, not per exchange): a pause whose
    owner went silent ends, HEARTBEAT to everyone; returns when the next one is due."""
    link.release_stale_pause(now)
    link.send_heartbeat(now, session.paused)
    return max(due + HEARTBEAT_S, now + 0.5 * HEARTBEAT_S)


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
            next_heartbeat = _heartbeat(link, session, now, next_heartbeat)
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
        replies = link.receive(max(timeout, 0.0), now)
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
            stats.stale += len(link.receive(min(target - now, IDLE_RESEND_S), now))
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
            next_heartbeat = _heartbeat(link, session, now, next_heartbeat)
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
        replies = link.receive(max(timeout, 0.0), now)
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
