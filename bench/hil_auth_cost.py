"""Cost of the HIL pair's authentication (issue 25): MAVLink 2 signing of the HIL link.

    .venv/bin/python bench/hil_auth_cost.py [--batches N] [--lockstep-runs K] [--window S]

1. Per exchange, in process: what authentication adds to one lockstep exchange, i.e. the
   simulator signing its exchange datagram (ODOMETRY + HIL_SENSOR, as ``SimLink.send_state``
   packs it; and with HIL_GPS, the 10 Hz case) and the autopilot opening it (signature and
   stream check of each frame, then the unsigned frames back for the fast path). The replies
   (HIL_ACTUATOR_CONTROLS) are not signed: the simulator has pinned the authenticated peer's
   address. Median and spread (min, max, IQR) over ``--batches`` batches of 2000 exchanges.
2. End to end (``--lockstep-runs K``, 0 to skip): the lockstep real-time factor at 250 Hz
   through the real processes (bench/lockstep.py), authenticated and not, K runs each,
   interleaved so that a change of the machine's load hits both alike. On a shared 2-CPU
   machine this is noisy: read it with its spread.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402
from sitl_procs import progress  # noqa: E402

from sitl_common.hil_auth import HilAuth  # noqa: E402
from sitl_common.signing import generate_key  # noqa: E402

BATCH = 2000


def exchange_datagram(with_gps: bool) -> bytes:
    """One exchange as the simulator sends it (pymavlink's frames are byte-identical to the
    codec's; the values do not matter to the cost)."""
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    cov = [0.0] * 21
    frames = [mav.odometry_encode(1000, 1, 2, 0.0, 0.0, -3.0, [1.0, 0, 0, 0], 0, 0, 0, 0, 0, 0, cov, cov, 0, 1, 100)]
    if with_gps:
        frames.append(mav.hil_gps_encode(1000, 3, 473977420, 85455940, 488000, 30, 40, 0, 0, 0, 0, 0, 12))
    frames.append(mav.hil_sensor_encode(1000, 0.0, 0.0, -9.81, 0, 0, 0, 0.2, 0, 0.4, 1013.0, 0, 3.0, 20.0, 0x1FFF, 0))
    return b"".join(bytes(f.pack(mav)) for f in frames)


def per_exchange_us(batches: int, with_gps: bool) -> dict:
    key = generate_key()
    sim, ap = HilAuth(key, lambda: time.time_ns() // 1000), HilAuth(key, lambda: time.time_ns() // 1000)
    data = exchange_datagram(with_gps)
    sign_us, open_us = [], []
    for _ in range(batches):
        t = time.perf_counter()
        signed = [sim.sign(data) for _ in range(BATCH)]
        t1 = time.perf_counter()
        for s in signed:
            if ap.open(s) != data:
                raise AssertionError("open() did not give the exchange back")
        t2 = time.perf_counter()
        sign_us.append((t1 - t) / BATCH * 1e6)
        open_us.append((t2 - t1) / BATCH * 1e6)
    total = [a + b for a, b in zip(sign_us, open_us)]

    def stats(xs):
        q = statistics.quantiles(xs, n=4)
        return {"median": statistics.median(xs), "min": min(xs), "max": max(xs), "iqr": q[2] - q[0]}

    return {
        "frames": 3 if with_gps else 2,
        "sign_us": stats(sign_us),
        "open_us": stats(open_us),
        "total_us": stats(total),
    }


def lockstep(runs: int, window_s: float) -> dict:
    from lockstep import measure_lockstep

    out = {"authenticated": [], "unauthenticated": []}
    for k in range(runs):
        for auth in (True, False) if k % 2 == 0 else (False, True):
            name = "authenticated" if auth else "unauthenticated"
            progress(f"lockstep 250 Hz run {k + 1}/{runs}, {name}")
            r = measure_lockstep(250.0, window_s, hil_key=auth)
            out[name].append({"rtf": r["rtf"], "exchange_us": r["exchange_us"]})
    for name in list(out):
        ex = [r["exchange_us"] for r in out[name]]
        out[f"{name}_exchange_us_median"] = statistics.median(ex) if ex else None
        out[f"{name}_exchange_us_range"] = [min(ex), max(ex)] if ex else None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, default=30)
    ap.add_argument("--lockstep-runs", type=int, default=3)
    ap.add_argument("--window", type=float, default=6.0)
    ap.add_argument("--json", metavar="FILE", help="write the results here too")
    args = ap.parse_args(argv)
    res = {
        "per_exchange": per_exchange_us(args.batches, False),
        "per_exchange_with_gps": per_exchange_us(args.batches, True),
    }
    for name in ("per_exchange", "per_exchange_with_gps"):
        r = res[name]
        t = r["total_us"]
        print(
            f"{name}: {r['frames']} frames, sign {r['sign_us']['median']:.2f} us + open {r['open_us']['median']:.2f} us"
            f" = {t['median']:.2f} us median (min {t['min']:.2f}, max {t['max']:.2f}, IQR {t['iqr']:.2f})"
        )
    if args.lockstep_runs > 0:
        res["lockstep_250hz"] = ls = lockstep(args.lockstep_runs, args.window)
        for name in ("authenticated", "unauthenticated"):
            lo, hi = ls[f"{name}_exchange_us_range"]
            print(f"lockstep 250 Hz {name}: {ls[f'{name}_exchange_us_median']:.1f} us per exchange ({lo:.1f}-{hi:.1f})")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
