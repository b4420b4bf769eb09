"""What QGroundControl asks the autopilot on connecting, request by request, beyond what
test_autopilot_process covers: PROTOCOL_VERSION (both ways), the standard modes protocol
(AVAILABLE_MODES all and one, CURRENT_MODE after a mode change, DO_SET_STANDARD_MODE), and the
battery (BATTERY_STATUS, SYS_STATUS battery fields) once the simulator reports one. In-process
node on 127.0.0.1 ephemeral ports; the simulator's battery report is the simulator's own
encoding, sent from the pinned simulator address. pymavlink 2.4.50's common dialect lacks the
four new messages: sitl_common.mavlink_messages registers them (imported with the autopilot)."""

import os
import socket

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from autopilot.core import Autopilot  # noqa: E402
from autopilot.laws.types import VehicleState  # noqa: E402
from autopilot.mavlink import modes  # noqa: E402
from autopilot.mavlink.node import AutopilotNode  # noqa: E402
from autopilot.mavlink.transport import Link  # noqa: E402
from autopilot.param_table import make_param_store  # noqa: E402
from simulator.hil_values import battery_status_values  # noqa: E402
from simulator.physics.battery import Battery  # noqa: E402
from sitl_common import px4  # noqa: E402
from sitl_common.mavlink_messages import MAV_MODE_PROPERTY_NOT_USER_SELECTABLE  # noqa: E402
from sitl_common.vehicle_config import load_vehicle  # noqa: E402

PERIOD_US = 4000
NAN = float("nan")


class Rig:
    """An Autopilot + AutopilotNode; we are its ground station (``rx``) and its simulator (``sim_peer``)."""

    def __init__(self):
        self.rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.rx.bind(("127.0.0.1", 0))
        self.sim_peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sim_peer.bind(("127.0.0.1", 0))
        self.ap = Autopilot(load_vehicle(), make_param_store(), rate_hz=250.0, warm_up=False)
        self.ap.commander.set_sim_link(True)
        self.sim = Link("sim", ("127.0.0.1", 0), self.sim_peer.getsockname(), gcs_side=False)
        self.gcs = Link("gcs", ("127.0.0.1", 0), self.rx.getsockname(), gcs_side=True)
        self.node = AutopilotNode(self.ap, self.sim, [self.gcs], unix_us=lambda: 0, wall_s=lambda: 0.0)
        self.parser = mavlink2.MAVLink(None)
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.sim_mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
        self.t_us = 0
        self.inbox = []

    def state(self):
        return VehicleState(self.t_us * 1e-6, np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))

    def run(self, seconds):
        for k in range(int(round(seconds * 1e6 / PERIOD_US))):
            self.ap.hil_sensor(self.t_us, self.state(), 0.0)
            self.node.send_telemetry(self.ap.now_s)
            self.node.flush_events()
            self.t_us += PERIOD_US
            if k % 5 == 4:
                self._drain(0.0)

    def _drain(self, wait_s):
        self.rx.settimeout(wait_s) if wait_s > 0 else self.rx.setblocking(False)
        while True:
            try:
                data, _ = self.rx.recvfrom(65536)
            except (TimeoutError, BlockingIOError):
                return
            self.inbox.extend((m, data) for m in self.parser.parse_buffer(data) or [])

    def received(self, kind=None):
        self._drain(0.2)
        out, self.inbox = self.inbox, []
        return [m for m, _ in out if kind is None or m.get_type() == kind]

    def send(self, msg):
        self.rx.sendto(msg.pack(self.mav), self.gcs.address)
        for _ in range(100):
            if self.node.poll_gcs(8):
                return
            self._drain(0.01)
        raise AssertionError("the node did not read the message")

    def command(self, command, *params):
        p = list(params) + [NAN] * (7 - len(params))
        self.send(self.mav.command_long_encode(1, 1, command, 0, *p))
        msgs = self.received()
        acks = [m for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == command]
        assert len(acks) == 1, msgs
        return acks[0], msgs

    def sim_battery(self, battery):
        """The simulator's BATTERY_STATUS (its own encoding) from the pinned simulator address."""
        frame = self.sim_mav.battery_status_encode(*battery_status_values(battery.reading())).pack(self.sim_mav)
        self.sim_peer.sendto(frame, self.sim.address)
        for _ in range(100):
            self.node.read_sim()
            if self.ap.battery is not None:
                return
            self._drain(0.01)
        raise AssertionError("the node did not read the battery")

    def close(self):
        self.node.close()
        self.rx.close()
        self.sim_peer.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def _of(msgs, kind):
    return [m for m in msgs if m.get_type() == kind]


def test_protocol_version_both_ways_in_mavlink2(rig):
    for command, params in ((519, ()), (mavlink2.MAV_CMD_REQUEST_MESSAGE, (300,))):
        rig.send(rig.mav.command_long_encode(1, 1, command, 0, *params, *[NAN] * (7 - len(params))))
        rig._drain(0.2)
        got, rig.inbox = rig.inbox, []
        acks = [m for m, _ in got if m.get_type() == "COMMAND_ACK"]
        assert [a.result for a in acks] == [mavlink2.MAV_RESULT_ACCEPTED]
        pv = [m for m, _ in got if m.get_type() == "PROTOCOL_VERSION"]
        assert len(pv) == 1 and (pv[0].version, pv[0].min_version, pv[0].max_version) == (200, 100, 200)
        assert pv[0].get_msgbuf()[0] == 0xFD  # MAVLink 2 framing: what the client settles on


