"""autopilot.estimation: the EKF on synthetic noisy sensors of a known trajectory (seeded):
error, consistency (NEES within the chi-square 95 % band), convergence from a wrong initial
attitude, GPS latency compensation, the convergence test for arming, the samples' validation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from estimation_sim import SensorSpec, run, truth

from autopilot.estimation.estimator import PARAMS, Estimator
from autopilot.estimation.ins_ekf import attitude_error_rad, chi2_bounds
from autopilot.estimation.samples import ImuSample, gps_sample, imu_sample
from sitl_common.geodesy import LocalTangentPlane
from sitl_common.rotation import unit_quat_rotation

DEFAULTS = {s.name: s.default for s in PARAMS}
SKIP_S = 5.0  # the first seconds (alignment, first fixes) are not scored


def _score(runs):
    """(mean NEES pos/vel, mean NEES att, pos RMS [m], att RMS [rad], samples per run)."""
    pv, att, pe, ae = [], [], [], []
    for out in runs:
        for tr, (p, v, R, P) in out:
            if tr.t_s < SKIP_S:
                continue
            e = np.concatenate([tr.p - p, tr.v - v])
            pv.append(e @ np.linalg.solve(P[:6, :6], e))
            th = attitude_error_rad(R, tr.R)
            att.append(th @ np.linalg.solve(P[6:9, 6:9], th))
            pe.append(float(np.linalg.norm(tr.p - p)))
            ae.append(float(np.linalg.norm(th)))
    rms = lambda a: math.sqrt(float(np.mean(np.square(a))))  # noqa: E731
    return float(np.mean(pv)), float(np.mean(att)), rms(pe), rms(ae)


def _runs(spec, seeds, duration_s=15.0, **params):
    out = []
    for seed in seeds:
        est = Estimator({**DEFAULTS, **params})
        out.append(run(est, duration_s, spec, seed, every=20))
    return out


@pytest.fixture(scope="module")
def consistent_runs():
    return _runs(SensorSpec(), range(4))


def test_error_small_and_nees_in_the_chi_square_band(consistent_runs):
    nees_pv, nees_att, pos_rms, att_rms = _score(consistent_runs)
    # 4 independent runs: the run-averaged NEES at a time is chi2(4 dof)/4; its time average is
    # less spread, so the band of one instant is a (loose) bound on it
    lo6, hi6 = chi2_bounds(6, 4)
    lo3, hi3 = chi2_bounds(3, 4)
    assert lo6 <= nees_pv <= hi6, nees_pv
    assert lo3 <= nees_att <= hi3, nees_att
    assert pos_rms < 0.2  # GPS 0.3 m horizontal, 0.5 m vertical: the filter does better
    assert att_rms < 0.02


def test_biases_are_estimated():
    est = Estimator(DEFAULTS)
    spec = SensorSpec()
    run(est, 15.0, spec, seed=7, every=100)
    assert np.allclose(est.ekf.bg, spec.gyro_bias, atol=2e-3)
    assert np.allclose(est.ekf.ba, spec.accel_bias, atol=0.05)


def test_an_overconfident_filter_fails_the_nees_band():
    """The test can fail: a filter told the gyro is 30 times better than it is is inconsistent."""
    runs = _runs(SensorSpec(gyro_noise=0.03), range(2), duration_s=10.0)
    _, nees_att, _, _ = _score(runs)
    assert nees_att > chi2_bounds(3, 2)[1]


def test_gps_latency_compensation_beats_none():
    spec = SensorSpec(gps_lag_s=0.2)
    compensated = _score(_runs(spec, (1,), duration_s=12.0, EST_GPS_DELAY=200.0))
    ignored = _score(_runs(spec, (1,), duration_s=12.0, EST_GPS_DELAY=0.0))
    assert compensated[2] < 0.5 * ignored[2], (compensated, ignored)  # position RMS
    assert compensated[3] < 0.5 * ignored[3], (compensated, ignored)  # attitude RMS
    lo6, hi6 = chi2_bounds(6, 1)
    assert compensated[0] < hi6 * 2.0 < ignored[0]


def test_converges_from_a_wrong_initial_attitude():
    est = Estimator(DEFAULTS)
    spec = SensorSpec()
    run(est, 0.05, spec, seed=3, every=1)  # aligned on the true attitude
    # then the attitude is knocked 0.5 rad off (a bad alignment), with an honest covariance
    ekf = est.ekf
    wrong = unit_quat_rotation(np.array([math.cos(0.25), math.sin(0.25), 0.0, 0.0]))
    R_bad = ekf.R @ wrong
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(R_bad).as_quat()  # x, y, z, w
    ekf.x[6:10] = [q[3], q[0], q[1], q[2]]
    ekf.R = unit_quat_rotation(ekf.x[6:10])
    ekf.P[6:9, 6:9] = np.eye(3) * 0.5**2
    tr = truth(0.05, 2.0)
    assert np.linalg.norm(attitude_error_rad(ekf.R, tr.R)) > 0.45
    out = run(est, 6.0, spec, seed=4, every=20)
    late = [np.linalg.norm(attitude_error_rad(R, t.R)) for t, (_, _, R, _) in out if t.t_s > 4.0]
    assert max(late) < 0.03


def test_a_gps_rejected_for_good_resets_the_position():
    est = Estimator(DEFAULTS)
    jump = np.array([20.0, -10.0, 0.0])
    out = run(est, 9.0, SensorSpec(), seed=5, rest_s=30.0, every=20, gps_jump=(2.0, jump))
    before = [p for tr, (p, _, _, _) in out if 2.5 <= tr.t_s <= 6.5]
    assert max(np.linalg.norm(p) for p in before) < 0.5  # the jump is gated out (truth: at rest at 0)
    assert est.counts["gps_resets"] == 1 and est.ekf.rejected["gps_pos"] >= 40
    assert np.linalg.norm(est.ekf.p - jump) < 0.5  # GPS won after GPS_RESET_S


def test_arming_test_reports_what_is_missing():
    est = Estimator(DEFAULTS)
    assert "not aligned" in est.not_converged(0.0)
    s = ImuSample(0, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.21, 0.0, 0.42), 0.0)
    est.on_imu(0.0, s, at_rest=True)
    assert "no 3D GPS fix" in est.not_converged(0.0)
    spec = SensorSpec()
    est = Estimator(DEFAULTS)
    run(est, 3.0, spec, seed=1, every=100)
    assert est.not_converged(3.0) is None
    assert est.not_converged(3.0 + 1.0) == "estimator not converged: no 3D GPS fix"  # the fix is stale
    strict = Estimator({**DEFAULTS, "EST_ARM_POS": 0.01})
    run(strict, 3.0, spec, seed=1, every=100)
    assert "pos_m std" in strict.not_converged(3.0)
    flags = est.status(3.0)[0]
    assert flags & 1 and flags & 16 and not flags & 1024


# ---------------------------------------------------------------------- samples (hostile input)
def _sensor_values(acc=(0.0, 0.0, -9.81), gyro=(0.0, 0.0, 0.0), mag=(0.21, 0.0, 0.42), alt=488.0, fields=0x1FFF):
    return (1000, *acc, *gyro, *mag, 1013.0, 0.0, alt, 15.0, fields, 0)


def test_imu_sample_checks_every_quantity():
    s = imu_sample(_sensor_values())
    assert s.accel_frd_m_s2 == (0.0, 0.0, -9.81) and s.mag_frd_gauss == (0.21, 0.0, 0.42) and s.pressure_alt_m == 488.0
    assert imu_sample(_sensor_values(acc=(math.nan, 0.0, 0.0))) is None
    assert imu_sample(_sensor_values(gyro=(0.0, math.inf, 0.0))) is None
    assert imu_sample(_sensor_values(acc=(1e6, 0.0, 0.0))) is None
    assert imu_sample(_sensor_values(fields=0x7)) is None  # no gyro
    assert imu_sample(_sensor_values(mag=(math.nan, 0.0, 0.0))).mag_frd_gauss is None
    assert imu_sample(_sensor_values(mag=(0.0, 0.0, 0.4))).mag_frd_gauss is None  # no horizontal field: no heading
    assert imu_sample(_sensor_values(alt=math.inf)).pressure_alt_m is None
    assert imu_sample(_sensor_values(alt=1e9)).pressure_alt_m is None
    assert imu_sample(_sensor_values(fields=0x3F)).mag_frd_gauss is None  # not updated: not used


LTP = LocalTangentPlane.at((47.397742, 8.545594, 488.0))


def _gps(**kw):
    f = dict(time_usec=1, lat=473977420, lon=85455940, alt=490000, eph=30, epv=50, vel=100, vn=100, ve=-50, vd=10,
             cog=0, fix_type=3, satellites_visible=10, id=0, yaw=0)  # fmt: skip
    f.update(kw)
    return SimpleNamespace(**f)


def test_gps_sample_decodes_px4_units():
    g = gps_sample(_gps(), LTP)
    assert g.fix and g.eph_m == pytest.approx(0.3) and g.epv_m == pytest.approx(0.5)
    assert np.allclose(g.position_ned_m, (0.0, 0.0, -2.0), atol=1e-6)
    assert np.allclose(g.velocity_ned_m_s, (1.0, -0.5, 0.1))
    assert gps_sample(_gps(eph=65535, vel=65535), LTP)[2:4] == (None, None)
    assert not gps_sample(_gps(fix_type=2), LTP).fix


@pytest.mark.parametrize(
    "bad",
    [dict(lat=91 * 10**7), dict(lon=-181 * 10**7), dict(alt=10**9), dict(alt=-(10**7)), dict(lat=483977420),
     dict(lat=float("nan")), dict(lon=None), dict(time_usec=-1), dict(vn="x")],
)  # fmt: skip
def test_gps_sample_drops_garbage(bad):
    assert gps_sample(_gps(**bad), LTP) is None


def test_no_fix_is_counted_not_fused():
    est = Estimator(DEFAULTS)
    est.on_imu(0.0, ImuSample(0, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.21, 0.0, 0.42), 488.0), at_rest=True)
    est.on_gps(0.0, gps_sample(_gps(fix_type=1), LTP))
    assert est.counts["gps_no_fix"] == 1 and not est.gps_init
