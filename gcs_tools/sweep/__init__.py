"""Monte-Carlo sweeps of scenarios x controllers x swept values, on Dask (``sitl-gcs sweep``).

The modules, in the order a sweep goes through them: :mod:`~gcs_tools.sweep.spec` (the sweep
file), :mod:`~gcs_tools.sweep.keys` (where a swept value goes), :mod:`~gcs_tools.sweep.expand`
(the runs, their seeds and ids, checked before anything runs), :mod:`~gcs_tools.sweep.run_task`
(one run as a Dask task), :mod:`~gcs_tools.sweep.runner` (Dask or serial, progress),
:mod:`~gcs_tools.sweep.results` (results.jsonl, .parquet, .csv), :mod:`~gcs_tools.sweep.summary`
(summary.md and figures). :func:`run_sweep` strings them together.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TextIO

from gcs_tools.sweep.expand import check_runs, expand
from gcs_tools.sweep.results import ResultsLog, build_rows, write_tables
from gcs_tools.sweep.runner import Progress, execute
from gcs_tools.sweep.spec import SweepSpec, SweepSpecError, load_spec
from gcs_tools.sweep.summary import write_summary


def run_sweep(
    spec: SweepSpec | str | Path,
    report_dir: str | Path,
    *,
    workers: int = 1,
    scheduler: str | None = None,
    through_processes: bool = False,
    resume: bool = False,
    err: TextIO | None = None,
    task_fn=None,
) -> dict:
    """Run every run of ``spec`` not yet in ``report_dir`` (with ``resume``) and write the tables
    and the summary. Returns {'rows': [...], 'summary', 'parquet', 'csv', 'ran', 'skipped'}.

    Raises SweepSpecError (nothing has run) for an invalid file, key or value."""
    import sys

    err = sys.stderr if err is None else err
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    tasks = expand(spec, "processes" if through_processes else "in-process")
    check_runs(spec, tasks)
    out = Path(report_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = ResultsLog(out)
    done = log.read() if resume else {}
    todo = [t for t in tasks if t["run_id"] not in done]
    where = scheduler or ("this process, serially" if workers == 0 else f"LocalCluster, {workers} worker(s)")
    err.write(f"sweep {spec.name}: {len(tasks)} runs ({len(tasks) - len(todo)} already in {out}) on {where}\n")
    progress = Progress(f"sweep {spec.name}", len(tasks), len(tasks) - len(todo), err)
    t0 = progress.clock()
    log.start(resume)
    interrupted = None
    try:
        kwargs = {} if task_fn is None else {"task_fn": task_fn}
        execute(todo, log, progress, workers=workers, scheduler=scheduler, **kwargs)
    except KeyboardInterrupt as exc:  # the tables of what finished, then stop (--resume goes on)
        interrupted = exc
    finally:
        log.close()
        progress.finish()
    wall = progress.clock() - t0
    rows = build_rows(tasks, log.read(), spec.success)
    paths = write_tables(rows, spec.swept_keys, out)
    history_path = out / "sweep.json"
    history = []
    if resume and history_path.is_file():
        try:
            history = list(json.loads(history_path.read_text()).get("invocations", []))
        except (ValueError, AttributeError):
            history = []
    if todo:
        history.append({"ran": len(todo), "wall_s": round(wall, 2), "on": where})
    history_path.write_text(json.dumps({"spec": spec.source, "runs": len(tasks), "invocations": history}, indent=1))
    info = {"runner": "through the sitl-sim + sitl-autopilot processes" if through_processes else "in process"}
    for h in history:
        rate = f" ({h['ran'] / h['wall_s']:.2f} runs/s)" if h["wall_s"] > 0 else ""
        info.setdefault("ran", [])
        info["ran"].append(f"{h['ran']} runs in {h['wall_s']:.1f} s wall{rate} on {h['on']}")
    if "ran" in info:
        info["ran"] = "; ".join(info["ran"])
    walls = sorted(r["wall_time_s"] for r in rows if r["wall_time_s"] is not None)
    if walls:
        info["the runs themselves"] = (
            f"{sum(walls):.1f} s of wall time in all, {walls[len(walls) // 2]:.2f} s median per run"
        )
    summary = write_summary(spec, rows, out, n_tasks=len(tasks), info=info)
    if interrupted is not None:
        err.write(f"sweep {spec.name}: interrupted; {len(rows)} of {len(tasks)} runs in {out} (--resume continues)\n")
        raise interrupted
    return {"rows": rows, "summary": summary, **paths, "ran": len(todo), "skipped": len(tasks) - len(todo)}


__all__ = ["run_sweep", "load_spec", "expand", "check_runs", "SweepSpec", "SweepSpecError"]