def test_available_modes_all_and_one_from_the_mode_table(rig):
    ack, msgs = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, 435, 0)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
    am = _of(msgs, "AVAILABLE_MODES")
    table = [px4.custom_mode(*m) for m in modes.available_modes()]
    n = len(table)
    assert n >= 4 and [m.mode_index for m in am] == list(range(1, n + 1)) and {m.number_modes for m in am} == {n}
    assert [m.custom_mode for m in am] == table  # the table the autopilot takes requests from
    by_custom = {m.custom_mode: m for m in am}
    assert by_custom[px4.TAKEOFF_MODE].standard_mode == mavlink2.MAV_STANDARD_MODE_TAKEOFF
    assert by_custom[px4.LAND_MODE].standard_mode == mavlink2.MAV_STANDARD_MODE_LAND
    assert by_custom[px4.TAKEOFF_MODE].mode_name == ""  # a standard mode: the ground station names it
    hold, offboard = by_custom[px4.HOLD_MODE], by_custom[px4.OFFBOARD_MODE]
    assert (hold.standard_mode, hold.mode_name) == (mavlink2.MAV_STANDARD_MODE_NON_STANDARD, "Hold")
    assert (offboard.standard_mode, offboard.mode_name) == (mavlink2.MAV_STANDARD_MODE_NON_STANDARD, "Offboard")
    assert all(m.properties & MAV_MODE_PROPERTY_NOT_USER_SELECTABLE == 0 for m in am)
    ack, msgs = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, 435, 2)
    one = _of(msgs, "AVAILABLE_MODES")
    assert ack.result == 0 and len(one) == 1 and (one[0].mode_index, one[0].custom_mode) == (2, table[1])
    ack, msgs = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, 435, n + 1)
    assert ack.result == mavlink2.MAV_RESULT_DENIED and not _of(msgs, "AVAILABLE_MODES")
    ack, msgs = rig.command(mavlink2.MAV_CMD_REQUEST_MESSAGE, 437)
    assert ack.result == 0 and len(_of(msgs, "AVAILABLE_MODES_MONITOR")) == 1


def test_current_mode_streams_and_follows_a_mode_change(rig):
    rig.run(1.0)
    cm = _of(rig.received(), "CURRENT_MODE")
    assert 1 <= len(cm) <= 3 and cm[-1].custom_mode == px4.HOLD_MODE and cm[-1].standard_mode == 0
    assert rig.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0].result == 0
    ack, msgs = rig.command(mavlink2.MAV_CMD_DO_SET_STANDARD_MODE, mavlink2.MAV_STANDARD_MODE_TAKEOFF)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED
    cm = _of(msgs, "CURRENT_MODE")  # at once, with the heartbeat of the new mode
    assert cm and cm[-1].custom_mode == px4.TAKEOFF_MODE == cm[-1].intended_custom_mode
    assert cm[-1].standard_mode == mavlink2.MAV_STANDARD_MODE_TAKEOFF
    assert _of(msgs, "HEARTBEAT")[-1].custom_mode == px4.TAKEOFF_MODE
    ack, msgs = rig.command(mavlink2.MAV_CMD_DO_SET_STANDARD_MODE, mavlink2.MAV_STANDARD_MODE_ORBIT)
    assert ack.result == mavlink2.MAV_RESULT_DENIED  # not a mode of this autopilot


def test_battery_status_and_sys_status_once_the_simulator_reports_a_battery(rig):
    rig.run(1.0)
    msgs = rig.received()
    assert not _of(msgs, "BATTERY_STATUS")
    ss = _of(msgs, "SYS_STATUS")[-1]
    assert (ss.voltage_battery, ss.current_battery, ss.battery_remaining) == (65535, -1, -1)  # no battery yet
    assert rig.command(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 147, 5e5)[0].result == 0  # 2 Hz, no longer DENIED
    # a BATTERY_STATUS from a ground station is not the vehicle's battery
    bad = Battery(5.0, 6, 0.01)
    rig.send(rig.mav.battery_status_encode(*battery_status_values(bad.reading())))
    assert rig.ap.battery is None
    bat = Battery(5.0, 6, 0.8)
    bat.drain(400.0, 60.0)
    r = bat.reading()
    rig.sim_battery(bat)
    rig.run(1.0)
    msgs = rig.received()
    bs = [m for m in _of(msgs, "BATTERY_STATUS") if m.get_srcComponent() == 1]
    assert 1 <= len(bs) <= 3 and bs[-1].id == 0
    b = bs[-1]
    assert sum(v for v in b.voltages if v != 65535) * 1e-3 == pytest.approx(r.voltage_v, abs=6e-3)
    assert b.battery_remaining == round(100 * r.remaining) and b.current_battery == round(100 * r.current_a)
    assert b.current_consumed == round(1000 * r.consumed_ah)
    assert b.charge_state == mavlink2.MAV_BATTERY_CHARGE_STATE_OK
    ss = _of(msgs, "SYS_STATUS")[-1]
    assert ss.voltage_battery == pytest.approx(1000 * r.voltage_v, abs=6)
    assert ss.battery_remaining == b.battery_remaining and ss.current_battery == b.current_battery
    assert ss.onboard_control_sensors_present & mavlink2.MAV_SYS_STATUS_SENSOR_BATTERY
    assert ss.onboard_control_sensors_health & mavlink2.MAV_SYS_STATUS_SENSOR_BATTERY
