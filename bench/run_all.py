"""The benchmark suite (``make bench``): speed and steadiness of the stack against the floor.

    .venv/bin/python bench/run_all.py [--quick] [--out bench/results.json] [--skip SECTION ...]

Sections, all in one run so that ratios are measured side by side on the same (noisy) machine:

- ``micro``: one RK4 plant step, one paper-law controller update, one allocation (medians).
- ``inprocess``: ``paper-2a`` through ``gcs_tools.runners.inprocess.run_scenario`` at the default rates
  (250 Hz control, 1 kHz physics), alternated with RotorPy at 1 kHz (when installed).
- ``floor``: raw UDP round trip and a bare pymavlink HIL exchange between two processes.
- ``lockstep``: the closed loop through ``sitl-sim`` + ``sitl-autopilot`` at 250/500/1000 Hz.
- ``jitter``: the autopilot's control loop at 500 Hz in real-time mode for 60 s, then the
  machine's timer floor (:mod:`timer_floor`: bare Python and C loops at 500 Hz, 60 s).
- ``memory``: RSS growth of both processes over a 10-minute simulated flight with logging on.
- ``sweep``: ``sitl-gcs sweep``'s Dask engine: runs/s on 1 and 2 LocalCluster workers and their
  ratio, the per-task overhead against bare in-process runs, runs/s through the processes
  (:mod:`bench_sweep`).

Writes ``bench/results.json`` (machine, date, every number, the targets and whether they are
met) and prints a table on stdout; progress lines go to stderr. ``--quick`` runs every section
with very short durations (a smoke run: its numbers mean little).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
REPO = BENCH.parent
for p in (str(REPO), str(BENCH)):
    if p not in sys.path:
        sys.path.insert(0, p)

from sitl_procs import progress  # noqa: E402

RESULTS = BENCH / "results.json"
SECTIONS = ("micro", "inprocess", "floor", "lockstep", "jitter", "memory", "sweep")
LOCKSTEP_RATES_HZ = (250.0, 500.0, 1000.0)

# key -> (comparison, bound, unit); a target is met when `value <op> bound`
TARGETS = {
    "inprocess_vs_rotorpy": (">=", 30.0, "x"),
    "lockstep_rtf_500hz": (">=", 13.0, "x"),
    "lockstep_cost_ratio_500hz": ("<=", 1.0, "x"),
    "realtime_jitter_p99_ms": ("<=", 0.5, "ms"),
    "realtime_max_interval_periods": ("<=", 2.0, "periods"),
    "rss_growth_mb": ("<", 5.0, "MB"),
    "sweep_speedup_2_workers": (">=", 1.7, "x"),
    "sweep_task_overhead": ("<", 0.10, ""),
}

FULL = {
    "inprocess_rounds": 3,
    "rotorpy_sim_s": 1.5,
    "floor_s": 3.0,
    "lockstep_window_s": 12.0,
    "lockstep_warmup_s": 1.5,
    "lockstep_500_windows": 3,
    "jitter_s": 60.0,
    "jitter_fifo_s": 20.0,
    "jitter_floor_s": 60.0,
    "memory_sim_s": 600.0,
    "memory_warmup_sim_s": 60.0,
    "sweep_rounds": 3,
    "sweep_tasks": 24,
    "sweep_task_sim_s": 15.0,
    "sweep_process_runs": 4,
    "sweep_process_run_s": 3.0,
}
QUICK = {
    "inprocess_rounds": 1,
    "rotorpy_sim_s": 0.05,
    "floor_s": 0.2,
    "lockstep_window_s": 1.0,
    "lockstep_warmup_s": 0.3,
    "lockstep_500_windows": 1,
    "jitter_s": 1.0,
    "jitter_fifo_s": 1.0,
    "jitter_floor_s": 1.0,
    "memory_sim_s": 8.0,
    "memory_warmup_sim_s": 3.0,
    "sweep_rounds": 1,
    "sweep_tasks": 4,
    "sweep_task_sim_s": 0.5,
    "sweep_process_runs": 0,  # the through-processes run is tests/integration/test_sweep_processes.py's
    "sweep_process_run_s": 0.5,
}


def machine_info() -> dict:
    """Platform, CPU model, cores, load and library versions of this run."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {"python": platform.python_version()}
    for mod in ("numpy", "numba", "pymavlink", "scipy", "rotorpy"):
        try:
            from importlib.metadata import version

            versions[mod] = version(mod)
        except Exception:
            versions[mod] = None
    try:
        import fastcrc  # noqa: F401  (pymavlink uses it when present)

        versions["fastcrc"] = version("fastcrc")
    except Exception:
        versions["fastcrc"] = None
    from sitl_common.jit import JIT_ENABLED

    return {
        "platform": platform.platform(),
        "cpu_model": cpu,
        "cpu_count": os.cpu_count(),
        "versions": versions,
        "jit_enabled": bool(JIT_ENABLED),
        "loadavg_start": os.getloadavg(),
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def run_micro(res: dict, cfg: dict) -> None:
    from bench_controller import measure_controller_update_us
    from bench_physics import measure_physics_step_us

    progress("micro: physics step, controller update, allocation")
    quick = cfg is QUICK
    res["physics_step_us"] = measure_physics_step_us(steps=2000 if quick else 20_000, repeats=3 if quick else 7)
    res["physics_step_call_us"] = measure_physics_step_us(
        steps=500 if quick else 20_000, batch=1, repeats=3 if quick else 7
    )
    res["controller_update_us"] = measure_controller_update_us(
        "paper", n=500 if quick else 20_000, repeats=3 if quick else 5
    )
    try:
        import bench_building_blocks as bb
    except Exception as exc:  # still being written by another engineer
        progress(f"  allocation skipped: bench_building_blocks not importable ({exc})")
        res["allocation_us"] = None
        return
    fn = getattr(bb, "measure_allocate_us", None)
    res["allocation_us"] = fn() if fn else None
    for name in ("measure_allocate_saturated_us", "measure_difftraj_circle_us", "measure_trajectory_sample_us"):
        f = getattr(bb, name, None)
        if f is not None and not quick:
            res[name[len("measure_") :]] = f()


def run_inprocess(res: dict, cfg: dict) -> None:
    from rotorpy_baseline import ROTORPY_REQUIREMENT, measure_rotorpy_rtf, rotorpy_version

    from gcs_tools.runners.inprocess import run_scenario

    have_rotorpy = rotorpy_version() is not None
    if not have_rotorpy:
        progress(f"  RotorPy not installed: rotorpy_rtf skipped (pip install '{ROTORPY_REQUIREMENT}')")
    ours, theirs = [], []
    scenario = "paper-2a"
    if cfg is QUICK:
        from dataclasses import replace

        from simulator.scenario import load_scenario

        scenario = replace(load_scenario("paper-2a"), duration_s=0.2)
    run_scenario(scenario)  # JIT caches and imports, not timed
    for i in range(cfg["inprocess_rounds"]):  # alternate: both see the same machine state
        progress(f"inprocess vs RotorPy, round {i + 1}/{cfg['inprocess_rounds']}")
        log = run_scenario(scenario)
        rtf = log.metadata.get("realtime_factor")
        if rtf is None:
            rtf = log.duration_s / log.metadata["wall_time_s"]
        ours.append(float(rtf))
        if have_rotorpy:
            theirs.append(measure_rotorpy_rtf(cfg["rotorpy_sim_s"])["rtf"])
    res["inprocess_rtf"] = statistics.median(ours)
    res["inprocess_rtf_runs"] = ours
    res["rotorpy_rtf"] = statistics.median(theirs) if theirs else None
    res["rotorpy_rtf_runs"] = theirs
    res["rotorpy_requirement"] = ROTORPY_REQUIREMENT
    res["inprocess_vs_rotorpy"] = res["inprocess_rtf"] / res["rotorpy_rtf"] if theirs else None


def run_floor(res: dict, cfg: dict) -> None:
    from udp_floor import measure_mavlink_exchange, measure_struct_exchange, measure_udp_roundtrip

    progress("floor: raw UDP round trip, bare pymavlink HIL exchange (both ends on one CPU)")
    # The floor is measured as the lockstep pair runs (--cpu auto: both processes share one CPU;
    # the peer inherits this process's affinity), so that the ratios compare like with like.
    # headline: median of single exchanges (robust to other load on the machine); *_mean_us: the
    # median over batches of the mean per exchange (includes the preemptions a loop would suffer)
    d = cfg["floor_s"]
    allowed = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(allowed)})
    try:
        for key, measure in (
            ("udp_roundtrip", lambda: measure_udp_roundtrip(d)),
            ("mavlink_exchange", lambda: measure_mavlink_exchange(d)),
            # what the stack could save by sending the three state frames in one datagram,
            ("mavlink_exchange_one_datagram", lambda: measure_mavlink_exchange(d, one_datagram=True)),
            # ... and by a struct-based codec for the hot messages instead of pymavlink objects
            ("mavlink_exchange_struct", lambda: measure_struct_exchange(d)),
        ):
            r = measure()
            res[f"{key}_us"] = r["median_single_us"]
            res[f"{key}_mean_us"] = r["us"]
            res[f"{key}_p99_us"] = r["p99_single_us"]
    finally:
        os.sched_setaffinity(0, allowed)


