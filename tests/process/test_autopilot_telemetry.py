"""The control-output telemetry of the autopilot's MAVLink node (autopilot.mavlink): rotor
speed commands (ACTUATOR_OUTPUT_STATUS), torque (DEBUG_VECT TAU) and thrust (NAMED_VALUE_FLOAT
THRUST), their default rate and SET_MESSAGE_INTERVAL. In-process node on 127.0.0.1 ephemeral
ports, the loop driven by hand (no simulator process)."""

import os
import socket

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.core import Autopilot  # noqa: E402
from autopilot.laws.types import VehicleState  # noqa: E402
from autopilot.mavlink.node import AutopilotNode  # noqa: E402
from autopilot.mavlink.transport import Link  # noqa: E402
from autopilot.param_table import make_param_store  # noqa: E402
from sitl_common.vehicle_config import load_vehicle  # noqa: E402

AOS = mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS
PERIOD_US = 4000  # 250 Hz control


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


class Rig:
    """An Autopilot + AutopilotNode whose GCS link sends to a local socket we read."""

    def __init__(self, vehicle, output_kind="motors"):
        self.rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.rx.bind(("127.0.0.1", 0))
        self.inbox = []
        self.ap = Autopilot(vehicle, make_param_store(), rate_hz=250.0, output_kind=output_kind, warm_up=False)
        self.ap.commander.set_sim_link(True)
        sim_peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sim_peer.bind(("127.0.0.1", 0))
        self.sim_peer = sim_peer
        self.sim = Link("sim", ("127.0.0.1", 0), sim_peer.getsockname(), gcs_side=False)
        self.gcs = Link("gcs", ("127.0.0.1", 0), self.rx.getsockname(), gcs_side=True)
        self.node = AutopilotNode(self.ap, self.sim, [self.gcs], unix_us=lambda: 0, wall_s=lambda: 0.0)
        self.parser = mavlink2.MAVLink(None)
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.t_us = 0

    def state(self):
        return VehicleState(self.t_us * 1e-6, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))

    def run(self, seconds):
        """Lockstep exchanges at the control rate, with telemetry, for ``seconds`` of autopilot time."""
        for k in range(int(round(seconds * 1e6 / PERIOD_US))):
            self.ap.hil_sensor(self.t_us, self.state(), 0.0)
            self.node.send_telemetry(self.ap.now_s)
            self.t_us += PERIOD_US
            if k % 5 == 4:
                self._drain(0.0)  # keep the socket buffer from overflowing

    def _drain(self, wait_s):
        if wait_s > 0:
            self.rx.settimeout(wait_s)
        else:
            self.rx.setblocking(False)
        while True:
            try:
                data, _ = self.rx.recvfrom(65536)
            except (TimeoutError, BlockingIOError):
                return
            self.inbox.extend(self.parser.parse_buffer(data) or [])

    def received(self):
        """Everything received since the last call."""
        self._drain(0.2)
        out, self.inbox = self.inbox, []
        return out

    def set_interval(self, msg_id, interval_us):
        self.rx.sendto(
            self.mav.command_long_encode(
                1, 1, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, interval_us, 0, 0, 0, 0, 0
            ).pack(self.mav),
            self.gcs.address,
        )
        for _ in range(100):
            if self.node.poll_gcs(8):
                return
            self._drain(0.01)
        raise AssertionError("the node did not read the command")

    def close(self):
        self.node.close()
        self.rx.close()
        self.sim_peer.close()


@pytest.fixture
def rig(vehicle):
    r = Rig(vehicle)
    yield r
    r.close()


def _of(msgs, kind, name=None):
    return [m for m in msgs if m.get_type() == kind and (name is None or m.name == name)]


def test_rotor_speeds_thrust_and_torque_are_the_commanded_wrench(rig, vehicle):
    ap = rig.ap
    assert ap.commander.arm(0.0, 0.0, rig.state()).accepted
    assert ap.commander.takeoff(0.0, rig.state(), 2.0).accepted
    rig.run(0.1)
    msgs = rig.received()
    aos, thrust, tau = (
        _of(msgs, "ACTUATOR_OUTPUT_STATUS"),
        _of(msgs, "NAMED_VALUE_FLOAT", "THRUST"),
        _of(msgs, "DEBUG_VECT", "TAU"),
    )
    assert aos and thrust and tau
    last = aos[-1]
    assert last.active == 0b1111  # four rotors, paper numbering
    w = np.array(last.actuator[:4])
    assert np.all(last.actuator[4:] == np.zeros(28))
    np.testing.assert_allclose(w, ap.command.motor_speeds_rad_s, rtol=1e-6)  # float32 on the wire
    # eq. (7): the rotor speeds produce the reported thrust and torque
    wrench = vehicle.airframe.effectiveness() @ (w.astype(float) ** 2)
    assert thrust[-1].value == pytest.approx(wrench[0], rel=1e-5)
    np.testing.assert_allclose([tau[-1].x, tau[-1].y, tau[-1].z], wrench[1:], atol=1e-4 * wrench[0])
    # asked to climb from rest: more than the weight of the assumed mass
    assert thrust[-1].value > ap.params["CTRL_MASS"] * vehicle.gravity_m_s2
    assert 0 <= ap.now_s * 1e6 - last.time_usec < 20_000 + 1  # autopilot clock, within one 50 Hz interval


