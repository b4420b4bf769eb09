"""EST_TYPE 1 on an in-process node over loopback: HIL_SENSOR + HIL_GPS from the simulator feed
the estimator; arming is denied (COMMAND_ACK TEMPORARILY_REJECTED + STATUSTEXT naming the test)
until it has converged; the estimate is the state the node reports, the truth is kept beside it;
ESTIMATOR_STATUS is built only while estimating; hostile HIL_GPS / HIL_SENSOR bytes (a stranger's
frame, out-of-range fields, NaN) never reach the filter and are counted; EST_TYPE is refused
while armed."""

from __future__ import annotations

import math
import select

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2
from test_autopilot_hil_fastpath import _Rig

from sitl_common.geodesy import DEFAULT_HOME, LocalTangentPlane

LTP = LocalTangentPlane.at(DEFAULT_HOME)
TRUE_POS = (1.0, -2.0, -0.5)  # NED [m]: the vehicle stands on a 0.5 m block, at rest, level


def _gps_frame(t_us, comp=25, lat=None, fix=3, seq=0):
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=comp)
    mav.seq = seq
    la, lo, alt = LTP.to_geodetic(*TRUE_POS)
    lat_e7 = int(round(la * 1e7)) if lat is None else lat
    msg = mav.hil_gps_encode(t_us, fix, lat_e7, int(round(lo * 1e7)), int(round(alt * 1000)), 30, 50, 0, 0, 0, 0, 0, 10)
    return msg.pack(mav)


def _exchange(rig, k, gps=True, acc=(0.0, 0.0, -9.81), **gps_kw):
    t_us = k * 10_000  # 100 Hz
    odom, sensor = rig.state_frames(t_us, TRUE_POS, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), acc)
    # the sensor's pressure altitude says z = -2 m: the baro of the fast-path rig (2 m AMSL, home 0)
    data = odom + (_gps_frame(t_us, **gps_kw) if gps and k % 10 == 0 else b"") + sensor
    rig.send(data)
    select.select([rig.link.sock], [], [], 2.0)
    out = rig.node.read_sim()
    for t, state, force in out:
        rig.ap.hil_sensor(t, state, 0.0, force, rig.node.hil)
    return out


@pytest.fixture
def rig():
    r = _Rig()
    r.ap.commander.set_sim_link(True)
    assert r.ap.set_param("EST_TYPE", 1) is None
    r.ap.set_param("EST_BARO_NOISE", 50.0)  # the rig's baro disagrees with its pose: not believed
    yield r
    r.close()


def _arm_over_mavlink(rig):
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    cmd = mav.command_long_encode(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    rig.gcs.sendto(cmd.pack(mav), rig.gcs_link.address)
    select.select([rig.gcs_link.sock], [], [], 2.0)
    rig.node.poll_gcs()
    parser = mavlink2.MAVLink(None)
    ack, texts = None, []
    rig.gcs.settimeout(0.3)
    try:
        while True:
            for m in parser.parse_buffer(rig.gcs.recvfrom(65536)[0]) or []:
                if m.get_type() == "COMMAND_ACK":
                    ack = m
                elif m.get_type() == "STATUSTEXT":
                    texts.append(m.text)
    except TimeoutError:
        pass
    return ack, texts


def test_arming_denied_until_converged_then_the_estimate_is_flown(rig):
    for k in range(5):
        _exchange(rig, k, gps=False)
    ack, texts = _arm_over_mavlink(rig)
    assert ack.result == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED
    assert "arming denied: estimator not converged: no 3D GPS fix" in "".join(texts), texts  # chunked by 50
    assert not rig.ap.commander.armed
    for k in range(5, 300):
        _exchange(rig, k)
    est = rig.ap.state
    assert est is not rig.ap.truth and rig.ap.truth is not None
    assert np.allclose(est.position_ned_m, TRUE_POS, atol=0.3)  # GPS 0.3 m: converged on it
    assert np.allclose(rig.ap.truth.position_ned_m, TRUE_POS)
    assert rig.ap.estimator_blocker(rig.ap.now_s) is None
    status = rig.node.build(mavlink2.MAVLINK_MSG_ID_ESTIMATOR_STATUS)
    m = mavlink2.MAVLink(None).parse_buffer(status[0])[0]
    assert m.flags & mavlink2.ESTIMATOR_POS_HORIZ_ABS and m.pos_horiz_accuracy < 0.5
    ack, _ = _arm_over_mavlink(rig)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED and rig.ap.commander.armed
    # EST_TYPE is refused while armed, and nothing changes
    assert rig.ap.set_param("EST_TYPE", 0) == "EST_TYPE changes only when disarmed"
    assert rig.ap.params["EST_TYPE"] == 1 and rig.ap.estimating


def test_hostile_gps_and_sensor_bytes_never_reach_the_filter(rig):
    _exchange(rig, 0, gps=False)
    hil = rig.node.hil
    est = rig.ap.estimator
    base_dropped = rig.node.dropped
    _exchange(rig, 10, comp=26)  # a stranger's HIL_GPS from the simulator's address
    assert rig.node.stats["sim_strangers"] >= 1 and est.counts["gps"] == 0 and not est.gps_init
    _exchange(rig, 20, lat=95 * 10**7)  # latitude out of range
    assert hil.gps_dropped == 1 and est.counts["gps"] == 0
    _exchange(rig, 30, fix=1)  # no fix: counted, not fused
    assert est.counts["gps_no_fix"] == 1 and not est.gps_init
    n_imu = est.counts["imu"]
    _exchange(rig, 31, gps=False, acc=(math.nan, 0.0, -9.81))  # NaN accelerometer: no IMU sample
    _exchange(rig, 32, gps=False, acc=(1e9, 0.0, -9.81))  # beyond any IMU's range
    assert est.counts["imu"] == n_imu
    assert rig.node.dropped >= base_dropped + 2
    _exchange(rig, 40)  # a good one is taken
    assert est.gps_init and np.isfinite(est.ekf.P).all()


def test_truth_by_default_no_estimator_status():
    r = _Rig()
    try:
        r.ap.commander.set_sim_link(True)
        assert r.ap.params["EST_TYPE"] == 0 and not r.ap.estimating
        _exchange(r, 0)
        assert r.ap.state.position_ned_m.tolist() == list(TRUE_POS) and r.ap.estimator.counts["imu"] == 0
        assert r.node.build(mavlink2.MAVLINK_MSG_ID_ESTIMATOR_STATUS) == ()
        for k in range(10, 110, 10):  # HIL_GPS is not even decoded: nothing queued, nothing counted as dropped
            _exchange(r, k)
        assert r.node.hil.pop_gps() == () and r.node.hil.gps_dropped == 0
        assert r.ap.commander.arm(0.0, 0.0, r.ap.state).accepted
    finally:
        r.close()
