"""The simulator's per-exchange path: cheap measurement and actuator application (same numbers as
the snapshot path), the struct-coded HIL frames (the same bytes pymavlink would send), the reply
fast path, and the process tuning helpers and CLI defaults."""

from __future__ import annotations

import gc
import math
import os
import socket

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from simulator.__main__ import build_parser
from simulator.hil_values import clip_int
from simulator.mavlink.link import SimLink
from simulator.physics.motors import clip_speed_commands
from simulator.session import create_session
from sitl_common.hil import LAYOUT_IDEAL_WRENCH, LAYOUT_NORMALISED, LAYOUT_ROTOR_SPEEDS
from sitl_common.hil_codec import codecs
from sitl_common.process_tuning import GcPacer, pin_cpu, set_rt_priority
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
HOVER = VEHICLE.airframe.hover_speed_rad_s(VEHICLE.mass_kg, VEHICLE.gravity_m_s2)


def _flying_session():
    s = create_session(VEHICLE, rate_hz=250.0)
    s.set_param("SIM_GROUND", 0)
    s.set_param("SIM_WIND_E", 2.0)
    s.apply_actuators([1.05 * HOVER, HOVER, 0.95 * HOVER, HOVER], LAYOUT_ROTOR_SPEEDS)
    for _ in range(50):  # tilting and climbing: every state component non-trivial
        s.advance()
    return s


def test_measure_uses_the_same_numbers_as_the_snapshot():
    s = _flying_session()
    m = s.measure()
    st = s.plant.state
    assert m.position_ned_m == st.position_ned_m.tolist() and m.q_wxyz == st.q_wxyz.tolist()
    assert m.velocity_ned_m_s == st.velocity_ned_m_s.tolist() and m.omega_frd_rad_s == st.omega_frd_rad_s.tolist()
    assert list(m.accel_frd_m_s2) == st.specific_force_frd_m_s2.tolist()
    v = st.velocity_ned_m_s
    assert m.airspeed_m_s == pytest.approx(math.sqrt(v[0] ** 2 + (v[1] - 2.0) ** 2 + v[2] ** 2), rel=1e-12)
    s.set_param("SIM_WIND_E", 0.0)  # the cached wind follows the parameter
    assert s.measure().airspeed_m_s == pytest.approx(float(np.linalg.norm(v)), rel=1e-12)


def test_clip_speed_commands_plain_floats():
    assert clip_speed_commands([-5.0, 50.0, 5000.0, 1], 4, 0.0, 1000.0) == [0.0, 50.0, 1000.0, 1.0]
    assert clip_speed_commands(np.array([1.0, 2.0, 3.0, 4.0]), 4, 0.0, 2.5) == [1.0, 2.0, 2.5, 2.5]
    assert clip_speed_commands(((1, 2), (3, 4)), 4, 0.0, 10.0) == [1.0, 2.0, 3.0, 4.0]  # reshaped as before
    assert clip_speed_commands([1e308, 1e308, 0.0, 0.0], 4, 0.0, math.inf) == [1e308, 1e308, 0.0, 0.0]
    with pytest.raises(ValueError, match="needs 4 entries, got 3"):
        clip_speed_commands([1.0, 2.0, 3.0], 4, 0.0, 10.0)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match="finite"):
            clip_speed_commands([1.0, bad, 3.0, 4.0], 4, 0.0, 10.0)
    s = create_session(VEHICLE)
    assert s.apply_actuators([0.5, math.nan, 0.5, 0.5] + [0.0] * 12, LAYOUT_NORMALISED) is not None  # zero, said once
    assert list(s.plant._params[-4:]) == [0.0] * 4


def test_rotor_speed_and_normalised_layouts_command_the_same_speeds():
    """The project's layout carries rad/s (no copy of the motor limits needed by the sender);
    PX4's carries speed / maximum, scaled by the simulator's own maximum."""
    a, b = create_session(VEHICLE), create_session(VEHICLE)
    assert a.apply_actuators([HOVER, 0.9 * HOVER, HOVER, 1.1 * HOVER], LAYOUT_ROTOR_SPEEDS) is None
    m = VEHICLE.motor.max_speed_rad_s
    assert b.apply_actuators([HOVER / m, 0.9 * HOVER / m, HOVER / m, 1.1 * HOVER / m], LAYOUT_NORMALISED) is None
    np.testing.assert_allclose(a.plant._params[-4:], b.plant._params[-4:], rtol=1e-12)
    assert a.apply_actuators([2 * m] * 4, LAYOUT_ROTOR_SPEEDS) is None  # clipped to the physical maximum
    assert list(a.plant._params[-4:]) == [m] * 4


