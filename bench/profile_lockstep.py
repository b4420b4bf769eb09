"""Where the wall time of one lockstep exchange goes, per process (py-spy sampling).

    .venv/bin/python bench/profile_lockstep.py [--rate HZ] [--seconds S] [--top N]

Needs ``py-spy`` (``pip install py-spy``; not a dependency of the suite). Starts the pair as
:mod:`lockstep` does (armed, hovering, telemetry to a GCS), attaches ``py-spy record --idle`` to
each process for ``--seconds``, and prints, per process, the share of samples (= of wall time,
idle included) by frame: 'inclusive' counts a frame anywhere on the stack, 'self' only at the
top. Divide a share by the exchanges per wall second (printed) to get microseconds per exchange.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from sitl_procs import progress, start_pair, take_off  # noqa: E402


def _frames(stack: str) -> list[str]:
    # py-spy raw format: "thread;frame (file:line);frame (file:line) count"; drop line numbers
    out = []
    for part in stack.split(";")[1:]:
        name, _, where = part.partition(" (")
        file = where.rsplit(":", 1)[0]
        out.append(f"{name} ({Path(file).parent.name}/{Path(file).name})")
    return out


def summarise(raw_text: str) -> tuple[int, Counter, Counter]:
    """(samples, inclusive counts, self counts) of a py-spy raw (collapsed) profile."""
    total, incl, self_ = 0, Counter(), Counter()
    for line in raw_text.splitlines():
        stack, _, n = line.rpartition(" ")
        if not n.isdigit():
            continue
        n = int(n)
        frames = _frames(stack)
        if not frames:
            continue
        total += n
        for f in set(frames):
            incl[f] += n
        self_[frames[-1]] += n
    return total, incl, self_


def profile(rate_hz: float = 500.0, seconds: float = 10.0, sample_hz: int = 250) -> dict:
    pyspy = shutil.which("py-spy") or str(Path(sys.executable).parent / "py-spy")
    out_dir = Path(tempfile.mkdtemp(prefix="difftraj-profile-"))
    pair = start_pair(rate_hz)
    try:
        take_off(pair)
        gcs = pair.gcs
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            gcs.poll(0.05)
        spies = {}
        for name, proc in (("sim", pair.sim), ("autopilot", pair.autopilot)):
            spies[name] = subprocess.Popen(
                [
                    pyspy,
                    "record",
                    "--pid",
                    str(proc.pid),
                    "--idle",
                    "--rate",
                    str(sample_hz),
                    "--duration",
                    f"{seconds:g}",
                    "--format",
                    "raw",
                    "--output",
                    str(out_dir / f"{name}.txt"),
                    "--nonblocking",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        gcs.attitude.clear()
        end = time.monotonic() + seconds + 1.0
        while time.monotonic() < end:
            gcs.poll(0.05)
        for p in spies.values():
            p.wait(timeout=seconds + 30)
        samples = list(gcs.attitude)
    finally:
        pair.stop()
    sim_advance = (samples[-1][1] - samples[0][1]) * 1e-3 if len(samples) > 1 else 0.0
    wall = samples[-1][0] - samples[0][0] if len(samples) > 1 else 0.0
    result = {
        "rate_hz": rate_hz,
        "rtf_while_profiled": sim_advance / wall if wall else 0.0,
        "exchanges_per_wall_s": sim_advance * rate_hz / wall if wall else 0.0,
    }
    for name in ("sim", "autopilot"):
        path = out_dir / f"{name}.txt"
        result[name] = summarise(path.read_text()) if path.exists() else (0, Counter(), Counter())
    shutil.rmtree(out_dir, ignore_errors=True)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--top", type=int, default=30)
    args = ap.parse_args(argv)
    progress(f"profiling lockstep at {args.rate:g} Hz for {args.seconds:g} s (py-spy, idle included)")
    r = profile(args.rate, args.seconds)
    per_s = r["exchanges_per_wall_s"]
    print(
        f"real-time factor while profiled {r['rtf_while_profiled']:.2f}, {per_s:.0f} exchanges per wall second "
        f"({1e6 / per_s if per_s else float('nan'):.0f} us per exchange)"
    )
    for name in ("sim", "autopilot"):
        total, incl, self_ = r[name]
        if not total:
            print(f"\n{name}: no samples")
            continue
        us = (1e6 / per_s) if per_s else float("nan")
        print(f"\n== {name}: {total} samples; share of wall time and us per exchange ==")
        print("  inclusive:")
        for f, n in incl.most_common(args.top):
            print(f"    {100 * n / total:5.1f}%  {us * n / total:7.1f} us  {f}")
        print("  self:")
        for f, n in self_.most_common(args.top):
            print(f"    {100 * n / total:5.1f}%  {us * n / total:7.1f} us  {f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
