"""Real-time factor of the closed lockstep loop through ``sitl-sim`` and ``sitl-autopilot``.

    .venv/bin/python bench/lockstep.py [RATE_HZ ...] [--window S]

Both processes at the same exchange/control rate, physics 1 kHz, ``--speed max``, the vehicle
armed and taken off (so the controller runs every step), telemetry streaming to a pymavlink
ground station. By default both run with ``--cpu auto`` (the recommended lockstep deployment:
the pair shares one CPU, so each hand-over is a wake-up on the same CPU instead of a cross-CPU
wake-up of an idle virtual CPU, the largest cost of an exchange on VMs); ``--cpu none`` measures
them unpinned (the result's ``cpu`` key says which). Simulated time is read from the autopilot's
ATTITUDE.time_boot_ms (its clock is the HIL time in lockstep) at the GCS port; the factor is
simulated seconds advanced per wall
second over a wall-bounded window after a warm-up, as the median of 1 s sub-windows.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from sitl_procs import progress, start_pair, take_off  # noqa: E402


def rtf_of_samples(samples: list[tuple[float, int]], bin_s: float = 1.0) -> dict:
    """Real-time factor of (wall [s], time_boot_ms) samples: overall and median of ``bin_s`` bins."""
    if len(samples) < 2:
        return {"rtf": math.nan, "rtf_overall": math.nan, "rtf_bins": []}
    w0, t0 = samples[0]
    w1, t1 = samples[-1]
    overall = (t1 - t0) * 1e-3 / (w1 - w0) if w1 > w0 else math.nan
    bins, start = [], 0
    for i in range(1, len(samples)):
        if samples[i][0] - samples[start][0] >= bin_s:
            dw = samples[i][0] - samples[start][0]
            bins.append((samples[i][1] - samples[start][1]) * 1e-3 / dw)
            start = i
    return {"rtf": statistics.median(bins) if bins else overall, "rtf_overall": overall, "rtf_bins": bins}


def measure_lockstep(
    rate_hz: float,
    window_s: float = 12.0,
    warmup_s: float = 1.5,
    physics_rate_hz: float = 1000.0,
    wrap_sim: tuple = (),
    wrap_ap: tuple = (),
    cpu: str | None = "auto",
    hil_key: bool = True,
) -> dict:
    """One lockstep run at ``rate_hz``; returns rtf (median of 1 s bins), exchange_us, summaries.

    ``cpu``: the processes' ``--cpu`` ('auto': one shared CPU; None or 'none': unpinned).
    ``hil_key``: the HIL pair authenticated (signed HIL link, the default) or not."""
    pin = () if cpu in (None, "none") else ("--cpu", str(cpu))
    pair = start_pair(
        rate_hz,
        physics_rate_hz=physics_rate_hz,
        wrap_sim=wrap_sim,
        wrap_ap=wrap_ap,
        extra_sim=pin,
        extra_ap=pin,
        hil_key=hil_key,
    )
    try:
        take_off(pair)
        gcs = pair.gcs
        end = time.monotonic() + warmup_s
        while time.monotonic() < end:
            gcs.poll(0.05)
        gcs.attitude.clear()
        end = time.monotonic() + window_s
        while time.monotonic() < end and pair.alive():
            gcs.poll(0.05)
        samples = list(gcs.attitude)
        armed = bool(gcs.base_mode & 128)
    finally:
        summary = pair.stop()
    res = rtf_of_samples(samples)
    rtf = res["rtf"]
    out = {
        "rate_hz": rate_hz,
        "rtf": rtf,
        "rtf_overall": res["rtf_overall"],
        "rtf_bin_min": min(res["rtf_bins"]) if res["rtf_bins"] else math.nan,
        "rtf_bin_max": max(res["rtf_bins"]) if res["rtf_bins"] else math.nan,
        # wall time of one exchange (state out, physics, control, actuators back)
        "exchange_us": 1e6 / (rtf * rate_hz) if rtf and rtf > 0 else math.nan,
        "window_wall_s": (samples[-1][0] - samples[0][0]) if len(samples) > 1 else 0.0,
        "window_sim_s": (samples[-1][1] - samples[0][1]) * 1e-3 if len(samples) > 1 else 0.0,
        "armed_at_end": armed,
        "cpu": "none" if not pin else str(cpu),
        **summary,
    }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rates", nargs="*", type=float, default=[250.0, 500.0, 1000.0])
    ap.add_argument("--window", type=float, default=12.0, help="measured wall seconds per rate")
    ap.add_argument("--cpu", default="auto", help="--cpu of both processes: auto (default), none, or N")
    args = ap.parse_args(argv)
    for rate in args.rates:
        progress(f"lockstep {rate:g} Hz, {args.window:g} s window, --cpu {args.cpu}")
        r = measure_lockstep(rate, args.window, cpu=args.cpu)
        print(
            f"{rate:6g} Hz: real-time factor {r['rtf']:.2f} (overall {r['rtf_overall']:.2f}, "
            f"bins {r['rtf_bin_min']:.2f}-{r['rtf_bin_max']:.2f}), {r['exchange_us']:.1f} us per exchange, "
            f"re-sends {r.get('sim_resends')}, armed {r['armed_at_end']}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
