"""Turbulence, a gust, a failure by parameter and an injected failure fly the same through the
processes as in process (they share the Session; the scenario's events land on the same
physics step either way): the positions both logs hold are the same float32 numbers, and both
run logs list the same failures (the processes' from the simulator's STATUSTEXT in the .tlog,
on the 10 ms truth grid; in process from the session)."""

import numpy as np
import pytest
import yaml

from gcs_tools.runners.inprocess import run_scenario
from gcs_tools.runners.mavlink import run_one
from simulator.scenario import load_scenario

pytestmark = pytest.mark.timeout(240)

SCENARIO = {
    "name": "disturbed-hover",
    "duration_s": 3.0,
    "initial": {"position_ned": [0.0, 0.0, -2.0]},
    "trajectory": {"type": "hold", "position_ned": [0.0, 0.0, -2.0]},
    "environment": {
        "drag": {"mu1": 0.172, "mu2": 0.0025},
        "wind_ned": [2.0, 0.0, 0.0],
        "turbulence": {"intensity_m_s": 2.0, "length_scale_m": 5.0, "seed": 4},
    },
    "events": [
        {"t_s": 0.5, "gust": {"amplitude_ned": [0.0, 5.0, 0.0], "duration_s": 1.0}},
        {"t_s": 1.5, "set": {"SIM_ENGINE_FAIL": 1, "SIM_ENGINE_MUL": 0.8}},
        {"t_s": 2.5, "failure": {"unit": "motor", "type": "wrong", "instance": 2}},
    ],
}


def test_disturbances_and_failures_same_flight_both_ways(tmp_path):
    path = tmp_path / "disturbed-hover.yaml"
    path.write_text(yaml.safe_dump(SCENARIO))
    scenario = load_scenario(path)
    via_processes, _ = run_one(scenario, "paper-adaptive", report_dir=tmp_path / "run", plots=False)
    in_process = run_scenario(scenario, "paper-adaptive")
    t = np.round(via_processes.t_s * 250.0).astype(int)
    assert len(t) == len(in_process)
    assert np.array_equal(in_process.position_ned_m[t], via_processes.position_ned_m)
    # the disturbances did something: the vehicle moved off its point by more than float noise
    assert np.max(np.abs(in_process.position_ned_m[:, 1])) > 1e-3
    want = ["SIM_ENGINE_FAIL 1 x0", "SIM_ENGINE_FAIL 1 x0.8", "motor 2 wrong (thrust x0.7)"]
    a, b = in_process.metadata["injections"], via_processes.metadata["injections"]
    assert [w for _, w in a] == want and [w for _, w in b] == want, (a, b)
    assert [ti for ti, _ in a] == [1.5, 1.5, 2.5]
    assert all(abs(tb - ta) <= 0.02 for (ta, _), (tb, _) in zip(a, b)), (a, b)
    summary = (tmp_path / "run" / "summary.md").read_text()
    assert "failure injected at t = 2.49" in summary and "motor 2 wrong" in summary  # t on the 10 ms truth grid