def _pymavlink_frames(link: SimLink, meas, to_autopilot: bool) -> bytes:
    """The HIL frames as pymavlink packs them (the reference): ODOMETRY + HIL_SENSOR for the
    autopilot, ODOMETRY + HIL_STATE_QUATERNION for tools."""
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    mav.seq = link.mav.seq
    nan_first = [math.nan] + [0.0] * 20
    p, v, q, w = meas.position_ned_m, meas.velocity_ned_m_s, meas.q_wxyz, meas.omega_frd_rad_s
    _int, _G0 = clip_int, 9.80665

    a = meas.accel_frd_m_s2
    odometry = mav.odometry_encode(
        meas.time_usec,
        mavlink2.MAV_FRAME_LOCAL_NED,
        mavlink2.MAV_FRAME_LOCAL_NED,  # velocity in NED: it crosses once, in the frame the autopilot uses
        *p,
        q,
        *v,
        *w,
        nan_first,
        nan_first,
        0,
        mavlink2.MAV_ESTIMATOR_TYPE_NAIVE,
        100,
    )
    msgs = [
        odometry,
        mav.hil_state_quaternion_encode(
            meas.time_usec,
            q,
            *w,
            _int(meas.lat_deg * 1e7, -900000000, 900000000),
            _int(meas.lon_deg * 1e7, -1800000000, 1800000000),
            _int(meas.alt_m * 1000.0, -(2**31), 2**31 - 1),
            *(_int(c * 100.0, -32768, 32767) for c in v),
            _int(meas.airspeed_m_s * 100.0, 0, 65535),
            _int(meas.airspeed_m_s * 100.0, 0, 65535),
            *(_int(c * (1000.0 / _G0), -32768, 32767) for c in a),
        ),
        mav.hil_sensor_encode(
            meas.time_usec,
            *a,
            *meas.gyro_frd_rad_s,
            *meas.mag_frd_gauss,
            meas.abs_pressure_hpa,
            0.0,
            meas.pressure_alt_m,
            meas.temperature_c,
            meas.fields_updated,
            0,
        ),
    ]
    msgs = [msgs[0], msgs[2]] if to_autopilot else [msgs[0], msgs[1]]
    seqs = (0, 1) if to_autopilot else (0, 2)  # one exchange takes three sequence numbers
    fix = meas.gps
    if fix is not None:  # HIL_GPS before HIL_SENSOR, in PX4's units; one more sequence number
        gps = mav.hil_gps_encode(
            meas.time_usec, fix.fix_type, _int(fix.lat_deg * 1e7, -900000000, 900000000),
            _int(fix.lon_deg * 1e7, -1800000000, 1800000000), _int(fix.alt_m * 1000.0, -(2**31), 2**31 - 1),
            _int(fix.eph_m * 100.0, 0, 65534), _int(fix.epv_m * 100.0, 0, 65534),
            _int(math.hypot(fix.vn_m_s, fix.ve_m_s) * 100.0, 0, 65534),
            *(_int(c * 100.0, -32768, 32767) for c in (fix.vn_m_s, fix.ve_m_s, fix.vd_m_s)),
            _int((math.degrees(math.atan2(fix.ve_m_s, fix.vn_m_s)) % 360.0) * 100.0, 0, 35999),
            fix.satellites, 0, 0,
        )  # fmt: skip
        msgs, seqs = ([msgs[0], gps, msgs[1]], (0, 1, 2)) if to_autopilot else (msgs, (0, 3))
    out = b""
    start = mav.seq
    for m, k in zip(msgs, seqs):
        mav.seq = (start + k) & 0xFF
        out += m.pack(mav)
    return out


