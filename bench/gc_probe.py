"""Run a module as ``python -m MODULE`` with the cyclic garbage collector's pauses recorded.

    python bench/gc_probe.py OUT.json PYTHON -m MODULE [ARGS...]

(the form :func:`sitl_procs.start_pair` builds with ``wrap_ap=(python, gc_probe.py, OUT.json)``).
At exit, OUT.json holds per generation the number of collections, the longest and total pause
[ms], and every pause longer than 1 ms with its wall time (``time.time()``, the clock of the
kernel receive timestamps), so a benchmark can tell GC pauses from scheduling delays. The probe
costs one Python callback per collection (~10 per second); the module runs unchanged.
"""

from __future__ import annotations

import atexit
import gc
import json
import runpy
import sys
import time

LONG_MS = 1.0


def main() -> None:
    if len(sys.argv) < 5 or sys.argv[3] != "-m":
        raise SystemExit("usage: gc_probe.py OUT.json PYTHON -m MODULE [ARGS...]")
    out_path, module = sys.argv[1], sys.argv[4]
    pauses: list[tuple[int, float, float]] = []
    start = [0.0]

    def on_gc(phase, info):
        if phase == "start":
            start[0] = time.perf_counter()
        else:
            pauses.append((info["generation"], (time.perf_counter() - start[0]) * 1e3, time.time()))

    def dump():
        summary = {}
        for g in (0, 1, 2):
            d = [ms for gen, ms, _ in pauses if gen == g]
            summary[f"gen{g}"] = {"n": len(d), "max_ms": max(d, default=0.0), "total_ms": sum(d)}
        summary["long"] = [{"gen": g, "ms": ms, "wall": w} for g, ms, w in pauses if ms > LONG_MS]
        with open(out_path, "w") as f:
            json.dump(summary, f)

    gc.callbacks.append(on_gc)
    atexit.register(dump)
    sys.argv = [module] + sys.argv[5:]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
