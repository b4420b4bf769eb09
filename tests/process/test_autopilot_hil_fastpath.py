"""The autopilot's HIL hot path: state decoding (kernel vs Python vs numpy), read_sim over real
loopback sockets with the simulator's datagram layouts, the reply frame, loop timing reports."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.core import Autopilot
from autopilot.mavlink.hil import HilDecoder, odometry_to_state
from autopilot.mavlink.node import AutopilotNode
from autopilot.mavlink.transport import Link
from autopilot.param_table import make_param_store
from autopilot.timing import LoopTiming
from sitl_common.hil_codec import codecs
from sitl_common.rotation import quat_to_rotation
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
COV = [math.nan] + [0.0] * 20


def test_odometry_kernel_matches_python_and_rotation_matrix():
    rng = np.random.default_rng(7)
    for body in (True, False):
        for _ in range(50):
            q = rng.standard_normal(4) * rng.uniform(0.5, 2.0)  # not unit: the kernel normalises R
            x, v, w = rng.standard_normal(3), rng.standard_normal(3), rng.standard_normal(3)
            a, b = np.empty(22), np.empty(22)
            args = (*x, *q, *v, *w, body)
            assert odometry_to_state(*args, a) and odometry_to_state.py_func(*args, b)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
            R = quat_to_rotation(q)
            np.testing.assert_allclose(a[13:22].reshape(3, 3), R, atol=1e-12)
            np.testing.assert_allclose(a[3:6], R @ v if body else v, atol=1e-12)
            assert list(a[0:3]) == list(x) and list(a[6:10]) == list(q) and list(a[10:13]) == list(w)


@pytest.mark.parametrize("index", range(13))
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_odometry_value_drops_the_state(index, bad):
    """Outside data is checked where it enters: the state is dropped (the autopilot keeps flying on
    the last good one), so no law below sees a NaN."""
    values = [1.0, 2.0, -3.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.1, 0.0, 0.0]
    values[index] = bad
    for fn in (odometry_to_state, odometry_to_state.py_func):
        assert not fn(*values, False, np.empty(22))
    dec = HilDecoder()
    dec.odometry((1000, *values) + (0,) * 47)
    sensor = (1000, 0.0, 0.0, -9.8) + (0.0,) * 10 + (0x1FFF, 0)
    assert dec.sensor(sensor)[1] is None and dec.dropped == 1


def test_a_zero_quaternion_drops_the_state():
    assert not odometry_to_state(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, np.empty(22))


class _Rig:
    """An AutopilotNode on loopback links; ``sim`` plays the simulator, ``gcs`` a ground station."""

    def __init__(self):
        self.simsock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.simsock.bind(("127.0.0.1", 0))
        self.simsock.settimeout(2.0)
        self.gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs.bind(("127.0.0.1", 0))
        self.gcs.settimeout(2.0)
        self.ap = Autopilot(VEHICLE, make_param_store(), rate_hz=250.0, warm_up=False)
        self.link = Link("sim", ("127.0.0.1", 0), self.simsock.getsockname(), gcs_side=False)
        self.gcs_link = Link("gcs", ("127.0.0.1", 0), self.gcs.getsockname(), gcs_side=True)
        self.records: list[bytes] = []
        tlog = type("T", (), {"write": lambda _s, t, buf: self.records.append(buf), "flush": lambda _s: None})()
        self.node = AutopilotNode(self.ap, self.link, [self.gcs_link], lambda: 0, lambda: 0.0, tlog=tlog)
        self.c = codecs(1, 25)

    def state_frames(self, t_us, x, q, v, w, acc, seq=0, velocity_frame=mavlink2.MAV_FRAME_LOCAL_NED):
        odom = self.c["ODOMETRY"].pack(
            seq, t_us, *x, *q, *v, *w, *COV, *COV, mavlink2.MAV_FRAME_LOCAL_NED, velocity_frame, 0, 0, 100
        )
        sensor = self.c["HIL_SENSOR"].pack(seq + 1, t_us, *acc, *w, 0.2, 0.0, 0.4, 955.0, 0.0, 2.0, 15.0, 0x1FFF, 0)
        return odom, sensor

    def send(self, data: bytes):
        self.simsock.sendto(data, self.link.address)

    def read(self):
        import select

        select.select([self.link.sock], [], [], 2.0)
        return self.node.read_sim()

    def close(self):
        self.node.close()
        self.simsock.close()
        self.gcs.close()


@pytest.fixture
def rig():
    r = _Rig()
    yield r
    r.close()


def test_read_sim_decodes_one_datagram_or_two(rig):
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q = q / np.linalg.norm(q)
    x, v, w, acc = (1.0, -2.0, -3.0), (0.5, 0.25, -1.0), (0.1, -0.2, 0.3), (0.5, -0.25, -9.5)
    rig.send(b"".join(rig.state_frames(123_000, x, q, v, w, acc)))  # the simulator's layout: one datagram
    ((t, st, f),) = rig.read()
    assert t == 123_000 and st.t_s == pytest.approx(0.123)
    q32 = np.array(q, dtype=np.float32).astype(float)
    np.testing.assert_allclose(st.q_wxyz, q32, rtol=0, atol=0)
    np.testing.assert_allclose(st.position_ned_m, x, atol=1e-6)
    np.testing.assert_allclose(st.velocity_ned_m_s, v, atol=1e-6)  # the contract's NED velocity, as it is
    np.testing.assert_allclose(st.R, quat_to_rotation(q32), atol=1e-12)
    np.testing.assert_allclose(f, acc, atol=1e-6)
    # PX4's body-frame velocity (child frame BODY_FRD) is read too: NED velocity = R v_body
    rig.send(b"".join(rig.state_frames(125_000, x, q, v, w, acc, velocity_frame=mavlink2.MAV_FRAME_BODY_FRD)))
    ((_, st, _),) = rig.read()
    np.testing.assert_allclose(st.velocity_ned_m_s, quat_to_rotation(q32) @ np.array(v), atol=1e-6)
    for frame in rig.state_frames(127_000, x, q, v, w, acc, seq=3):  # one frame per datagram
        rig.send(frame)
    got = []
    while not got:
        got = rig.read()
    assert [g[0] for g in got] == [127_000] and rig.node.stats["dropped"] == 0


def test_read_sim_drops_bad_frames_and_forwards_truth_undecoded(rig):
    odom, sensor = rig.state_frames(5000, (0, 0, -1), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, -9.8))
    bad = bytearray(sensor)
    bad[14] ^= 0x40  # a flipped bit in the payload: CRC fails
    rig.send(odom + bytes(bad))
    assert rig.read() == [] and rig.node.stats["dropped"] == 1
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    truth = [
        mav.named_value_float_encode(5, name, v).pack(mav) for name, v in ((b"TRUE_MASS", 4.0), (b"THRUST_N", 39.0))
    ]
    rig.records.clear()
    rig.send(b"".join(truth))
    assert rig.read() == []
    data = rig.gcs.recv(65536)
    assert data == b"".join(truth)  # one datagram to the ground link, bytes untouched
    assert rig.records == truth  # but one tlog record per message (mavlogdump reads them one by one)
    parsed = mavlink2.MAVLink(None).parse_buffer(data)
    assert [m.name for m in parsed] == ["TRUE_MASS", "THRUST_N"]


def test_read_sim_accepts_pymavlink_frames_and_multi_frame_fallback(rig):
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    odom = mav.odometry_encode(
        9000, 1, mavlink2.MAV_FRAME_BODY_FRD, 1.0, 2.0, -3.0, [1, 0, 0, 0], 1.0, 0, 0, 0, 0, 0, COV, COV, 0, 0, 100
    ).pack(mav)
    sensor = mav.hil_sensor_encode(9000, 0, 0, -9.8, 0, 0, 0, 0, 0, 0, 955, 0, 0, 15, 0x1FFF, 0).pack(mav)
    rig.send(odom)
    rig.send(sensor)
    got = []
    while not got:
        got = rig.read()
    ((t, st, f),) = got
    assert t == 9000 and list(st.position_ned_m) == [1.0, 2.0, -3.0] and list(st.velocity_ned_m_s) == [1.0, 0, 0]
    v1 = bytearray(mav.heartbeat_encode(6, 8, 0, 0, 4).pack(mav, force_mavlink1=True))
    rig.send(bytes(v1) + sensor)  # a MAVLink 1 frame in front: pymavlink's parser takes the datagram
    ((t2, _, _),) = rig.read()
    assert t2 == 9000


def test_send_actuators_frame_is_what_pymavlink_expects(rig):
    controls = [0.25, 0.5, 0.75, 1.0] + [0.0] * 12
    seq0 = rig.node.mav.seq
    rig.node.send_actuators(777_000, controls, 1 | 2)
    (msg,) = mavlink2.MAVLink(None).parse_buffer(rig.simsock.recv(4096))
    assert msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
    assert (msg.get_srcSystem(), msg.get_srcComponent(), msg.get_seq()) == (1, 1, seq0)
    assert msg.time_usec == 777_000 and msg.controls == controls and msg.flags == 3
    assert msg.mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and not msg.mode & 128  # the heartbeat's: disarmed
    assert rig.node.mav.seq == (seq0 + 1) & 0xFF  # one sequence per link, shared with pymavlink


def test_loop_timing_windows_and_summary():
    t = LoopTiming(0.002, 0.0)
    wall = 0.0
    for k in range(600):
        wall += 0.005 if k == 300 else 0.002  # one 5 ms period among 2 ms ones
        t.step(wall)
        t.busy(0.0002)
    t.missed(1)
    rep = t.window(wall)
    assert rep["n"] == 599 and rep["p50_us"] == pytest.approx(2000, abs=1)
    assert rep["max_us"] == pytest.approx(5000, abs=1) and rep["jit99_us"] < 1.0 and rep["missed"] == 1
    assert rep["load"] == pytest.approx(600 * 0.0002 / wall, rel=1e-9)
    assert t.window(wall + 0.5) is None  # once per second
    t.step(wall + 3.0)  # time stood still: a gap, not a period
    s = t.summary()
    assert s["n"] == 599 and s["p50_us"] == 2000 and s["p99_us"] == 2000 and s["max_us"] == pytest.approx(5000, abs=1)


def test_loop_timing_goes_out_as_named_value_floats_and_sys_status_load(rig):
    rig.node.send_loop_timing(
        {"p50_us": 2000.0, "p99_us": 2100.0, "max_us": 2600.0, "jit99_us": 95.0, "missed": 2, "load": 0.25}
    )
    msgs = mavlink2.MAVLink(None).parse_buffer(rig.gcs.recv(65536))
    got = {m.name: m.value for m in msgs}
    assert got == {
        "LOOP_P50": 2000.0,
        "LOOP_P99": 2100.0,
        "LOOP_MAX": 2600.0,
        "LOOP_JIT99": 95.0,
        "LOOP_OVR": 2.0,
        "LOOP_LOAD": 25.0,
    }
    rig.ap.stats["load_permille"] = 250
    (status,) = mavlink2.MAVLink(None).parse_buffer(rig.node.build(mavlink2.MAVLINK_MSG_ID_SYS_STATUS)[0])
    assert status.load == 250


def test_an_autopilot_stall_is_not_a_simulator_link_loss(rig):
    """COM_SIM_LOSS_T judges the simulator's silence on wall time; when the autopilot itself was
    not scheduled for longer (a loaded machine: the soak of tests/faults saw it), the state that
    waits in its socket is read before the verdict. With nothing waiting, the loss is declared."""
    from autopilot.loop import Runner

    clock = type("C", (), {"now": 0.0, "monotonic": lambda self: self.now})()
    runner = Runner(rig.ap, rig.node, clock)
    rig.ap.commander.set_sim_link(True)
    rig.send(
        b"".join(rig.state_frames(4_000, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), (0, 0, -9.8)))
    )
    runner._service_sim()  # the first state: the link is up at wall 0
    assert runner._last_hil_wall == 0.0 and rig.ap.commander.sim_ok
    rig.send(
        b"".join(rig.state_frames(8_000, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), (0, 0, -9.8)))
    )
    import select

    select.select([rig.link.sock], [], [], 2.0)  # it has arrived, unread: the autopilot "stalled"
    clock.now = 2.0  # wall time since the last state: far beyond COM_SIM_LOSS_T (0.5 s)
    runner._housekeeping(clock.now)
    assert rig.ap.commander.sim_ok and rig.ap.now_s == pytest.approx(0.008)  # read, stepped, still up
    clock.now = 4.0  # now the simulator is silent: nothing waits
    runner._housekeeping(clock.now)
    assert not rig.ap.commander.sim_ok
