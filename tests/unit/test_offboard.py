"""Offboard setpoint decoding, validation and trajectory building (autopilot.vehicle.offboard)."""

import math

import numpy as np
import pytest

from autopilot.mavlink import position_target as pt
from autopilot.mavlink.position_target import SetpointFields, decode_setpoint
from autopilot.vehicle.offboard import OffboardInput, SetpointError, live_trajectory

POS_ONLY = pt._VEL_BITS | pt._ACC_BITS | pt.IGNORE_YAW_RATE
VEL_ONLY = pt._POS_BITS | pt._ACC_BITS | pt.IGNORE_YAW_RATE
ACC_ONLY = pt._POS_BITS | pt._VEL_BITS | pt.IGNORE_YAW_RATE
POS_VEL = pt._ACC_BITS | pt.IGNORE_YAW_RATE
POS_VEL_ACC = pt.IGNORE_YAW_RATE
NAN = float("nan")


def fields(mask, frame=pt.FRAME_LOCAL_NED, t_ms=0, **kw):
    return SetpointFields(t_ms, frame, mask, **kw)


def test_mavsdk_masks_match_the_mavlink_bits():
    # MAVSDK's documented masks: position+yaw 2552 (= PX4 position setpoint with yaw)
    assert POS_ONLY == 2552
    assert VEL_ONLY | pt.IGNORE_YAW == 3527 and VEL_ONLY == 2503
    assert POS_VEL_ACC == 2048


@pytest.mark.parametrize(
    "mask, has", [(POS_ONLY, "p"), (VEL_ONLY, "v"), (ACC_ONLY, "a"), (POS_VEL, "pv"), (POS_VEL_ACC, "pva")]
)
def test_supported_combinations_decode(mask, has):
    sp = decode_setpoint(fields(mask, x=1, y=2, z=-3, vx=0.5, vy=0, vz=-1, afx=0.1, afy=0, afz=0, yaw=0.3))
    assert (sp.position_ned_m is not None) == ("p" in has)
    assert (sp.velocity_ned_m_s is not None) == ("v" in has)
    assert (sp.acceleration_ned_m_s2 is not None) == ("a" in has)
    assert sp.yaw_rad == pytest.approx(0.3)
    assert sp.yaw_rate_rad_s is None


@pytest.mark.parametrize(
    "mask, why",
    [
        (pt._POS_BITS | pt.IGNORE_YAW_RATE, "combination"),  # vel + acc
        (pt._VEL_BITS | pt.IGNORE_YAW_RATE, "combination"),  # pos + acc
        (pt._POS_BITS | pt._VEL_BITS | pt._ACC_BITS, "combination"),  # nothing but yaw
        (POS_ONLY | pt.IGNORE_X, "part of the position"),
        (pt._POS_BITS | pt._ACC_BITS | pt.IGNORE_VY, "part of the velocity"),
        (POS_VEL_ACC | pt.FORCE_SET, "force"),
        (POS_ONLY | 0x4000, "unknown bits"),
    ],
)
def test_unsupported_masks_are_rejected_with_a_reason(mask, why):
    with pytest.raises(SetpointError, match=why):
        decode_setpoint(fields(mask))


@pytest.mark.parametrize("frame", [0, 2, 3, 4, 5, 6, 10, 11, 12, 20, 255])
def test_unsupported_frames_are_rejected(frame):
    with pytest.raises(SetpointError, match="coordinate_frame"):
        decode_setpoint(fields(POS_ONLY, frame=frame), np.zeros(3), 0.0)


@pytest.mark.parametrize(
    "name, value, mask",
    [
        ("x", NAN, POS_ONLY),
        ("z", math.inf, POS_ONLY),
        ("vy", NAN, VEL_ONLY),
        ("afz", -math.inf, ACC_ONLY),
        ("yaw", NAN, POS_ONLY),
        ("yaw_rate", NAN, POS_ONLY & ~pt.IGNORE_YAW_RATE),
        ("x", 10_000.5, POS_ONLY),
        ("vx", 100.5, VEL_ONLY),
        ("afy", -201.0, ACC_ONLY),
        ("yaw_rate", 60.0, POS_ONLY & ~pt.IGNORE_YAW_RATE),
    ],
)
def test_bad_used_fields_are_rejected(name, value, mask):
    with pytest.raises(SetpointError):
        decode_setpoint(fields(mask, **{name: value}))


