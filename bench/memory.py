"""Memory growth of ``sitl-sim`` and ``sitl-autopilot`` over a long simulated flight.

    .venv/bin/python bench/memory.py [--sim-s S] [--warmup-sim-s S] [--rate HZ]

Lockstep at ``--speed max``, the autopilot logging its .tlog (to a temporary directory), the
vehicle armed and hovering after a takeoff, telemetry streaming to a pymavlink ground station.
RSS (VmRSS from /proc/PID/status) of each process is sampled every ~0.25 s of wall time along
with the simulated time; growth = RSS at the end of the flight - RSS once ``warmup_sim_s`` of
simulated time has passed (imports, JIT caches, first allocations and buffers are warm by then).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from sitl_procs import progress, rss_mb, start_pair, take_off  # noqa: E402

SAMPLE_S = 0.25


def growth_after_warmup(samples: list[tuple[float, float]], warmup_sim_s: float) -> tuple[float, float, float]:
    """(baseline, end, growth) [MB] of (sim time [s], RSS [MB]) samples; NaN when too few."""
    valid = [(t, r) for t, r in samples if math.isfinite(t) and math.isfinite(r)]
    after = [r for t, r in valid if t >= warmup_sim_s]
    if len(after) < 2:
        return math.nan, math.nan, math.nan
    return after[0], after[-1], after[-1] - after[0]


def measure_memory(
    sim_s: float = 600.0, warmup_sim_s: float = 60.0, rate_hz: float = 250.0, wall_limit_s: float = 240.0
) -> dict:
    """One long lockstep flight; per-process RSS growth after warm-up [MB] and the max of both."""
    pair = start_pair(rate_hz, log=True, sim_duration_s=sim_s)
    sim_samples, ap_samples = [], []
    t0 = time.monotonic()
    try:
        take_off(pair)
        gcs = pair.gcs
        next_report = warmup_sim_s
        while pair.sim.poll() is None and time.monotonic() - t0 < wall_limit_s:
            gcs.poll(SAMPLE_S)
            t = gcs.sim_time_s()
            sim_samples.append((t, rss_mb(pair.sim.pid)))
            ap_samples.append((t, rss_mb(pair.autopilot.pid)))
            if t >= next_report:
                progress(
                    f"  memory: t = {t:.0f} s simulated, RSS sim {sim_samples[-1][1]:.1f} MB, "
                    f"autopilot {ap_samples[-1][1]:.1f} MB"
                )
                next_report += 120.0
        wall = time.monotonic() - t0
        tlog_bytes = sum(p.stat().st_size for p in pair.procs.tlogs())
    finally:
        summary = pair.stop()
        shutil.rmtree(pair.workdir, ignore_errors=True)
    sim_base, sim_end, sim_growth = growth_after_warmup(sim_samples, warmup_sim_s)
    ap_base, ap_end, ap_growth = growth_after_warmup(ap_samples, warmup_sim_s)
    flown = max((t for t, _ in sim_samples if math.isfinite(t)), default=0.0)
    return {
        "sim_s_flown": flown,
        "wall_s": wall,
        "warmup_sim_s": warmup_sim_s,
        "rss_mb_sim_start": sim_base,
        "rss_mb_sim_end": sim_end,
        "rss_growth_mb_sim": sim_growth,
        "rss_mb_autopilot_start": ap_base,
        "rss_mb_autopilot_end": ap_end,
        "rss_growth_mb_autopilot": ap_growth,
        "rss_growth_mb": max(sim_growth, ap_growth),
        "tlog_mb": tlog_bytes / 1e6,
        **summary,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-s", type=float, default=600.0)
    ap.add_argument("--warmup-sim-s", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=250.0)
    args = ap.parse_args(argv)
    progress(f"memory: {args.sim_s:g} s simulated flight at {args.rate:g} Hz, logging on")
    for k, v in measure_memory(args.sim_s, args.warmup_sim_s, args.rate).items():
        print(f"  {k:26s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
