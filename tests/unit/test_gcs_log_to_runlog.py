"""log_to_runlog: a synthetic .tlog (messages as the autopilot and simulator send them) becomes
one RunLog row per control step, with the simulator's thrust taken one period later."""

import os
import struct

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from gcs_tools.log_to_runlog import read_tlog, tlog_to_runlog  # noqa: E402
from gcs_tools.run_log import RunLogError  # noqa: E402

PERIOD_MS = 4


def _write(path, msgs):
    with open(path, "wb") as f:
        for i, (mav, msg) in enumerate(msgs):
            f.write(struct.pack(">Q", 1_700_000_000_000_000 + i))
            buf = msg.pack(mav)
            mav.seq = (mav.seq + 1) & 0xFF
            f.write(buf)


def _run(path, n=50, diverge_at=None, truncate_ms=True, boot_ms=0, ctrl_type=None, truth_odometry=False):
    ap = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    sim = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    msgs = []
    if ctrl_type is not None:  # as the autopilot answers PARAM_REQUEST_READ (INT32, bytes in a float)
        value = struct.unpack("<f", struct.pack("<i", ctrl_type))[0]
        msgs.append((ap, ap.param_value_encode(b"CTRL_TYPE", value, mavlink2.MAV_PARAM_TYPE_INT32, 58, 3)))
    for k in range(n):
        t_ms = boot_ms + k * PERIOD_MS
        # the autopilot's time_boot_ms is int(now * 1000): sometimes one ms short
        ap_ms = t_ms - 1 if (truncate_ms and k % 3 == 1) else t_ms
        x = 1000.0 if diverge_at is not None and k >= diverge_at else 0.01 * k
        msgs.append((sim, sim.named_value_float_encode(t_ms, b"THRUST_N", 40.0 + k)))
        msgs.append((sim, sim.named_value_float_encode(t_ms, b"TETHER_N", 2.0 * k)))
        msgs.append((sim, sim.named_value_float_encode(t_ms, b"TRUE_MASS", 4.0 if k < 25 else 6.0)))
        msgs.append((ap, ap.local_position_ned_encode(ap_ms, x, 0.0, -1.0, 0.5, 0.0, 0.0)))
        if truth_odometry:  # EST_TYPE 1: the autopilot logs the simulator's truth; its telemetry is the estimate
            nan21 = [float("nan")] + [0.0] * 20
            odom = sim.odometry_encode(t_ms * 1000, 1, 1, x + 0.25, 0.0, -1.0, [1.0, 0.0, 0.0, 0.0], 0.5, 0.0, 0.0,
                                       0.0, 0.0, 0.1, nan21, nan21, 0, 0, 100)  # fmt: skip
            msgs.append((sim, odom))
        msgs.append((ap, ap.attitude_quaternion_encode(ap_ms, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1)))
        if k >= 2:  # the controller flies from step 2 on
            msgs.append((ap, ap.position_target_local_ned_encode(ap_ms, 1, 0, 0.02 * k, 0, -1, 1, 0, 0, 0, 0, 0, 0, 0)))
            msgs.append((ap, ap.named_value_float_encode(ap_ms, b"ATT_ERR", 0.001 * k)))
            msgs.append((ap, ap.named_value_float_encode(ap_ms, b"T1", 0.5 * k)))
    _write(path, msgs)


def test_rows_per_control_step_with_truth_aligned(tmp_path):
    p = tmp_path / "a.tlog"
    _run(p)
    log = tlog_to_runlog(p, control_rate_hz=250.0, t_offset_s=0.0)
    k = np.arange(2, 50)
    np.testing.assert_allclose(log.t_s, k * PERIOD_MS * 1e-3)
    np.testing.assert_allclose(log.position_ned_m[:, 0], 0.01 * k, rtol=1e-6)
    np.testing.assert_allclose(log.x_ref_ned_m[:, 0], 0.02 * k, rtol=1e-6)
    np.testing.assert_allclose(log.att_err_rad, 0.001 * k, rtol=1e-5)
    np.testing.assert_allclose(log.tether_tension_n, 2.0 * k)
    # thrust acting over the step after the command = the simulator's value one period later
    np.testing.assert_allclose(log.thrust_n[:-1], 40.0 + k[:-1] + 1)
    assert np.isnan(log.thrust_n[-1])
    assert log.mass_true_kg[0] == 4.0 and log.mass_true_kg[-1] == 6.0
    assert np.all(np.isnan(log.motor_speeds_rad_s))
    assert not log.diverged