def test_nan_in_ignored_fields_is_fine():
    # MAVSDK and others fill ignored fields with NaN
    sp = decode_setpoint(
        fields(
            POS_ONLY | pt.IGNORE_YAW,
            x=1,
            y=2,
            z=-3,
            vx=NAN,
            vy=NAN,
            vz=NAN,
            afx=NAN,
            afy=NAN,
            afz=NAN,
            yaw=NAN,
            yaw_rate=NAN,
        )
    )
    np.testing.assert_allclose(sp.position_ned_m, [1, 2, -3])
    assert sp.yaw_rad is None


def test_offset_and_body_frames():
    here = np.array([10.0, 20.0, -5.0])
    yaw = math.pi / 2  # facing east: body forward = NED east
    sp = decode_setpoint(fields(POS_VEL, frame=pt.FRAME_LOCAL_OFFSET_NED, x=1, y=0, z=0, vx=1, vy=0, vz=0), here, yaw)
    np.testing.assert_allclose(sp.position_ned_m, [11, 20, -5])
    np.testing.assert_allclose(sp.velocity_ned_m_s, [1, 0, 0])  # offset frame: vectors stay NED
    sp = decode_setpoint(fields(POS_VEL, frame=pt.FRAME_BODY_NED, x=1, y=2, z=-3, vx=1, vy=0, vz=0.5), here, yaw)
    np.testing.assert_allclose(sp.position_ned_m, [1, 2, -3])  # BODY_NED positions are absolute
    np.testing.assert_allclose(sp.velocity_ned_m_s, [0, 1, 0.5], atol=1e-12)  # forward -> east
    sp = decode_setpoint(fields(POS_ONLY, frame=pt.FRAME_BODY_OFFSET_NED, x=2, y=1, z=0), here, yaw)
    np.testing.assert_allclose(sp.position_ned_m, [10 - 1, 22, -5], atol=1e-12)  # right -> south
    sp = decode_setpoint(fields(ACC_ONLY, frame=pt.FRAME_BODY_OFFSET_NED, afx=0, afy=1, afz=0), here, yaw)
    np.testing.assert_allclose(sp.acceleration_ned_m_s2, [-1, 0, 0], atol=1e-12)


def test_relative_frames_need_the_vehicle_and_an_offset_may_not_leave_range():
    with pytest.raises(SetpointError, match="vehicle state"):
        decode_setpoint(fields(POS_ONLY, frame=pt.FRAME_LOCAL_OFFSET_NED, x=1))
    with pytest.raises(SetpointError, match="exceeds"):
        decode_setpoint(fields(POS_ONLY, frame=pt.FRAME_LOCAL_OFFSET_NED, x=9000), np.array([2000.0, 0, 0]), 0.0)


def test_live_path_extrapolates_with_velocity_and_acceleration():
    p, v, a, H = np.array([1.0, 2, -3]), np.array([2.0, 0, -1]), np.array([0.0, 1, 0]), 1.0
    sp = decode_setpoint(
        fields(POS_VEL_ACC, x=p[0], y=p[1], z=p[2], vx=v[0], vy=v[1], vz=v[2], afx=a[0], afy=a[1], afz=a[2], yaw=0.5)
    )
    traj = live_trajectory(sp, 10.0, H)
    assert traj.t_start_s == 10.0 and traj.t_end_s == pytest.approx(10.0 + H)
    end = traj.sample(10.0 + H)
    np.testing.assert_allclose(end.position_ned_m, p + v * H + 0.5 * a * H * H, atol=1e-9)
    np.testing.assert_allclose(end.velocity_ned_m_s, v + a * H, atol=1e-9)
    mid = traj.sample(10.5)  # the cubic Hermite is exact for this quadratic path
    np.testing.assert_allclose(mid.position_ned_m, p + v * 0.5 + 0.5 * a * 0.25, atol=1e-9)
    assert mid.yaw_rad == pytest.approx(0.5)


def test_live_velocity_only_starts_at_the_vehicle_and_position_only_is_a_hold():
    here = np.array([5.0, 0, -2])
    sp = decode_setpoint(fields(VEL_ONLY | pt.IGNORE_YAW, vx=1, vy=0, vz=0))
    traj = live_trajectory(sp, 0.0, 2.0, here, np.zeros(3), 0.7)
    np.testing.assert_allclose(traj.sample(0.0).position_ned_m, here)
    np.testing.assert_allclose(traj.sample(2.0).position_ned_m, here + [2, 0, 0], atol=1e-9)
    assert traj.sample(1.0).yaw_rad == pytest.approx(0.7)  # no yaw given: keep the vehicle's
    sp = decode_setpoint(fields(POS_ONLY, x=1, y=1, z=-1))
    assert len(live_trajectory(sp, 3.0, 1.0, here)) == 1
    with pytest.raises(SetpointError, match="vehicle position"):
        live_trajectory(decode_setpoint(fields(VEL_ONLY, vx=1)), 0.0, 1.0)


