"""A small sweep on a Dask LocalCluster of 2 worker processes (tcp on 127.0.0.1) gives the same
table as the same sweep run serially in this process, failed runs included as rows with their
reason (the autopilot refuses the 120 m/s upload of 60 rad/s on the 2 m circle)."""

from __future__ import annotations

import io
import textwrap

from gcs_tools.sweep import run_sweep
from gcs_tools.sweep.results import NONDETERMINISTIC, read_table

SPEC = """
name: cluster-vs-serial
scenarios: [paper-2a]
controllers: [paper, lee]
set: {duration_s: 0.4}
grid:
  trajectory.omega_rad_s: [5.25, 60.0]
  initial.attitude.roll_deg: [0.0, 30.0]
random:
  initial.velocity_ned[1]: {uniform: [-1, 1]}
  params.PAP_KV: {normal: [1.5, 0.1]}
samples: 2
seed: 11
success: {diverged: false, path_err_final_m: {lt: 0.5}}
"""


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in NONDETERMINISTIC} for r in rows]


def test_two_workers_give_the_serial_table(tmp_path):
    spec = tmp_path / "sweep.yaml"
    spec.write_text(textwrap.dedent(SPEC))
    serial = run_sweep(spec, tmp_path / "serial", workers=0, err=io.StringIO())
    progress = io.StringIO()
    parallel = run_sweep(spec, tmp_path / "cluster", workers=2, err=progress)
    assert "LocalCluster, 2 worker(s)" in progress.getvalue()
    assert "16/16 runs" in progress.getvalue()
    rows = read_table(parallel["parquet"])
    assert len(rows) == 16
    assert _strip(rows) == _strip(read_table(serial["parquet"]))
    failed = [r for r in rows if r["error"]]
    assert len(failed) == 8 and all(r["trajectory.omega_rad_s"] == 60.0 for r in failed)
    assert all("refused the flight" in r["error"] for r in failed)
    flown = [r for r in rows if not r["error"]]
    assert all(r["path_err_peak_m"] is not None and r["run_duration_s"] > 0.39 for r in flown)
