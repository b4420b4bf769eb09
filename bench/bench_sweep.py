"""Sweep throughput on Dask (``sitl-gcs sweep``'s engine): runs per second on a LocalCluster of 1
and 2 worker processes, their ratio, the per-task overhead against bare in-process runs of the same
scenario, and runs per second through the processes.

    .venv/bin/python bench/bench_sweep.py [--quick] [--rounds 3]

The tasks are those of a real sweep file (:func:`sweep_tasks`: paper-2a with the swept initial
cross velocity, so no two are equal). One LocalCluster of 2 workers is started and warmed (a task
on each worker: the imports and the numba cache load) before it is timed; "1 worker" pins the
tasks to one of them (the other idles, as in a 1-worker cluster). A round times
``client.map(run_task, ...)`` to the last result. The overhead compares one worker's wall time per
task with the same tasks' :func:`gcs_tools.runners.inprocess.run_scenario` called here one after the
other (what a task adds: its scheduling and transfer, the scenario written and loaded, the
metrics). Each figure is the median over ``rounds`` rounds, alternated (1 worker, 2 workers,
bare), with the range.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import textwrap
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def progress(text: str) -> None:
    sys.stderr.write(f"[bench_sweep] {text}\n")
    sys.stderr.flush()


def sweep_tasks(n: int, duration_s: float, runner: str = "in-process") -> list[dict]:
    from gcs_tools.sweep import check_runs, expand, load_spec

    text = f"""
    name: bench
    scenarios: [paper-2a]
    controllers: [paper]
    set: {{duration_s: {duration_s}}}
    random:
      initial.velocity_ned[1]: {{uniform: [-0.5, 0.5]}}
    samples: {n}
    seed: 1
    """
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.yaml"
        path.write_text(textwrap.dedent(text))
        spec = load_spec(path)
        tasks = expand(spec, runner)
        check_runs(spec, tasks)
    return tasks


def _timed_map(client, tasks, workers=None) -> float:
    """Wall time of mapping ``tasks`` to the last result (``workers``: only on these addresses)."""
    from dask.distributed import wait

    from gcs_tools.sweep.run_task import run_task

    t0 = time.perf_counter()
    futures = client.map(run_task, tasks, pure=False, workers=workers, allow_other_workers=False)
    wait(futures)
    wall = time.perf_counter() - t0
    errors = [f.result()["error"] for f in futures if f.result()["error"]]
    if errors:
        raise RuntimeError(f"{len(errors)} bench runs failed: {errors[0]}")
    return wall


def _bare(tasks) -> float:
    from gcs_tools.runners.inprocess import run_scenario
    from gcs_tools.sweep.expand import scenario_from_data

    with tempfile.TemporaryDirectory() as tmp:
        loaded = []  # loaded before the clock starts: the bare run is run_scenario alone
        for t in tasks:
            d = Path(tmp) / str(t["index"])
            d.mkdir()
            loaded.append(scenario_from_data(t["scenario_data"], t["scenario"], d))
        t0 = time.perf_counter()
        for t, scenario in zip(tasks, loaded):
            run_scenario(scenario, t["controller"], params=t["params"], clock=None)
        return time.perf_counter() - t0


def _stats(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "runs": values}


def measure_sweep(
    rounds: int = 3, n_tasks: int = 24, duration_s: float = 15.0, n_processes: int = 4, process_run_s: float = 3.0
) -> dict:
    """The figures of the module docstring (runs/s as {'median', 'min', 'max', 'runs'})."""
    from gcs_tools.sweep.run_task import run_task
    from gcs_tools.sweep.runner import open_client

    tasks = sweep_tasks(n_tasks, duration_s)
    progress(f"{n_tasks} in-process runs of paper-2a, {duration_s:g} s each, {rounds} rounds")
    progress("starting a LocalCluster of 2 workers (1 worker: the tasks pinned to one of them)")
    client, cluster = open_client(2, None)
    try:
        client.wait_for_workers(2, timeout=120)
        addresses = sorted(client.scheduler_info()["workers"])
        one = addresses[:1]
        warm = [client.submit(run_task, t, pure=False, workers=[a]) for t, a in zip(tasks, addresses)]
        client.gather(warm)  # each worker once: the imports, the numba cache load
        _bare(tasks[:1])  # warm this process too
        walls = {1: [], 2: [], "bare": []}
        for r in range(rounds):
            walls[1].append(_timed_map(client, tasks, workers=one))
            walls[2].append(_timed_map(client, tasks))
            walls["bare"].append(_bare(tasks))
            progress(
                f"round {r + 1}/{rounds}: 1 worker {n_tasks / walls[1][-1]:.2f} runs/s, 2 workers "
                f"{n_tasks / walls[2][-1]:.2f} runs/s, bare {n_tasks / walls['bare'][-1]:.2f} runs/s"
            )
        proc_wall = None
        if n_processes:  # 0: skipped (make test's quick run; tests/integration/test_sweep_processes.py flies one)
            proc_tasks = sweep_tasks(n_processes, process_run_s, runner="processes")
            progress(f"{n_processes} runs through the processes (paper-2a, {process_run_s:g} s each) on 2 workers")
            proc_wall = _timed_map(client, proc_tasks)
    finally:
        client.close()
        cluster.close()
    rate1 = [n_tasks / w for w in walls[1]]
    rate2 = [n_tasks / w for w in walls[2]]
    overhead = [w1 / wb - 1.0 for w1, wb in zip(walls[1], walls["bare"])]
    ratio = [b / a for a, b in zip(rate1, rate2)]
    return {
        "sweep_runs_per_s_1_worker": _stats(rate1),
        "sweep_runs_per_s_2_workers": _stats(rate2),
        "sweep_speedup_2_workers": _stats(ratio),
        "sweep_task_overhead": _stats(overhead),
        "sweep_bare_runs_per_s": _stats([n_tasks / w for w in walls["bare"]]),
        "sweep_processes_runs_per_s_2_workers": n_processes / proc_wall if proc_wall else None,
        "sweep_processes_run_s": process_run_s,
        "sweep_task": f"paper-2a, {duration_s:g} s simulated, 250/1000 Hz, {n_tasks} tasks per round",
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smoke run (its numbers mean little)")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    res = measure_sweep(1, 4, 0.5, 0) if args.quick else measure_sweep(args.rounds)
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