def run_lockstep(res: dict, cfg: dict) -> None:
    from lockstep import measure_lockstep
    from udp_floor import measure_mavlink_exchange

    details = {}
    for rate in (250.0, 1000.0):
        progress(f"lockstep {rate:g} Hz: {cfg['lockstep_window_s']:g} s wall window")
        r = measure_lockstep(rate, cfg["lockstep_window_s"], cfg["lockstep_warmup_s"])
        key = f"{rate:g}hz"
        res[f"lockstep_rtf_{key}"] = r["rtf"]
        res[f"lockstep_exchange_us_{key}"] = r["exchange_us"]
        details[key] = r
        progress(f"  real-time factor {r['rtf']:.2f}, {r['exchange_us']:.0f} us per exchange")
    # 500 Hz, the target rate: several windows, each right after a window of the bare pymavlink
    # exchange on the same CPU (the floor), so that every cost ratio compares like with like
    rtfs, costs, ratios, floors = [], [], [], []
    n = cfg["lockstep_500_windows"]
    for k in range(n):
        allowed = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {min(allowed)})  # the floor's two ends share one CPU, as the pair does
        try:
            floor_us = measure_mavlink_exchange(cfg["floor_s"])["median_single_us"]
        finally:
            os.sched_setaffinity(0, allowed)
        progress(f"lockstep 500 Hz, window {k + 1}/{n}: {cfg['lockstep_window_s']:g} s wall (floor {floor_us:.0f} us)")
        r = measure_lockstep(500.0, cfg["lockstep_window_s"], cfg["lockstep_warmup_s"])
        rtfs.append(r["rtf"])
        costs.append(r["exchange_us"])
        floors.append(floor_us)
        ratios.append(r["exchange_us"] / floor_us)
        details[f"500hz_window{k + 1}"] = r
        progress(
            f"  real-time factor {r['rtf']:.2f}, {r['exchange_us']:.0f} us per exchange, {ratios[-1]:.2f} x the floor"
        )
    res["lockstep_rtf_500hz"] = statistics.median(rtfs)
    res["lockstep_rtf_500hz_windows"] = rtfs
    res["lockstep_rtf_500hz_spread"] = [min(rtfs), max(rtfs)]
    res["lockstep_exchange_us_500hz"] = statistics.median(costs)
    res["lockstep_floor_us_500hz_windows"] = floors
    res["lockstep_cost_ratio_500hz"] = statistics.median(ratios)
    res["lockstep_cost_ratio_500hz_windows"] = ratios
    res["lockstep_cost_ratio_500hz_spread"] = [min(ratios), max(ratios)]
    # the same loop without pinning: what two processes started by hand without --cpu get
    progress(f"lockstep 500 Hz unpinned (--cpu none): {cfg['lockstep_window_s']:g} s wall window")
    r = measure_lockstep(500.0, cfg["lockstep_window_s"], cfg["lockstep_warmup_s"], cpu=None)
    res["lockstep_rtf_500hz_unpinned"] = r["rtf"]
    details["500hz_unpinned"] = r
    progress(f"  real-time factor {r['rtf']:.2f}, {r['exchange_us']:.0f} us per exchange")
    res["lockstep_details"] = details
    bare = res.get("mavlink_exchange_us")
    if bare:
        res["lockstep_bare_ceiling_rtf_500hz"] = 1e6 / (bare * 500.0)
    fast = res.get("mavlink_exchange_struct_us")
    if fast:
        res["lockstep_struct_ceiling_rtf_500hz"] = 1e6 / (fast * 500.0)