def test_rate_inferred_and_time_window(tmp_path):
    p = tmp_path / "a.tlog"
    _run(p, truncate_ms=False)
    log = tlog_to_runlog(p, t_end_s=0.1, t_offset_s=0.02)
    # inferred from the telemetry's spacing: a sample rate, not claimed to be the control rate
    assert log.metadata["sample_rate_hz"] == pytest.approx(250.0) and "control_rate_hz" not in log.metadata
    assert log.t_s[0] == pytest.approx(0.0) and log.t_s[-1] == pytest.approx(0.08)


def test_cut_at_divergence(tmp_path):
    p = tmp_path / "a.tlog"
    _run(p, diverge_at=30)
    log = tlog_to_runlog(p, control_rate_hz=250.0, t_offset_s=0.0)
    assert log.diverged and log.metadata["diverge_t_s"] == pytest.approx(30 * PERIOD_MS * 1e-3)
    assert np.all(np.abs(log.position_ned_m) < 100)


def test_not_a_tlog(tmp_path):
    p = tmp_path / "x.tlog"
    p.write_bytes(b"hello world, this is not mavlink at all" * 10)
    with pytest.raises(RunLogError, match="x.tlog"):
        tlog_to_runlog(p)
    with pytest.raises(RunLogError, match="cannot read"):
        list(read_tlog(tmp_path / "missing.tlog"))


def test_hand_recorded_log_starts_at_zero_and_names_its_controller(tmp_path):
    """A recording started 87 s after boot: times (so settle times) from the log's start, the
    controller from the CTRL_TYPE the log holds, not 'controller unknown'."""
    from gcs_tools.metrics import compute_metrics
    from gcs_tools.run_log import run_title

    p = tmp_path / "hand.tlog"
    _run(p, boot_ms=87_000, ctrl_type=2)
    log = tlog_to_runlog(p)
    assert log.t_s[0] == 0.0 and log.t_s[-1] == pytest.approx(47 * PERIOD_MS * 1e-3)
    assert log.metadata["autopilot_t0_s"] == pytest.approx(87.008)
    assert log.metadata["controller"] == "lee"
    assert run_title(log.metadata) == "recorded hand.tlog / lee"
    m = compute_metrics(log)
    assert 0.0 <= m["att_err_settle_s"] <= log.duration_s
    _run(p, boot_ms=87_000)
    assert "no CTRL_TYPE in the log" in run_title(tlog_to_runlog(p).metadata)


def test_estimator_run_truth_from_odometry_estimate_from_telemetry(tmp_path):
    p = tmp_path / "a.tlog"
    _run(p, truth_odometry=True)
    log = tlog_to_runlog(p, control_rate_hz=250.0, t_offset_s=0.0)
    k = np.arange(2, 50)
    np.testing.assert_allclose(log.position_ned_m[:, 0], 0.01 * k + 0.25, rtol=1e-6)  # the truth
    np.testing.assert_allclose(log.est_position_ned_m[:, 0], 0.01 * k, rtol=1e-6)  # what it flew on
    assert log.metadata["estimator"] == "ekf" and np.all(np.isnan(log.est_nees_pv))
    from gcs_tools.metrics import compute_metrics

    assert compute_metrics(log)["est_pos_err_rms_m"] == pytest.approx(0.25, rel=1e-5)
    plain = tmp_path / "b.tlog"
    _run(plain)
    assert "est_position_ned_m" not in tlog_to_runlog(plain, control_rate_hz=250.0).columns
