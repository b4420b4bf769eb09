"""One run of a sweep, as a Dask task (or a plain call): a :data:`~gcs_tools.sweep.expand.Task`
in, a record out, never an exception.

The record holds the run's id and index, every metric of :func:`gcs_tools.metrics.compute_metrics`,
the divergence reason, the wall time and, when the run could not be flown or its log does not
cover the scenario (:func:`gcs_tools.metrics.check_complete`), the error text (``Type: message``)
with the metrics left null. Success is not decided here: the table decides it
from the metrics and the sweep file's criteria, so changing the criteria needs no re-run.

Runners: ``in-process`` (:func:`gcs_tools.runners.inprocess.run_scenario`: the real autopilot and
simulator session in this worker) and ``processes`` (:func:`gcs_tools.runners.mavlink.run_one`:
its own ``sitl-sim`` + ``sitl-autopilot`` pair on free ports, flown over MAVLink, metrics from the
autopilot's .tlog; children are started with ``subprocess.Popen``, which Dask's daemonic workers
allow). The swept scenario is written to a temporary file (the simulator process reads it) and
loaded by the scenario loader in both cases.
"""

from __future__ import annotations

import tempfile
import time
from typing import Any

from gcs_tools.sweep.expand import Task, scenario_from_data


def fly(task: Task, work_dir: str):
    """(RunLog, Scenario) of ``task``; raises whatever the runner raises."""
    scenario = scenario_from_data(task["scenario_data"], task["scenario"], work_dir)
    if task["runner"] == "processes":
        from gcs_tools.runners.mavlink import run_one

        if float(task["physics_rate_hz"]) != 1000.0:
            raise ValueError("through the processes the physics rate is the simulator's 1000 Hz")
        log, _ = run_one(
            scenario, task["controller"], report_dir=None, rate_hz=task["control_rate_hz"], params=task["params"]
        )
        return log, scenario
    from gcs_tools.runners.inprocess import run_scenario

    log = run_scenario(
        scenario,
        task["controller"],
        control_rate_hz=task["control_rate_hz"],
        physics_rate_hz=task["physics_rate_hz"],
        params=task["params"],
        clock=None,
    )
    return log, scenario


def run_task(task: Task) -> dict[str, Any]:
    """Fly ``task`` and return its record (see the module docstring); catches every Exception."""
    from gcs_tools.metrics import check_complete, compute_metrics, detect_divergence

    t0 = time.perf_counter()
    record: dict[str, Any] = {"run_id": task["run_id"], "index": task["index"], "error": None}
    try:
        with tempfile.TemporaryDirectory(prefix="sitl-sweep-") as tmp:
            log, scenario = fly(task, tmp)
        check_complete(log, scenario)  # a truncated log is a row with its reason, never metrics
        record["metrics"] = compute_metrics(log, scenario)
        record["diverge_reason"] = detect_divergence(log)[2]
    except Exception as exc:  # one bad run is a row with its reason, never the end of the sweep
        record["metrics"] = {}
        record["diverge_reason"] = None
        record["error"] = f"{type(exc).__name__}: {exc}".strip()
    record["wall_time_s"] = time.perf_counter() - t0
    return record