def test_default_rate_is_50_hz_and_set_message_interval_changes_it(rig):
    assert rig.ap.commander.arm(0.0, 0.0, rig.state()).accepted
    assert rig.ap.commander.takeoff(0.0, rig.state(), 2.0).accepted
    rig.run(1.0)
    msgs = rig.received()
    for kind, name in (("ACTUATOR_OUTPUT_STATUS", None), ("NAMED_VALUE_FLOAT", "THRUST"), ("DEBUG_VECT", "TAU")):
        assert abs(len(_of(msgs, kind, name)) - 50) <= 1, kind
    rig.set_interval(AOS, 1e6 / 250 * 0.975)  # the control rate, as the GCS tools ask
    rig.set_interval(mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, 1e6 / 250 * 0.975)
    rig.received()  # the acks
    rig.run(0.2)
    msgs = rig.received()
    assert abs(len(_of(msgs, "ACTUATOR_OUTPUT_STATUS")) - 50) <= 1  # 250 Hz for 0.2 s
    assert abs(len(_of(msgs, "NAMED_VALUE_FLOAT", "THRUST")) - 50) <= 1
    rig.set_interval(AOS, -1)  # off
    rig.received()
    rig.run(0.2)
    assert not _of(rig.received(), "ACTUATOR_OUTPUT_STATUS")


def test_disarmed_reports_no_control_output(rig):
    rig.run(0.1)
    msgs = rig.received()
    assert _of(msgs, "LOCAL_POSITION_NED")  # the state streams run
    assert not _of(msgs, "ACTUATOR_OUTPUT_STATUS")
    assert not _of(msgs, "NAMED_VALUE_FLOAT", "THRUST") and not _of(msgs, "DEBUG_VECT", "TAU")


def test_ideal_wrench_has_no_rotor_outputs(vehicle):
    rig = Rig(vehicle, "ideal-wrench")
    try:
        assert rig.ap.commander.arm(0.0, 0.0, rig.state()).accepted
        assert rig.ap.commander.takeoff(0.0, rig.state(), 2.0).accepted
        rig.run(0.1)
        msgs = rig.received()
        aos = _of(msgs, "ACTUATOR_OUTPUT_STATUS")
        assert aos and aos[-1].active == 0 and np.all(np.isnan(aos[-1].actuator))
        thrust = _of(msgs, "NAMED_VALUE_FLOAT", "THRUST")[-1].value
        assert thrust == pytest.approx(rig.ap.controls[0], rel=1e-6)  # the thrust sent to the simulator
        tau = _of(msgs, "DEBUG_VECT", "TAU")[-1]
        np.testing.assert_allclose([tau.x, tau.y, tau.z], rig.ap.controls[1:4], rtol=1e-5, atol=1e-7)
    finally:
        rig.close()


def test_first_command_after_arming_is_reported_at_once(rig):
    """Command streams with nothing to send (disarmed) stay due: the first control step after
    arming is reported at its own time, not up to one interval later."""
    rig.run(0.012)  # disarmed steps at 0, 4, 8 ms: no command to report
    rig.received()
    assert rig.ap.commander.arm(0.012, 0.0, rig.state()).accepted
    assert rig.ap.commander.takeoff(0.012, rig.state(), 2.0).accepted
    rig.run(0.004)  # the step at 12 ms (not on the 20 ms grid of a 50 Hz stream)
    msgs = rig.received()
    for kind, name in (
        ("ACTUATOR_OUTPUT_STATUS", None),
        ("NAMED_VALUE_FLOAT", "THRUST"),
        ("DEBUG_VECT", "TAU"),
        ("POSITION_TARGET_LOCAL_NED", None),
    ):
        assert len(_of(msgs, kind, name)) == 1, kind
    aos = _of(msgs, "ACTUATOR_OUTPUT_STATUS")[0]
    assert aos.time_usec == 12_000 and all(w > 0 for w in aos.actuator[:4])
    assert _of(msgs, "NAMED_VALUE_FLOAT", "THRUST")[0].time_boot_ms == 12
    assert _of(msgs, "DEBUG_VECT", "TAU")[0].time_usec == 12_000