def run_jitter(res: dict, cfg: dict) -> None:
    from realtime_jitter import measure_realtime_jitter

    progress(f"real-time jitter: 500 Hz for {cfg['jitter_s']:g} s (with telemetry to a GCS)")
    r = measure_realtime_jitter(500.0, cfg["jitter_s"], warmup_s=1.0 if cfg is QUICK else 2.0)
    res["realtime_jitter_p99_ms"] = r["jitter_p99_ms"]
    res["realtime_jitter_max_ms"] = r["jitter_max_ms"]
    res["realtime_max_interval_periods"] = r["jitter_max_interval_ms"] / 2.0
    # the autopilot's own count of missed deadlines within the measured window (whole run: ap_overruns)
    res["realtime_overruns"] = r.get("overruns_in_window")
    res["realtime_intervals_gt_2_periods"] = r["jitter_gt_2_periods"]
    res["realtime_gc_max_pause_in_window_ms"] = r.get("gc_max_pause_in_window_ms")
    res["realtime_details"] = r
    progress(
        f"  p99 {r['jitter_p99_ms']:.3f} ms, max {r['jitter_max_ms']:.2f} ms, "
        f"autopilot overruns {r.get('overruns_in_window')} in the window ({r.get('ap_overruns')} in the run), "
        f"longest GC pause in the window {r.get('gc_max_pause_in_window_ms')} ms"
    )
    run_timer_floor(res, cfg)
    # Diagnostic: the same under SCHED_FIFO, so other load on the machine cannot preempt the loop.
    progress(f"real-time jitter under SCHED_FIFO (chrt -f 10): {cfg['jitter_fifo_s']:g} s")
    try:
        f = measure_realtime_jitter(
            500.0, cfg["jitter_fifo_s"], warmup_s=1.0 if cfg is QUICK else 2.0, fifo_priority=10
        )
    except RuntimeError as exc:
        progress(f"  skipped: {exc}")
        res["realtime_jitter_p99_ms_fifo"] = res["realtime_jitter_max_ms_fifo"] = None
        return
    res["realtime_jitter_p99_ms_fifo"] = f["jitter_p99_ms"]
    res["realtime_jitter_max_ms_fifo"] = f["jitter_max_ms"]
    res["realtime_overruns_fifo"] = f.get("overruns_in_window")
    res["realtime_fifo_details"] = f
    progress(f"  p99 {f['jitter_p99_ms']:.3f} ms, max {f['jitter_max_ms']:.2f} ms")


