"""Process tuning shared by ``sitl-sim`` and ``sitl-autopilot``: garbage collection off the hot
path (:func:`gc_after_startup`, :class:`GcPacer`), CPU pinning (``--cpu``), SCHED_FIFO
(``--rt-priority``) and timer slack for the real-time loops. No physics, no MAVLink."""

from __future__ import annotations

import gc
import math
import os

GC_INTERVAL_S = 0.25  # manual young-generation collection period (the automatic GC is off)
GC_FULL_EVERY = 40  # every 40th manual collection is a full one (~10 s)
_PR_SET_TIMERSLACK = 29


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
