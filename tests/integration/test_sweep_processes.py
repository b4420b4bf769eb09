"""A sweep task through the real processes (``--through-processes``: its own sitl-sim +
sitl-autopilot on free ports, flown over MAVLink, metrics from the .tlog) gives the metrics of the
same task in process: the swept values (here a 60 deg initial tilt given as an Euler key) reach
the simulator process through the swept scenario file."""

from __future__ import annotations

import textwrap

import pytest

from gcs_tools.sweep import check_runs, expand, load_spec
from gcs_tools.sweep.run_task import run_task


def test_a_task_through_the_processes_gives_the_in_process_metrics(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        textwrap.dedent(
            """
            name: through-processes
            scenarios: [paper-3]
            controllers: [lee]
            set: {duration_s: 1.0, initial.attitude.roll_deg: 60.0}
            """
        )
    )
    spec = load_spec(path)
    records = {}
    for runner in ("in-process", "processes"):
        tasks = expand(spec, runner)
        check_runs(spec, tasks)
        records[runner] = run_task(tasks[0])
        assert records[runner]["error"] is None, records[runner]["error"]
    ours, theirs = records["in-process"]["metrics"], records["processes"]["metrics"]
    assert theirs["run_duration_s"] == pytest.approx(1.0)
    assert theirs["tilt_max_deg"] >= 60.0 - 1e-6  # it started tilted: the swept attitude reached sitl-sim
    for name in ("pos_err_peak_m", "tilt_max_deg", "z_below_max_m", "att_err_peak_rad"):
        assert theirs[name] == pytest.approx(ours[name], rel=1e-6, abs=1e-9), name  # float32 on the wire
