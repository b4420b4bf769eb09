"""Same answer both ways: paper-1 with the paper's law through the processes (lockstep, MAVLink,
float32 fields) and in process give the same metrics within 1 cm and 0.01 rad.

Known residual: the upload cannot contain x_d(0) (the autopilot takes only samples stamped after
its clock), so it starts at x_d(1 ms), and the processes carry float32 fields; measured
differences are below 1 mm and 2 mrad.
"""

import numpy as np
import pytest

from gcs_tools.inprocess import run_scenario
from gcs_tools.metrics import METRIC_DOCS, compute_metrics
from simulator.scenario import load_scenario

pytestmark = pytest.mark.timeout(240)
TOL = {"m": 0.01, "rad": 0.01}


def test_paper_1_paper_same_metrics(flown):
    scenario = load_scenario("paper-1")
    via_processes, _ = flown("paper-1", "paper")
    in_process = run_scenario(scenario, "paper", control_rate_hz=250.0, physics_rate_hz=1000.0)
    a, b = compute_metrics(in_process, scenario), compute_metrics(via_processes, scenario)
    assert a["diverged"] is False and b["diverged"] is False
    compared, bad = 0, []
    for name, (unit, _) in METRIC_DOCS.items():
        if unit in TOL and isinstance(a[name], float):
            assert isinstance(b[name], float), name
            compared += 1
            if abs(a[name] - b[name]) > TOL[unit]:
                bad.append(f"{name}: in process {a[name]:.5f}, processes {b[name]:.5f}")
    assert compared >= 10 and not bad, bad
    # the same flight, step by step
    t = np.round(via_processes.t_s * 250.0).astype(int)
    dx = np.linalg.norm(in_process.position_ned_m[t] - via_processes.position_ned_m, axis=1)
    assert dx.max() < 0.01