def test_yaw_rate_turns_the_live_path():
    sp = decode_setpoint(fields(POS_ONLY & ~pt.IGNORE_YAW_RATE | pt.IGNORE_YAW, x=0, y=0, z=-1, yaw_rate=0.5))
    traj = live_trajectory(sp, 0.0, 1.0, np.zeros(3), np.zeros(3), 0.2)
    assert traj.sample(1.0).yaw_rad == pytest.approx(0.7)


PERIOD = 0.004


def submit(inp, f, now=10.0, wall=100.0, horizon=1.0, upload_h=300.0, here=(0.0, 0.0, -2.0)):
    sp = decode_setpoint(f, np.array(here), 0.0)  # the MAVLink side's part
    return inp.submit(sp, now, wall, PERIOD, horizon, upload_h, np.array(here), np.zeros(3), 0.0)


def test_upload_vs_live_is_decided_by_time_boot_ms():
    inp = OffboardInput()
    now_ms = 10_000
    assert submit(inp, fields(POS_ONLY, t_ms=0, z=-1)) == "live"
    assert submit(inp, fields(POS_ONLY, t_ms=now_ms, z=-1)) == "live"  # stamped now
    assert submit(inp, fields(POS_ONLY, t_ms=now_ms + 1, z=-1)) == "upload"  # 1 ms ahead
    assert inp.source == "upload" and inp.live is not None  # the newest source wins
    inp2 = OffboardInput()
    assert submit(inp2, fields(POS_ONLY, t_ms=now_ms + 301_000, z=-1)) == "live"  # a clock of its own
    assert inp2.events == ["offboard: None own clock +301 s: live"]  # said, not silent
    assert submit(inp2, fields(POS_ONLY, t_ms=now_ms + 1000, z=-1), upload_h=0.0) == "live"  # uploads off


def test_upload_appends_in_time_order_and_rejects_going_back():
    inp = OffboardInput()
    for k in range(5):
        submit(inp, fields(POS_ONLY, t_ms=11_000 + 100 * k, x=k, z=-2, yaw=0.1))
    up = inp.upload
    assert len(up) == 5 and up.t_start_s == pytest.approx(11.0) and up.t_end_s == pytest.approx(11.4)
    np.testing.assert_allclose(up.sample(11.2).position_ned_m, [2, 0, -2], atol=1e-9)
    version = up.version
    for bad in (
        fields(POS_ONLY, t_ms=11_400, x=9, z=-2),  # same time
        fields(POS_ONLY, t_ms=11_300, x=9, z=-2),
    ):  # earlier
        with pytest.raises(SetpointError, match="not after"):
            submit(inp, bad)
    assert inp.upload is up and up.version == version and len(up) == 5  # nothing changed
    with pytest.raises(SetpointError, match="LOCAL_NED"):
        submit(inp, fields(POS_ONLY, frame=pt.FRAME_LOCAL_OFFSET_NED, t_ms=12_000, x=1))
    with pytest.raises(SetpointError, match="position"):
        submit(inp, fields(VEL_ONLY, t_ms=12_000, vx=1))
    assert len(up) == 5
    assert inp.upload_ready(11.4) and not inp.upload_ready(11.41)


def test_a_live_setpoint_clears_the_upload_and_a_rejected_one_changes_nothing():
    inp = OffboardInput()
    submit(inp, fields(POS_ONLY, t_ms=12_000, z=-2))
    with pytest.raises(SetpointError):
        submit(inp, fields(POS_ONLY, t_ms=0, x=NAN))
    assert (
        inp.source == "upload" and inp.upload is not None and inp.rejected == 0
    )  # refused in decoding (the MAVLink side)
    submit(inp, fields(POS_ONLY, t_ms=0, z=-3))
    assert inp.source == "live" and inp.upload is None
    np.testing.assert_allclose(inp.trajectory().sample(0).position_ned_m, [0, 0, -3])


def test_stream_rate_rule():
    """>= 2 Hz as PX4 checks it: the newest live setpoint at most 0.5 s old (one fresh setpoint
    suffices: MAVSDK starts offboard right after its first setpoint)."""
    inp = OffboardInput()
    assert not inp.stream_ok(100.0, 1.0)
    submit(inp, fields(POS_ONLY, z=-1), wall=100.0)
    assert inp.stream_ok(100.0, 1.0) and inp.stream_ok(100.5, 1.0)
    assert not inp.stream_ok(100.6, 1.0)  # older than a 2 Hz period
    assert not inp.stream_ok(100.35, 0.3)  # and than the loss timeout, when that is shorter
    submit(inp, fields(POS_ONLY, z=-1), wall=101.0)
    assert inp.stream_ok(101.1, 1.0)
    assert not inp.stream_ok(101.6, 1.0)  # stale
    assert not inp.stream_lost(101.9, 1.0) and inp.stream_lost(102.1, 1.0)