def run_timer_floor(res: dict, cfg: dict) -> None:
    """What the machine gives a loop that does nothing (the floor under the jitter targets)."""
    from timer_floor import measure_timer_floor

    progress(
        f"timer floor: bare Python select() loop and C clock_nanosleep loop at 500 Hz, {cfg['jitter_floor_s']:g} s"
    )
    floor = measure_timer_floor(500.0, cfg["jitter_floor_s"])
    for probe, s in floor.items():
        if "skipped" in s:
            progress(f"  {probe} probe skipped: {s['skipped']}")
            continue
        res[f"realtime_floor_{probe}_p99_ms"] = s["p99_ms"]
        res[f"realtime_floor_{probe}_max_interval_periods"] = s["max_interval_periods"]
        res[f"realtime_floor_{probe}_gt_2_periods"] = s["gt_2_periods"]
        progress(
            f"  {probe}: p99 {s['p99_ms']:.3f} ms, longest interval {s['max_interval_periods']:.1f} periods, "
            f"{s['gt_2_periods']} intervals > 2 periods"
        )
    res["realtime_floor_details"] = floor


def run_memory(res: dict, cfg: dict) -> None:
    from memory import measure_memory

    progress(f"memory: {cfg['memory_sim_s']:g} s simulated flight at 250 Hz, logging on")
    r = measure_memory(cfg["memory_sim_s"], cfg["memory_warmup_sim_s"])
    res["rss_growth_mb_sim"] = r["rss_growth_mb_sim"]
    res["rss_growth_mb_autopilot"] = r["rss_growth_mb_autopilot"]
    res["rss_growth_mb"] = r["rss_growth_mb"]
    res["memory_details"] = r
    progress(
        f"  growth sim {r['rss_growth_mb_sim']:.2f} MB, autopilot {r['rss_growth_mb_autopilot']:.2f} MB "
        f"over {r['sim_s_flown']:.0f} s simulated ({r['wall_s']:.0f} s wall)"
    )


