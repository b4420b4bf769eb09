"""Beyond the paper (issue 11): the vehicle flown on its EKF (EST_TYPE 1) with the `realistic`
sensors. Targets as claims, set before the `--all` runs from what the sensors allow: the
estimate within a few GPS noise figures of the truth, and the flight close to the same flight on
the truth. paper-2a-realistic also gets the paper's own case-2a claims (Fig. 7): do they survive
real sensors?"""

from __future__ import annotations

from gcs_tools.claims.base import _Builder
from gcs_tools.claims.case2 import _case2a
from gcs_tools.claims.disturbed import _target

PAPER_2A_REALISTIC = "paper-2a-realistic"  # config/scenarios/paper-2a-realistic.yaml
CIRCLE_GPS_LOSS = "circle-gps-loss"  # config/scenarios/circle-gps-loss.yaml


def _estimate_targets(b: _Builder, s: str) -> None:
    # 11c's filter reaches 0.2 m / 0.02 rad RMS on a synthetic loop (tests/unit/test_estimator.py)
    _target(b, f"{s}.est_pos_rms", "estimate's position error RMS below 0.2 m", "est_pos_err_rms_m", 0.2, "m")
    _target(b, f"{s}.est_att_rms", "estimate's attitude error RMS below 0.02 rad", "est_att_err_rms_rad", 0.02, "rad")


def _paper_2a_realistic(b: _Builder, scenario) -> None:
    """paper-2a on the EKF with realistic sensors: the paper's claims, and the estimate's error."""
    _case2a(b, scenario)
    _estimate_targets(b, PAPER_2A_REALISTIC)


def _circle_gps_loss(b: _Builder, scenario) -> None:
    """paper-1-free's circle on the EKF, GPS off from 6 s to 9 s."""
    s = CIRCLE_GPS_LOSS
    _estimate_targets(b, s)
    # 3 s of dead reckoning: 0.5 b t^2 with a residual accelerometer bias of ~0.05 m/s^2 is ~0.2 m
    _target(b, f"{s}.est_pos_max", "estimate's position error peaks below 0.5 m", "est_pos_err_max_m", 0.5, "m")
    _target(
        b, f"{s}.path_during", "path error from the loss on peaks below 0.25 m", "path_err_after_event_peak_m", 0.25,
        "m",
    )  # fmt: skip
    _target(
        b, f"{s}.est_recovered", "estimate's position error below 0.15 m in the last 20 % (GPS back)",
        "est_pos_err_final_m", 0.15, "m",
    )  # fmt: skip
    _target(b, f"{s}.path_final", "mean path error below 0.1 m in the last 20 %", "path_err_final_m", 0.1, "m")


CASES = {PAPER_2A_REALISTIC: _paper_2a_realistic, CIRCLE_GPS_LOSS: _circle_gps_loss}