# --------------------------------------------------------------- offset-clock streamers vs uploads
MAVSDK = (1, 190)
GCS = (255, 190)


def send(inp, sender, t_ms, now, wall, x=0.0):
    return inp.submit(
        decode_setpoint(fields(POS_ONLY, t_ms=t_ms, x=x, z=-2)),
        now,
        wall,
        PERIOD,
        1.0,
        300.0,
        np.array([0.0, 0.0, -2.0]),
        np.zeros(3),
        0.0,
        sender=sender,
    )


def test_an_offset_clock_20hz_stream_is_live_and_its_upload_discarded():
    """MAVSDK stamps with its own uptime, here 5 s ahead of the autopilot clock: its stamps advance
    50 ms per 50 ms of clock (20 Hz at real time, the clock quantised to 4 ms periods)."""
    inp = OffboardInput()
    offset_ms, kinds = 5_000, []
    for k in range(6):
        now = round(10.0 + 0.05 * k + (0.002 if k % 2 else 0.0), 3)  # arrival jitter inside a period
        now = math.floor(now / PERIOD + 1e-9) * PERIOD  # the clock moves in control periods
        kinds.append(send(inp, MAVSDK, 10_000 + offset_ms + 50 * k, now, 100.0 + 0.05 * k, x=0.1 * k))
    assert kinds[0] == "upload"  # one setpoint cannot tell
    assert kinds[1:] == ["live"] * 5
    assert inp.source == "live" and inp.upload is None  # the upload it had started is gone
    np.testing.assert_allclose(inp.trajectory().sample(10.3).position_ned_m, [0.5, 0, -2], atol=1e-9)
    assert len(inp.events) == 1 and "1/190" in inp.events[0] and "+4.9" in inp.events[0]
    assert "upload discarded" in inp.events[0]
    # silent for the loss timeout (1 s wall): the next future-stamped setpoint is an upload again
    assert send(inp, MAVSDK, 20_000, 12.0, 102.0) == "upload"


@pytest.mark.parametrize("rate_hz", [2000.0, 5000.0])
def test_a_fast_upload_burst_with_the_clock_running_stays_an_upload(rate_hz):
    """1 ms samples sent at 2000 or 5000 per second while the clock runs at real time: stamps
    advance 2x / 5x as fast as the clock. The clock moves in 4 ms steps: compared over a single
    step, 2x would pass for a stream (|8 - 4| ms < 4/2 + 4 ms); the test waits for 5 periods."""
    inp = OffboardInput()
    for k in range(2000):
        wall = 100.0 + k / rate_hz
        now = math.floor((10.0 + k / rate_hz) / PERIOD + 1e-9) * PERIOD
        assert send(inp, GCS, 10_500 + k, now, wall, x=1e-3 * k) == "upload", k
    assert inp.source == "upload" and len(inp.upload) == 2000 and not inp.events


def test_an_upload_burst_while_the_clock_is_frozen_stays_an_upload():
    """The GCS tools pause the simulator while uploading: the clock does not move at all, even
    when the burst takes seconds of wall time at a rate that matches its stamps (1 ms per ms)."""
    inp = OffboardInput()
    for k in range(3000):
        assert send(inp, GCS, 10_050 + k, 10.0, 100.0 + k * 1e-3, x=1e-3 * k) == "upload", k
    assert len(inp.upload) == 3000 and not inp.events


def test_two_uploads_a_while_apart_are_not_a_stream():
    """The same sender uploads again later, stamped ahead as before: a reference older than the
    loss timeout (wall) is not compared with, so the second upload is not taken for a stream."""
    inp = OffboardInput()
    for k in range(10):
        send(inp, GCS, 11_000 + 10 * k, 10.0, 100.0)
    inp.clear_upload()
    for k in range(10):  # 20 s later on both clocks, again 1 s ahead
        assert send(inp, GCS, 31_000 + 10 * k, 30.0, 120.0) == "upload"
    assert not inp.events


def test_a_streamer_does_not_reclassify_other_senders():
    inp = OffboardInput()
    for k in range(3):
        send(inp, MAVSDK, 15_000 + 50 * k, 10.0 + 0.048 * k, 100.0 + 0.05 * k)
    assert inp.events
    assert send(inp, GCS, 10_500, 10.2, 100.2) == "upload"  # another sender's future stamp