def test_hud_altitude_time_and_odometry_streams(rig, vehicle):
    """VFR_HUD, ALTITUDE, SYSTEM_TIME stream by default (as PX4 on a GCS link); ODOMETRY only when
    asked for, in PX4's frames (velocity in body FRD)."""
    ap = rig.ap
    assert ap.commander.arm(0.0, 0.0, rig.state()).accepted
    assert ap.commander.takeoff(0.0, rig.state(), 2.0).accepted
    rig.run(1.0)
    msgs = rig.received()
    hud, alt = _of(msgs, "VFR_HUD"), _of(msgs, "ALTITUDE")
    assert abs(len(hud) - 4) <= 1 and abs(len(alt) - 1) <= 1 and _of(msgs, "SYSTEM_TIME")
    assert not _of(msgs, "ODOMETRY")
    assert 0 < hud[-1].throttle <= 100  # climbing: the rotors turn
    assert hud[-1].alt == pytest.approx(rig.node.ltp.alt0_m) and hud[-1].climb == 0.0  # the stand-in state
    assert alt[-1].altitude_relative == pytest.approx(0.0) and alt[-1].bottom_clearance == pytest.approx(0.0)

    rig.set_interval(mavlink2.MAVLINK_MSG_ID_ODOMETRY, 1e5)  # 10 Hz
    rig.received()
    # a state moving north at 2 m/s, yawed 90 deg: body FRD velocity is (0, -2, 0)
    c = np.cos(np.pi / 4)
    rig.state = lambda: VehicleState(
        rig.t_us * 1e-6,
        np.array([1.0, 2.0, -3.0]),
        np.array([2.0, 0.0, 0.0]),
        np.array([c, 0.0, 0.0, c]),
        np.array([0.1, 0.2, 0.3]),
    )
    rig.run(0.5)
    odo = _of(rig.received(), "ODOMETRY")
    assert abs(len(odo) - 5) <= 1
    o = odo[-1]
    assert (o.frame_id, o.child_frame_id) == (mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_FRAME_BODY_FRD)
    np.testing.assert_allclose([o.x, o.y, o.z], [1.0, 2.0, -3.0])
    np.testing.assert_allclose([o.vx, o.vy, o.vz], [0.0, -2.0, 0.0], atol=1e-6)
    np.testing.assert_allclose([o.rollspeed, o.pitchspeed, o.yawspeed], [0.1, 0.2, 0.3], rtol=1e-6)
    assert np.isnan(o.pose_covariance[0])


def test_struct_coded_telemetry_is_byte_identical_to_pymavlink(vehicle):
    """The control-rate streams are packed by the struct codec: the same bytes pymavlink packs."""
    from autopilot.mavlink.telemetry import Encoder

    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    ref = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    enc = Encoder(mav)
    cases = [
        ("ATTITUDE", (123, 0.1, -0.2, 0.3, 1.0, 2.0, 3.0), ref.attitude_encode(123, 0.1, -0.2, 0.3, 1.0, 2.0, 3.0)),
        (
            "ATTITUDE_QUATERNION",
            (7, 0.9, 0.1, 0.2, 0.3, 0.5, 0.0, -0.5, 0.0, 0.0, 0.0, 0.0),
            ref.attitude_quaternion_encode(7, 0.9, 0.1, 0.2, 0.3, 0.5, 0.0, -0.5),
        ),
        ("NAMED_VALUE_FLOAT", (9, 1.25, b"ATT_ERR"), ref.named_value_float_encode(9, b"ATT_ERR", 1.25)),
        ("DEBUG_VECT", (10**6, 1.0, 2.0, 3.0, b"TAU"), ref.debug_vect_encode(b"TAU", 10**6, 1.0, 2.0, 3.0)),
        (
            "ACTUATOR_OUTPUT_STATUS",
            (5, 15, 800.0, 810.0, 790.0, 800.0, *([0.0] * 28)),
            ref.actuator_output_status_encode(5, 15, [800.0, 810.0, 790.0, 800.0] + [0.0] * 28),
        ),
    ]
    for name, values, msg in cases:
        mav.seq = ref.seq = 200
        assert enc.frame(name, *values) == msg.pack(ref), name