def run_sweep(res: dict, cfg: dict) -> None:
    from bench_sweep import measure_sweep

    progress("sweep: Dask LocalCluster of 1 and 2 workers, bare in-process runs, through the processes")
    r = measure_sweep(
        cfg["sweep_rounds"],
        cfg["sweep_tasks"],
        cfg["sweep_task_sim_s"],
        cfg["sweep_process_runs"],
        cfg["sweep_process_run_s"],
    )
    for key in ("sweep_runs_per_s_1_worker", "sweep_runs_per_s_2_workers", "sweep_speedup_2_workers"):
        res[key] = r[key]["median"]
    res["sweep_task_overhead"] = r["sweep_task_overhead"]["median"]
    res["sweep_processes_runs_per_s"] = r["sweep_processes_runs_per_s_2_workers"]
    res["sweep_details"] = r


RUNNERS = {
    "micro": run_micro,
    "inprocess": run_inprocess,
    "floor": run_floor,
    "lockstep": run_lockstep,
    "jitter": run_jitter,
    "memory": run_memory,
    "sweep": run_sweep,
}


def check_targets(res: dict) -> dict:
    """{key: {'target', 'value', 'met', 'margin'}}; margin = value / bound (how far off)."""
    out = {}
    for key, (op, bound, unit) in TARGETS.items():
        v = res.get(key)
        ok = None
        if isinstance(v, (int, float)) and math.isfinite(v):
            ok = v >= bound if op == ">=" else v <= bound if op == "<=" else v < bound
        out[key] = {
            "target": f"{op} {bound:g} {unit}",
            "value": v,
            "met": ok,
            "ratio_to_target": (v / bound) if ok is not None and bound else None,
        }
    return out


def _jsonable(x):
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x


ROWS = [
    ("physics_step_us", "us", "RK4 step, drag+tether (kernel, step(1000))"),
    ("physics_step_call_us", "us", "RK4 step via step(1) (per-call)"),
    ("controller_update_us", "us", "paper law update"),
    ("allocation_us", "us", "Allocator.allocate"),
    ("inprocess_rtf", "x", "paper-2a in process, 250/1000 Hz"),
    ("rotorpy_rtf", "x", "RotorPy SE3 circle, 1 kHz"),
    ("inprocess_vs_rotorpy", "x", "ratio (target >= 30)"),
    ("udp_roundtrip_us", "us", "raw 64 B UDP ping-pong"),
    ("mavlink_exchange_us", "us", "bare pymavlink HIL exchange (3 state datagrams)"),
    ("mavlink_exchange_one_datagram_us", "us", "same, 3 state frames in 1 datagram"),
    ("mavlink_exchange_struct_us", "us", "same, struct codec instead of pymavlink objects"),
    ("lockstep_rtf_250hz", "x", "sim+autopilot lockstep 250 Hz"),
    ("lockstep_rtf_500hz", "x", "sim+autopilot lockstep 500 Hz, median of windows (target >= 13)"),
    ("lockstep_rtf_1000hz", "x", "sim+autopilot lockstep 1000 Hz"),
    ("lockstep_rtf_500hz_unpinned", "x", "sim+autopilot lockstep 500 Hz, processes not pinned"),
    ("lockstep_exchange_us_500hz", "us", "wall time per exchange at 500 Hz, median of windows"),
    ("lockstep_cost_ratio_500hz", "x", "... / the bare pymavlink exchange of the same window (target <= 1)"),
    ("lockstep_bare_ceiling_rtf_500hz", "x", "RTF ceiling of the bare pymavlink exchange, 500 Hz"),
    ("lockstep_struct_ceiling_rtf_500hz", "x", "RTF ceiling with a struct codec, 500 Hz"),
    ("realtime_jitter_p99_ms", "ms", "500 Hz real-time |period error| p99 (target <= 0.5)"),
    ("realtime_jitter_max_ms", "ms", "... max"),
    ("realtime_max_interval_periods", "periods", "longest step interval (target <= 2)"),
    ("realtime_intervals_gt_2_periods", "", "step intervals > 2 periods in the window"),
    ("realtime_overruns", "", "autopilot's missed deadlines in the window"),
    ("realtime_gc_max_pause_in_window_ms", "ms", "longest autopilot GC pause in the window"),
    ("realtime_floor_python_p99_ms", "ms", "floor: bare Python select() loop, p99 (same window)"),
    ("realtime_floor_python_max_interval_periods", "periods", "floor: its longest interval"),
    ("realtime_floor_python_gt_2_periods", "", "floor: its intervals > 2 periods"),
    ("realtime_floor_c_p99_ms", "ms", "floor: bare C clock_nanosleep loop, p99"),
    ("realtime_floor_c_max_interval_periods", "periods", "floor: its longest interval"),
    ("realtime_floor_c_gt_2_periods", "", "floor: its intervals > 2 periods"),
    ("realtime_jitter_p99_ms_fifo", "ms", "diagnostic: p99 under SCHED_FIFO (20 s)"),
    ("realtime_jitter_max_ms_fifo", "ms", "diagnostic: max under SCHED_FIFO"),
    ("rss_growth_mb_sim", "MB", "sim RSS growth, 10 min simulated"),
    ("rss_growth_mb_autopilot", "MB", "autopilot RSS growth (logging on)"),
    ("rss_growth_mb", "MB", "max (target < 5)"),
    ("sweep_runs_per_s_1_worker", "runs/s", "sweep, paper-2a 15 s in process, 1 Dask worker"),
    ("sweep_runs_per_s_2_workers", "runs/s", "same, 2 workers"),
    ("sweep_speedup_2_workers", "x", "2 workers / 1 worker (target >= 1.7)"),
    ("sweep_task_overhead", "", "1 worker's time per task / a bare run - 1 (target < 0.10)"),
    ("sweep_processes_runs_per_s", "runs/s", "sweep through the processes (paper-2a 3 s), 2 workers"),
]


