"""Same answer both ways, by construction: the in-process runner flies the real autopilot and
simulator joined by an in-memory HIL transport that rounds as the wire does, and uploads the
trajectory as SET_POSITION_TARGET_LOCAL_NED carries it; so the flight through the processes
(lockstep, MAVLink over UDP) is the same flight, step by step. The only differences left are in
what is logged: the run log through the processes comes from telemetry (float32 fields), so
metrics agree to float32 rounding, not bit for bit.
"""

import numpy as np
import pytest

from gcs_tools.metrics import METRIC_DOCS, compute_metrics
from gcs_tools.runners.inprocess import run_scenario
from simulator.scenario import load_scenario

pytestmark = pytest.mark.timeout(240)
TOL = {"m": 1e-5, "rad": 1e-5}  # float32 telemetry of the same numbers


@pytest.mark.parametrize("controller", ["paper", "lee"])
def test_paper_1_same_flight_both_ways(flown, controller):
    scenario = load_scenario("paper-1")
    via_processes, _ = flown("paper-1", controller)
    in_process = run_scenario(scenario, controller, control_rate_hz=250.0, physics_rate_hz=1000.0)
    a, b = compute_metrics(in_process, scenario), compute_metrics(via_processes, scenario)
    assert a["diverged"] is False and b["diverged"] is False
    compared, bad = 0, []
    for name, (unit, _) in METRIC_DOCS.items():
        if unit in TOL and isinstance(a[name], float):
            assert isinstance(b[name], float), name
            compared += 1
            if abs(a[name] - b[name]) > TOL[unit]:
                bad.append(f"{name}: in process {a[name]:.7f}, processes {b[name]:.7f}")
    assert compared >= 10 and not bad, bad
    # the same flight, step by step: the positions both logs hold are the same float32 numbers
    t = np.round(via_processes.t_s * 250.0).astype(int)
    assert len(t) == len(in_process) and np.array_equal(in_process.position_ned_m[t], via_processes.position_ned_m)


def test_estimator_run_same_flight_both_ways(tmp_path):
    """On the EKF with realistic sensors (HIL_GPS in the exchange) after the 5 s pre-roll: the
    same flight both ways, on the scenario's clock; the estimator's metrics in both reports."""
    from gcs_tools.runners.mavlink import load, run_one

    scenario = load("circle-gps-loss", 1.5)
    via_processes, _ = run_one(scenario, "lee", report_dir=tmp_path / "run", speed="max", plots=False)
    in_process = run_scenario(scenario, "lee", control_rate_hz=250.0, physics_rate_hz=1000.0)
    a, b = compute_metrics(in_process, scenario), compute_metrics(via_processes, scenario)
    assert a["diverged"] is False and b["diverged"] is False
    assert via_processes.metadata["autopilot_t0_s"] == in_process.metadata["preroll_s"] == 5.0
    for name in ("est_pos_err_rms_m", "est_att_err_rms_rad", "path_err_final_m", "track_err_final_m"):
        unit = METRIC_DOCS[name][0]
        assert isinstance(a[name], float) and abs(a[name] - b[name]) <= TOL[unit], (name, a[name], b[name])
    assert 0.0 < a["est_pos_err_rms_m"] < 1.0  # the realistic GPS's noise: an estimate, not the truth
    assert isinstance(a["est_nees_pv_mean"], float) and b["est_nees_pv_mean"] is None  # no covariance in a tlog
    t = np.round(via_processes.t_s * 250.0).astype(int)
    assert len(t) == len(in_process) and np.array_equal(in_process.position_ned_m[t], via_processes.position_ned_m)
    assert np.allclose(
        in_process.columns["est_position_ned_m"][t], via_processes.columns["est_position_ned_m"], atol=1e-6
    )  # fmt: skip (float32 telemetry)
