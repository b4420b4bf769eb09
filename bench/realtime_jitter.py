"""Loop-period jitter of the autopilot in real-time (wall-clock) mode, seen from a ground station.

    .venv/bin/python bench/realtime_jitter.py [--rate HZ] [--duration S]

``sitl-sim --realtime`` (wall-clock stepping at the exchange rate) + ``sitl-autopilot
--no-lockstep`` (control steps on wall deadlines), both at ``rate`` Hz, physics 1 kHz, armed and
hovering after a takeoff, with the default telemetry streaming to a pymavlink ground station.

The autopilot's own figures: once per second it publishes NAMED_VALUE_FLOAT LOOP_P50 / LOOP_P99
/ LOOP_MAX (step period [us]), LOOP_JIT99 (p99 of |period - 1/rate| [us]), LOOP_OVR (missed
deadlines) and LOOP_LOAD [%]; the bench collects those of the window (``ap_loop_*`` keys: the
worst second's p99 and max, the median second's p99, the sum of missed deadlines). They are the
loop's view (step start times from its own clock) and cost the bench nothing.

From outside (independent of the autopilot's clock): the bench asks for ATTITUDE at an interval
a hair under the control period (SET_MESSAGE_INTERVAL), so that every control step sends exactly
one ATTITUDE right after its control update, and takes the kernel receive timestamp of each
datagram (SO_TIMESTAMPNS: the GCS's own scheduling does not count). Loopback delivery adds a few
microseconds of noise. Period error = inter-arrival - period; jitter = |period error|.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402
from sitl_procs import progress, start_pair, take_off  # noqa: E402

_TOL_S = 1e-6  # below the timestamps' meaning (loopback delivery noise): not an overrun


def jitter_of_arrivals(arrivals_s: list[float], period_s: float) -> dict:
    """Statistics of the inter-arrival errors [ms] of step times ``arrivals_s`` [s]."""
    dts = [b - a for a, b in zip(arrivals_s, arrivals_s[1:])]
    if len(dts) < 2:
        return {
            "p50_ms": math.nan,
            "p99_ms": math.nan,
            "max_ms": math.nan,
            "gt_2_periods": 0,
            "n": len(dts),
            "max_interval_ms": math.nan,
            "mean_period_ms": math.nan,
        }
    err = sorted(abs(dt - period_s) * 1e3 for dt in dts)
    q = lambda p: err[min(len(err) - 1, int(round(p * (len(err) - 1))))]  # noqa: E731
    return {
        "p50_ms": q(0.50),
        "p99_ms": q(0.99),
        "p999_ms": q(0.999),
        "max_ms": err[-1],
        "max_interval_ms": max(dts) * 1e3,
        "gt_1_5_periods": sum(dt > 1.5 * period_s + _TOL_S for dt in dts),
        "gt_2_periods": sum(dt > 2.0 * period_s + _TOL_S for dt in dts),
        "mean_period_ms": statistics.fmean(dts) * 1e3,
        "n": len(dts),
    }


def measure_realtime_jitter(
    rate_hz: float = 500.0,
    duration_s: float = 60.0,
    warmup_s: float = 2.0,
    fifo_priority: int | None = None,
    gc_probe: bool = True,
) -> dict:
    """One real-time run; returns jitter statistics and the processes' own counters.

    ``fifo_priority``: run both processes under ``chrt -f N`` (SCHED_FIFO) — a diagnostic that
    separates the loop's own jitter from other load on the machine. ``gc_probe``: run the
    autopilot under :mod:`gc_probe` and report the GC pauses inside the window.
    """
    period = 1.0 / rate_hz
    wrap_sim: tuple = ()
    wrap_ap: tuple = ()
    if fifo_priority is not None:
        chrt = shutil.which("chrt")
        if chrt is None:
            raise RuntimeError("chrt not found (util-linux)")
        if subprocess.run([chrt, "-f", str(fifo_priority), "true"], capture_output=True).returncode != 0:
            raise RuntimeError("SCHED_FIFO not permitted here (chrt -f failed)")
        wrap_sim = wrap_ap = (chrt, "-f", str(fifo_priority))
    gc_out = None
    if gc_probe:
        fd, gc_out = tempfile.mkstemp(prefix="difftraj-gc-", suffix=".json")
        os.close(fd)
        wrap_ap = (*wrap_ap, sys.executable, str(Path(__file__).resolve().parent / "gc_probe.py"), gc_out)
    pair = start_pair(rate_hz, realtime=True, kernel_timestamps=True, wrap_sim=wrap_sim, wrap_ap=wrap_ap)
    try:
        take_off(pair)
        gcs = pair.gcs
        # one ATTITUDE per control step (an interval just under the period never skips a step)
        result = gcs.command(
            mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, float(mavlink2.MAVLINK_MSG_ID_ATTITUDE), max(1.0, 1e6 * period - 1.0)
        )
        if result != mavlink2.MAV_RESULT_ACCEPTED:
            raise RuntimeError(f"SET_MESSAGE_INTERVAL refused: {result}")
        end = time.monotonic() + warmup_s
        while time.monotonic() < end:
            gcs.poll(0.05)
        overruns_before = gcs.overruns_now()
        loop_reports = _collect_loop_reports(gcs)
        gcs.attitude.clear()
        first_report = len(loop_reports)
        t_start = time.monotonic()
        end = t_start + duration_s
        while time.monotonic() < end and pair.alive():
            gcs.poll(0.05)
        wall = time.monotonic() - t_start
        window = loop_reports[first_report + 1 :]  # seconds that lie wholly inside the window
        gcs.record_attitude = False
        overruns_after = gcs.overruns_now()
        arrivals = [w for w, _ in gcs.attitude]
        armed = bool(gcs.base_mode & 128)
        ap_ms = [ms for _, ms in gcs.attitude]
    finally:
        summary = pair.stop()
    stats = jitter_of_arrivals(arrivals, period)
    gc_stats = _gc_in_window(gc_out, arrivals) if gc_out else {}
    return {
        "rate_hz": rate_hz,
        "duration_s": wall,
        "steps_seen": len(arrivals),
        "steps_expected": int(wall * rate_hz),
        "autopilot_clock_advance_s": (ap_ms[-1] - ap_ms[0]) * 1e-3 if len(ap_ms) > 1 else 0.0,
        "armed_at_end": armed,
        # the autopilot's own count of missed deadlines (SYS_STATUS.errors_count1) within the window
        "overruns_in_window": (overruns_after - overruns_before)
        if overruns_before is not None and overruns_after is not None
        else None,
        **{f"jitter_{k}": v for k, v in stats.items()},
        **_loop_summary(window),
        **gc_stats,
        **summary,
    }


_LOOP_NAMES = {
    "LOOP_P50": "p50_us",
    "LOOP_P99": "p99_us",
    "LOOP_MAX": "max_us",
    "LOOP_JIT99": "jit99_us",
    "LOOP_OVR": "missed",
    "LOOP_LOAD": "load_pct",
}


def _collect_loop_reports(gcs) -> list[dict]:
    """Record the autopilot's once-a-second LOOP_* NAMED_VALUE_FLOATs (one dict per second, with
    the receive wall time) with an observer on the ground station."""
    reports: list[dict] = []
    named = mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT

    def on_message(msg, wall):
        if msg.get_msgId() == named and msg.get_srcComponent() == 1:
            name = msg.name.decode("ascii", "replace") if isinstance(msg.name, bytes) else str(msg.name)
            key = _LOOP_NAMES.get(name.rstrip("\x00"))
            if key is not None:
                if not reports or reports[-1]["time_boot_ms"] != msg.time_boot_ms or key in reports[-1]:
                    reports.append({"time_boot_ms": msg.time_boot_ms, "wall": wall})
                reports[-1][key] = float(msg.value)

    gcs.observers.append(on_message)
    return reports


def _loop_summary(window: list[dict]) -> dict:
    """The autopilot's own loop figures over the measured window [ms]."""
    if not window:
        return {"ap_loop_seconds": 0}
    get = lambda key: [r[key] for r in window if key in r and math.isfinite(r[key])]  # noqa: E731
    jit, mx, p99 = get("jit99_us"), get("max_us"), get("p99_us")
    return {
        "ap_loop_seconds": len(window),
        "ap_loop_jit99_ms_worst_second": max(jit) * 1e-3 if jit else math.nan,
        "ap_loop_jit99_ms_median_second": statistics.median(jit) * 1e-3 if jit else math.nan,
        "ap_loop_p99_period_ms_worst_second": max(p99) * 1e-3 if p99 else math.nan,
        "ap_loop_max_period_ms": max(mx) * 1e-3 if mx else math.nan,
        "ap_loop_missed_deadlines": int(sum(get("missed"))),
        "ap_loop_load_pct_median": statistics.median(get("load_pct")) if get("load_pct") else math.nan,
    }


def _gc_in_window(path: str, arrivals: list[float]) -> dict:
    """GC pauses of the autopilot: whole run per generation, and the long ones inside the window."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}
    finally:
        Path(path).unlink(missing_ok=True)
    out = {f"gc_{g}_{k}": v for g in ("gen0", "gen1", "gen2") for k, v in data.get(g, {}).items()}
    if arrivals:
        inside = [p for p in data.get("long", []) if arrivals[0] <= p["wall"] <= arrivals[-1]]
        out["gc_long_pauses_in_window"] = len(inside)
        out["gc_max_pause_in_window_ms"] = max((p["ms"] for p in inside), default=0.0)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--fifo", type=int, metavar="PRIO", help="run both processes under chrt -f PRIO")
    args = ap.parse_args(argv)
    progress(f"real-time jitter at {args.rate:g} Hz for {args.duration:g} s")
    r = measure_realtime_jitter(args.rate, args.duration, fifo_priority=args.fifo)
    for k, v in r.items():
        print(f"  {k:28s} {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