def test_state_datagrams_are_pymavlinks_frames():
    s = _flying_session()
    link = SimLink.bind("127.0.0.1", 0, s)
    peer, tool = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    for sock in (peer, tool):
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(2.0)
    try:
        link.hil_peer = peer.getsockname()
        link.clients[tool.getsockname()] = 0.0
        m = s.measure()
        link.mav.seq = 254  # wraps inside the exchange
        to_autopilot, to_tool = _pymavlink_frames(link, m, True), _pymavlink_frames(link, m, False)
        link.send_state(m, to_clients=True)
        data = peer.recv(65536)
        assert data == to_autopilot
        msgs = mavlink2.MAVLink(None).parse_buffer(data)
        # t = 0.2 s: on the 10 Hz GPS grid, so HIL_GPS is in it; no HIL_STATE_QUATERNION
        assert [x.get_type() for x in msgs] == ["ODOMETRY", "HIL_GPS", "HIL_SENSOR"]
        assert {x.time_usec for x in msgs} == {m.time_usec} and link.mav.seq == 2
        assert [x.get_seq() for x in msgs] == [254, 255, 0]
        assert msgs[0].child_frame_id == mavlink2.MAV_FRAME_LOCAL_NED and msgs[0].vx == pytest.approx(
            m.velocity_ned_m_s[0]
        )
        assert tool.recv(65536) == to_tool  # tools get the coarse geodetic state as well
        link.send_truth(123, s.truth())
        truth = mavlink2.MAVLink(None).parse_buffer(peer.recv(65536))  # all names in one datagram
        assert [x.name for x in truth] == ["TRUE_MASS", "TETHER_N", "TETHER_ON", "TETH_TAUT", "ON_GROUND", "THRUST_N"]
    finally:
        link.close()
        peer.close()
        tool.close()


class _Session:
    params = {}
    t_s = 0.0


def test_reply_fast_path_and_fallback():
    link = SimLink.bind("127.0.0.1", 0, _Session())
    ap = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ap.bind(("127.0.0.1", 0))
    try:
        act = codecs(1, 1)["HIL_ACTUATOR_CONTROLS"]
        controls = [0.5, 0.25, 0.125, 1.0] + [0.0] * 12
        good = act.pack(0, 4000, 3, *controls, 128)
        replies = []
        link._datagram(good, ap.getsockname(), 0.0, replies)  # not the peer yet: a stranger's
        assert replies == [] and link.stats["strangers"] == 1 and link.hil_peer is None
        mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        hb = mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, 0, 0, 3).pack(mav)
        link._datagram(hb, ap.getsockname(), 0.0, replies)  # its heartbeat pins it
        link._datagram(good, ap.getsockname(), 0.0, replies)
        (r,) = replies
        assert (r.time_usec, r.controls, r.mode, r.flags) == (4000, controls, 128, 3)
        assert r.layout == LAYOUT_IDEAL_WRENCH
        assert link.hil_peer == ap.getsockname() and link.stats["replies"] == 1
        bad = bytearray(good)
        bad[20] ^= 1
        link._datagram(bytes(bad), ap.getsockname(), 0.0, replies)
        assert len(replies) == 1 and link.stats["dropped"] == 1
        own = codecs(1, 25)["HIL_ACTUATOR_CONTROLS"].pack(0, 1, 0, *controls, 0)
        link._datagram(own, ap.getsockname(), 0.0, replies)  # our own id looped back
        assert len(replies) == 1
        link._datagram(good + good, ap.getsockname(), 0.0, replies)  # two frames: pymavlink
        assert [x.time_usec for x in replies[1:]] == [4000, 4000]
    finally:
        link.close()
        ap.close()


def test_speed_defaults_to_real_time():
    p = build_parser()
    assert p.parse_args([]).speed == 1.0
    assert p.parse_args(["--speed", "max"]).speed == 0.0 and p.parse_args(["--speed", "4"]).speed == 4.0
    assert "real time" in p.format_help()


def test_pin_cpu_and_rt_priority_validation():
    before = os.sched_getaffinity(0)
    try:
        assert pin_cpu(None) is None and pin_cpu("none") is None
        allowed = sorted(before)
        assert pin_cpu("auto", key=4561) == allowed[4561 % len(allowed)]
        assert os.sched_getaffinity(0) == {allowed[4561 % len(allowed)]}
        with pytest.raises(ValueError, match="not one of the CPUs"):
            pin_cpu("4096")
        with pytest.raises(ValueError, match="CPU number"):
            pin_cpu("fast")
    finally:
        os.sched_setaffinity(0, before)
    hi = os.sched_get_priority_max(os.SCHED_FIFO)
    with pytest.raises(ValueError, match="--rt-priority"):
        set_rt_priority(hi + 1)
    set_rt_priority(None)  # no change
    assert os.sched_getscheduler(0) != os.SCHED_FIFO


def test_gc_pacer_collects_only_when_the_automatic_collector_is_off():
    pacer = GcPacer(interval_s=0.1, full_every=3)
    assert gc.isenabled() and not pacer.maybe_collect(0.0)
    gc.disable()
    try:
        assert pacer.maybe_collect(0.0) and not pacer.maybe_collect(0.05) and pacer.maybe_collect(0.1)
        assert pacer.count == 2
    finally:
        gc.enable()
