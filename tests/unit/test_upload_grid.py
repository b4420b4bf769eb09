"""Issue 26 row 5: ``sitl-gcs circle --duration 120 --sample-dt 0.001`` had its uploads refused
for 202 m/s^2 on a 2 m/s^2 circle. The tool's samples were computed at times off the millisecond
stamps the message carries (a fractional start, a run-out spacing of 0.99987 ms), so 1 ms apart
the stamps implied kinks of hundreds of m/s^2. ``upload_samples`` now moves each sample to its
stamp; the autopilot judges them on that grid with the float32 tolerance.

Criterion: every upload the tool makes of its own circle (2 m, 1 rad/s, minutes long, 1 ms to
7 ms samples, any fractional start time) is accepted whole (batch) and sample by sample (the
MAVLink path) over the circle's start and its run-out and dwell; the implied acceleration stays
within 1 m/s^2 of the path's own (the float32 rounding at 1 ms is ~1 m/s^2)."""

import numpy as np
import pytest

from autopilot.laws.types import VehicleState
from autopilot.param_table import make_param_store
from autopilot.vehicle import upload_limits
from autopilot.vehicle.commander import Commander
from autopilot.vehicle.offboard import MAX_UPLOAD_SAMPLES
from gcs_tools.circle_path import circle_path
from gcs_tools.runners.plan import upload_samples

pytestmark = pytest.mark.unit


def implied_accel(ms, pos):
    t = ms * 1e-3
    h = np.diff(t)
    v = np.diff(pos, axis=0) / h[:, None]
    return np.linalg.norm(np.diff(v, axis=0), axis=1) / (0.5 * (h[:-1] + h[1:]))


@pytest.mark.parametrize("now_s", [12.3455, 397.6641234, 277.0004999])
@pytest.mark.parametrize("sample_dt_s", [0.001, 0.0013, 0.007])
def test_the_tools_own_circle_passes_at_any_sample_spacing_and_start(now_s, sample_dt_s):
    duration = 120.0  # the row as reported: two minutes
    path = circle_path(2.0, 1.0, [0.0, 0.0, -3.0], duration, sample_dt_s=sample_dt_s)
    up = upload_samples(
        path.t_s, path.position_ned_m, path.velocity_ned_m_s, path.acceleration_ned_m_s2, path.yaw_rad,
        t0_s=now_s + 0.05, now_s=now_s,
    )  # fmt: skip
    assert len(up.time_boot_ms) <= MAX_UPLOAD_SAMPLES
    acc = implied_accel(up.time_boot_ms, up.position_ned_m)
    assert acc.max() < 2.0 + 1.0 + 0.3  # centripetal 2 m/s^2 (+ run-out), float32 ~1 m/s^2 at 1 ms
    c = Commander(make_param_store(), 0.004)
    c.set_sim_link(True)
    st = VehicleState(now_s, np.array([2.0, 0, -3]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))
    d = c.upload(tuple(up), now_s, st)
    assert d.accepted, d.reason
    # sample by sample, as SET_POSITION_TARGET_LOCAL_NED arrive: the start, and the run-out + dwell
    v_max, a_max = upload_limits.limits(None)
    tail = int(np.searchsorted(up.time_boot_ms, (now_s + 0.05 + path.circle_end_s - 1.0) * 1e3))
    for lo, hi in ((0, 3000), (tail, len(up.time_boot_ms))):
        t = up.time_boot_ms[lo:hi] * 1e-3
        p = up.position_ned_m[lo:hi]
        for i in range(1, len(t)):
            upload_limits.check_next(t[:i], p[:i], t[i], p[i], v_max, a_max)


def test_the_raw_off_grid_samples_were_what_the_autopilot_refused():
    """The failure as reported, kept honest: without the move to the stamps the same circle is refused."""
    path = circle_path(2.0, 1.0, [0.0, 0.0, -3.0], 10.0, sample_dt_s=0.001)
    ms = np.round((12.3455 + 0.05 + path.t_s) * 1e3).astype(np.int64)
    keep = np.concatenate([[True], np.diff(ms) > 0])
    pos = path.position_ned_m[keep].astype(np.float32).astype(float)
    problem = upload_limits.batch_problem(ms[keep] * 1e-3, pos, None, None, None)
    assert problem is not None and "COM_OF_UPL_A" in problem
