"""The machine's own timer floor: how steadily a bare loop with no work wakes at 500 Hz here.

    .venv/bin/python bench/timer_floor.py [--rate HZ] [--duration S]

Two probes, run side by side (one per core, each in its own process) for the same window as the
autopilot's real-time run, so that the autopilot's jitter can be read against what the machine
gives a loop that does nothing:

- ``python``: the autopilot's wake mechanics without the autopilot: ``select()`` on a bound UDP
  socket with the timeout to the next absolute deadline, timer slack 1 ns, deadlines on a fixed
  grid (a late wake-up skips the missed ones, as the autopilot does).
- ``c``: ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`` in a C program compiled here with
  ``cc`` (skipped with a message when there is no C compiler): no interpreter at all.

Each records its wake-up times and the statistics are those of :func:`realtime_jitter.jitter_of_arrivals`
(|interval - period|). A long interval in the C probe is the operating system or the hypervisor
not running the process (on a virtual machine: the vCPU descheduled), which no user-space loop
can prevent.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))

from realtime_jitter import jitter_of_arrivals  # noqa: E402

_C_SOURCE = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
/* argv: period_ns duration_s; prints one wake-up time [ns, CLOCK_MONOTONIC] per line */
int main(int argc, char **argv) {
    long long period = atoll(argv[1]);
    double duration = atof(argv[2]);
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    long long start = ts.tv_sec * 1000000000LL + ts.tv_nsec, next = start + period;
    long long end = start + (long long)(duration * 1e9);
    size_t cap = (size_t)(duration * 1e9 / period) + 16, n = 0;
    long long *wakes = malloc(cap * sizeof *wakes);
    while (n < cap) {
        ts.tv_sec = next / 1000000000LL;
        ts.tv_nsec = next % 1000000000LL;
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
        clock_gettime(CLOCK_MONOTONIC, &ts);
        long long now = ts.tv_sec * 1000000000LL + ts.tv_nsec;
        wakes[n++] = now;
        if (now >= end) break;
        while (next <= now) next += period;
    }
    for (size_t i = 0; i < n; i++) printf("%lld\n", wakes[i]);
    return 0;
}
"""


def python_probe(rate_hz: float, duration_s: float) -> list[float]:
    """Wake-up times [s, monotonic] of a select() loop on absolute deadlines (no work done)."""
    import select
    import socket
    import time

    from sitl_common.process_tuning import tighten_timer_slack

    tighten_timer_slack()
    period = 1.0 / rate_hz
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    wakes: list[float] = []
    start = time.monotonic()
    deadline = start + period
    end = start + duration_s
    while True:
        now = time.monotonic()
        if now < deadline:
            select.select((sock,), (), (), deadline - now)
            continue
        wakes.append(now)
        if now >= end:
            break
        while deadline <= now:
            deadline += period
    sock.close()
    return wakes


def _start_c_probe(rate_hz: float, duration_s: float, workdir: Path):
    """The C probe as a running process, or (None, reason) when it cannot be built."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None, "no C compiler (cc) on this machine"
    src, exe = workdir / "timer_floor.c", workdir / "timer_floor"
    src.write_text(_C_SOURCE)
    built = subprocess.run([cc, "-O2", "-o", str(exe), str(src)], capture_output=True, text=True)
    if built.returncode != 0:
        return None, f"cc failed: {built.stderr.strip()[:200]}"
    period_ns = int(round(1e9 / rate_hz))
    return subprocess.Popen([str(exe), str(period_ns), f"{duration_s:g}"], stdout=subprocess.PIPE, text=True), None


def measure_timer_floor(rate_hz: float = 500.0, duration_s: float = 60.0) -> dict:
    """Both probes at once for ``duration_s``; ``{'python': stats, 'c': stats or {'skipped': why}}``
    with the statistics of :func:`jitter_of_arrivals` ([ms]) and ``max_interval_periods``."""
    period = 1.0 / rate_hz
    with tempfile.TemporaryDirectory(prefix="difftraj-floor-") as tmp:
        c_proc, c_reason = _start_c_probe(rate_hz, duration_s, Path(tmp))
        py = subprocess.run(
            [
                sys.executable,
                str(Path(__file__).resolve()),
                "--probe",
                "--rate",
                f"{rate_hz:g}",
                "--duration",
                f"{duration_s:g}",
            ],
            capture_output=True,
            text=True,
            timeout=duration_s + 60.0,
            cwd=str(BENCH.parent),
            env=dict(os.environ, PYTHONPATH=str(BENCH.parent)),
        )
        if py.returncode != 0:
            raise RuntimeError(f"python timer probe failed: {py.stderr.strip()[-500:]}")
        out = {"python": _stats(json.loads(py.stdout), period)}
        if c_proc is None:
            out["c"] = {"skipped": c_reason}
        else:
            text, _ = c_proc.communicate(timeout=duration_s + 60.0)
            out["c"] = _stats([int(line) * 1e-9 for line in text.split()], period)
    return out


def _stats(wakes_s: list[float], period_s: float) -> dict:
    s = jitter_of_arrivals(wakes_s, period_s)
    s["max_interval_periods"] = s["max_interval_ms"] * 1e-3 / period_s
    return s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--probe", action="store_true", help=argparse.SUPPRESS)  # the child: print wake times
    args = ap.parse_args(argv)
    if args.probe:
        print(json.dumps(python_probe(args.rate, args.duration)))
        return 0
    for name, s in measure_timer_floor(args.rate, args.duration).items():
        print(f"{name}:")
        for k, v in s.items():
            print(f"  {k:24s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