def format_table(res: dict) -> str:
    targets = res.get("targets", {})
    w = max(len(key) for key, _, _ in ROWS)
    lines = [f"{'key':{w}s} {'value':>12s}  {'unit':7s} {'met':4s} what", "-" * (w + 70)]
    for key, unit, what in ROWS:
        v = res.get(key)
        if isinstance(v, float):
            s = f"{v:12.3f}" if abs(v) < 100 else f"{v:12.1f}"
        elif v is None:
            s = f"{'n/a':>12s}"
        else:
            s = f"{v!s:>12s}"
        met = targets.get(key, {}).get("met")
        flag = "" if key not in targets else ("yes" if met else "NO" if met is False else "?")
        lines.append(f"{key:{w}s} {s}  {unit:7s} {flag:4s} {what}")
    return "\n".join(lines)


def run_suite(quick: bool = False, out: Path | None = RESULTS, skip: tuple = ()) -> dict:
    """Run every section not in ``skip``; write ``out`` (unless None) and return the results."""
    cfg = QUICK if quick else FULL
    t0 = time.monotonic()
    res: dict = {"machine": machine_info(), "quick": quick, "durations": cfg}
    res["errors"] = {}
    for name in SECTIONS:
        if name in skip:
            continue
        t_sec = time.monotonic()
        try:
            RUNNERS[name](res, cfg)
        except Exception as exc:  # one broken section must not lose the others' numbers
            progress(f"section {name} FAILED: {type(exc).__name__}: {exc}")
            res["errors"][name] = f"{type(exc).__name__}: {exc}"
        res.setdefault("section_wall_s", {})[name] = time.monotonic() - t_sec
    res["targets"] = check_targets(res)
    res["machine"]["loadavg_end"] = os.getloadavg()
    res["wall_s"] = time.monotonic() - t0
    res = _jsonable(res)
    if out is not None:
        Path(out).write_text(json.dumps(res, indent=2, sort_keys=False) + "\n")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="very short durations (smoke run)")
    ap.add_argument("--out", type=Path, default=RESULTS, help="results file (default bench/results.json)")
    ap.add_argument("--skip", nargs="*", default=[], choices=SECTIONS, help="sections to leave out")
    args = ap.parse_args(argv)
    res = run_suite(args.quick, args.out, tuple(args.skip))
    m = res["machine"]
    print(
        f"machine: {m['cpu_model']}, {m['cpu_count']} cores, {m['platform']}, python {m['versions']['python']}, "
        f"numpy {m['versions']['numpy']}, numba {m['versions']['numba']}, load {m['loadavg_start']}"
    )
    busy = max(m["loadavg_start"][0], m["loadavg_end"][0])
    if busy > 1.5:
        print(
            f"WARNING: the machine was busy (1-min load average up to {busy:.1f} on {m['cpu_count']} cores): "
            "process and timing numbers are pessimistic"
        )
    print(format_table(res))
    print(f"wall time {res['wall_s']:.0f} s; results in {args.out}")
    if res["errors"]:
        print(f"sections that failed: {res['errors']}")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
