"""The estimator's metrics (runs flown with EST_TYPE 1, i.e. scenario ``estimator: ekf``): the
estimate's error against the truth and its consistency, from a run log's optional ``est_*``
columns (:data:`gcs_tools.run_log.OPTIONAL_COLUMNS`). None for runs on the truth.

Consistency: the mean NEES of position + velocity (6 dof) and of the attitude (3 dof) with the
two-sided 95 % chi-square bounds of a mean of n independent values. Consecutive rows of a run
are strongly correlated (the filter's errors change over a GPS interval or more), so n is the
number of :data:`INDEPENDENT_S` windows of the run, not the rows: the bounds are a rough guide,
a mean far outside them is a badly tuned (or wrong) filter.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from autopilot.estimation.ins_ekf import attitude_error_rad, chi2_bounds
from sitl_common.rotation import quat_to_rotation

FINAL_FRACTION = 0.2  # as gcs_tools.metrics: "final" = the last 20 % of the run
INDEPENDENT_S = 1.0  # rows closer than this count as one sample for the NEES bounds

EST_METRIC_DOCS: dict[str, tuple[str, str]] = {
    "est_pos_err_rms_m": ("m", "RMS of |x_est - x| (estimator runs)"),
    "est_att_err_rms_rad": ("rad", "RMS of the angle of R_est^T R (estimator runs)"),
    "est_pos_err_max_m": ("m", "max |x_est - x| (estimator runs)"),
    "est_pos_err_final_m": ("m", "mean |x_est - x|, last 20 % (estimator runs)"),
    "est_nees_pv_mean": ("", "mean NEES of position + velocity (6 dof; consistent: about 6)"),
    "est_nees_pv_lo": ("", "lower 95 % chi-square bound of est_nees_pv_mean"),
    "est_nees_pv_hi": ("", "upper 95 % chi-square bound of est_nees_pv_mean"),
    "est_nees_att_mean": ("", "mean NEES of the attitude (3 dof; consistent: about 3)"),
    "est_nees_att_lo": ("", "lower 95 % chi-square bound of est_nees_att_mean"),
    "est_nees_att_hi": ("", "upper 95 % chi-square bound of est_nees_att_mean"),
}


def attitude_errors_rad(q_est_wxyz: np.ndarray, q_wxyz: np.ndarray) -> np.ndarray:
    """Per row, the angle [rad] of R_est^T R (NaN where a quaternion is not finite)."""
    out = np.full(len(q_wxyz), np.nan)
    for i, (a, b) in enumerate(zip(q_est_wxyz, q_wxyz)):
        if np.isfinite(a).all() and np.isfinite(b).all():
            out[i] = float(np.linalg.norm(attitude_error_rad(quat_to_rotation(a), quat_to_rotation(b))))
    return out


def estimator_metrics(columns, t_s: np.ndarray) -> dict[str, Any]:
    """The :data:`EST_METRIC_DOCS` metrics of a run log's columns (a mapping), all None without
    the ``est_*`` columns."""
    m: dict[str, Any] = {name: None for name in EST_METRIC_DOCS}
    if "est_position_ned_m" not in columns or len(t_s) == 0:
        return m
    x, xe = columns["position_ned_m"], columns["est_position_ned_m"]
    q, qe = columns["q_wxyz"], columns["est_q_wxyz"]
    ok = np.isfinite(xe).all(axis=1) & np.isfinite(x).all(axis=1)
    if not ok.any():
        return m
    err = np.linalg.norm(xe[ok] - x[ok], axis=1)
    m["est_pos_err_rms_m"] = float(np.sqrt(np.mean(err**2)))
    m["est_pos_err_max_m"] = float(np.max(err))
    t_ok = t_s[ok]
    m["est_pos_err_final_m"] = float(np.mean(err[t_ok >= t_ok[0] + (1.0 - FINAL_FRACTION) * (t_ok[-1] - t_ok[0])]))
    ang = attitude_errors_rad(qe[ok], q[ok])
    m["est_att_err_rms_rad"] = math.sqrt(float(np.nanmean(np.square(ang))))
    span = float(t_s[ok][-1] - t_s[ok][0])
    n = max(1, int(span / INDEPENDENT_S))
    for key, dof in (("pv", 6), ("att", 3)):
        nees = columns[f"est_nees_{key}"]
        nees = nees[np.isfinite(nees)]
        if nees.size:
            m[f"est_nees_{key}_mean"] = float(np.mean(nees))
            m[f"est_nees_{key}_lo"], m[f"est_nees_{key}_hi"] = chi2_bounds(dof, n)
    return m
