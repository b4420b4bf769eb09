"""The scenario key ``estimator: truth | ekf`` (EST_TYPE on the in-process path), the run log's
optional estimate columns and the estimator metrics (error RMS, NEES with chi-square bounds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from gcs_tools.metrics import compute_metrics
from gcs_tools.run_log import OPTIONAL_COLUMNS, RunLog, RunLogBuilder, RunLogError
from gcs_tools.runners.inprocess import prepare
from simulator.scenario import EST_TYPES, load_scenario
from sitl_common.vehicle_config import load_vehicle


def _scenario(tmp_path, **extra):
    data = {
        "duration_s": 2.0,
        "initial": {"position_ned": [0, 0, 0]},
        "trajectory": {"type": "hold", "position_ned": [0, 0, 0]},
        **extra,
    }
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_scenario(path)


def test_estimator_key_defaults_to_truth_and_sets_est_type(tmp_path):
    assert _scenario(tmp_path).estimator == "truth"
    assert all(load_scenario(n).estimator == "truth" for n in ("paper-2a", "circle-wind-mass"))
    vehicle = load_vehicle()
    for word in ("truth", "ekf"):
        _, ap = prepare(_scenario(tmp_path, estimator=word), "paper", 250.0, 1000.0, None, vehicle)
        assert ap.params["EST_TYPE"] == EST_TYPES[word] and ap.estimating == (word == "ekf")
    _, ap = prepare(_scenario(tmp_path, estimator="ekf"), "paper", 250.0, 1000.0, {"EST_TYPE": 0}, vehicle)
    assert ap.params["EST_TYPE"] == 0  # an explicit parameter wins


def _log(n=400, estimator=True, pos_err=0.1, nees_scale=1.0, seed=0):
    rng = np.random.default_rng(seed)
    b = RunLogBuilder(capacity=n, estimator=estimator)
    for i in range(n):
        x = np.array([0.01 * i, 0.0, -1.0])
        row = dict(t_s=0.01 * i, position_ned_m=x, velocity_ned_m_s=np.zeros(3), q_wxyz=np.array([1.0, 0, 0, 0]))
        b.append(**row)
        if estimator:
            i_ = len(b) - 1
            b.column("est_position_ned_m")[i_] = x + [pos_err, 0.0, 0.0]
            b.column("est_velocity_ned_m_s")[i_] = 0.0
            ang = 0.02
            b.column("est_q_wxyz")[i_] = [math.cos(ang / 2), math.sin(ang / 2), 0.0, 0.0]
            b.column("est_nees_pv")[i_] = nees_scale * rng.chisquare(6)
            b.column("est_nees_att")[i_] = nees_scale * rng.chisquare(3)
    return b.build()


def test_metrics_of_an_estimator_run():
    m = compute_metrics(_log())
    assert m["est_pos_err_rms_m"] == pytest.approx(0.1)
    assert m["est_att_err_rms_rad"] == pytest.approx(0.02, rel=1e-6)
    assert m["est_nees_pv_lo"] < m["est_nees_pv_mean"] < m["est_nees_pv_hi"]
    assert m["est_nees_att_lo"] < m["est_nees_att_mean"] < m["est_nees_att_hi"]
    bad = compute_metrics(_log(nees_scale=3.0))  # an overconfident filter falls outside
    assert bad["est_nees_pv_mean"] > bad["est_nees_pv_hi"] and bad["est_nees_att_mean"] > bad["est_nees_att_hi"]


def test_truth_runs_have_no_estimator_columns_nor_metrics(tmp_path):
    log = _log(estimator=False)
    assert not set(OPTIONAL_COLUMNS) & set(log.columns)
    assert all(compute_metrics(log)[k] is None for k in ("est_pos_err_rms_m", "est_nees_pv_mean"))
    est = _log()
    back = RunLog.load_npz(est.save_npz(tmp_path / "r.npz"))
    assert np.array_equal(back.est_position_ned_m, est.est_position_ned_m)
    assert "est_nees_att" in back.csv_header()
    with pytest.raises(RunLogError, match="unknown columns"):
        RunLog({**est.columns, "est_bogus": est.t_s})


def test_estimate_figure_only_for_estimator_runs():
    from gcs_tools.plots import run_figures

    est = run_figures(_log(n=50))
    assert "estimate" in est
    ax_err = est["estimate"].axes[0]
    assert max(abs(v) for line in ax_err.lines[:1] for v in line.get_ydata()) == pytest.approx(0.1)
    assert "estimate" not in run_figures(_log(n=50, estimator=False))
