"""GcsLink against a scripted fake autopilot on 127.0.0.1 (per-test ports): heartbeat wait,
COMMAND_LONG retries and ACK results, the parameter protocol (PX4 bytewise integers), setpoint
upload flow control, and bounded failure when nobody answers."""

import os
import socket
import struct
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from gcs_tools.link import CommandFailed, GcsLink, LinkError, decode_param, encode_int_param  # noqa: E402
from gcs_tools.processes import free_udp_ports  # noqa: E402


class FakeAutopilot(threading.Thread):
    """Sends HEARTBEAT to the GCS port; ignores the first try of every command; PARAM protocol
    over {'CTRL_TYPE': int, 'PAP_GAIN': float in [0, 10]}; answers PING; counts setpoints."""

    def __init__(self, gcs_port):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.gcs = ("127.0.0.1", gcs_port)
        self.mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.params = {"CTRL_TYPE": 0, "PAP_GAIN": 2.0}
        self.tries = {}
        self.setpoints = 0
        self.stop = False

    def send(self, msg):
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        self.sock.sendto(buf, self.gcs)

    def pv(self, name):
        is_int = name == "CTRL_TYPE"
        v = struct.unpack("<f", struct.pack("<i", self.params[name]))[0] if is_int else self.params[name]
        return self.mav.param_value_encode(
            name.encode(),
            v,
            mavlink2.MAV_PARAM_TYPE_INT32 if is_int else mavlink2.MAV_PARAM_TYPE_REAL32,
            2,
            list(self.params).index(name),
        )

    def run(self):
        next_hb = 0.0
        while not self.stop:
            if time.monotonic() > next_hb:
                next_hb = time.monotonic() + 0.2
                self.send(self.mav.heartbeat_encode(2, 12, 29, 50593792, 3))
            try:
                data, addr = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            self.gcs = addr
            for m in self.mav.parse_buffer(data) or []:
                t = m.get_type()
                if t == "COMMAND_LONG":
                    n = self.tries[m.command] = self.tries.get(m.command, 0) + 1
                    if n == 1:
                        continue  # lost: the client must retry
                    result = 0 if m.command != mavlink2.MAV_CMD_NAV_LAND else 2
                    self.send(self.mav.command_ack_encode(m.command, result, 0, 0, 255, 190))
                    if result:
                        self.send(self.mav.statustext_encode(4, b"land denied: disarmed", 0, 0))
                elif t == "PARAM_REQUEST_READ" and m.param_id in self.params:
                    self.send(self.pv(m.param_id))
                elif t == "PARAM_SET" and m.param_id in self.params:
                    name = m.param_id
                    if name == "CTRL_TYPE":
                        v = decode_param(m.param_value, m.param_type)
                        if m.param_type == mavlink2.MAV_PARAM_TYPE_INT32 and 0 <= v <= 3:
                            self.params[name] = int(v)
                    elif 0 <= m.param_value <= 10:
                        self.params[name] = m.param_value
                    else:
                        self.send(self.mav.statustext_encode(4, b"param PAP_GAIN rejected: above 10", 0, 0))
                    self.send(self.pv(name))
                elif t == "SET_POSITION_TARGET_LOCAL_NED":
                    self.setpoints += 1
                elif t == "PING" and m.target_system == 0:
                    self.send(self.mav.ping_encode(m.time_usec, m.seq, m.get_srcSystem(), m.get_srcComponent()))


@pytest.fixture
def fake():
    port = free_udp_ports(1)[0]
    ap = FakeAutopilot(port)
    link = GcsLink.open(f"udpin:127.0.0.1:{port}")
    ap.start()
    yield ap, link
    ap.stop = True
    ap.join(2)
    link.close()
    ap.sock.close()


def test_heartbeat_command_retry_and_denied_reason(fake):
    ap, link = fake
    hb = link.wait_heartbeat(5.0)
    assert hb.type == mavlink2.MAV_TYPE_QUADROTOR
    assert link.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1,)) == 0
    assert ap.tries[mavlink2.MAV_CMD_COMPONENT_ARM_DISARM] == 2  # first try dropped, retried
    with pytest.raises(CommandFailed, match="DENIED: land denied: disarmed"):
        link.command_long(mavlink2.MAV_CMD_NAV_LAND)


def test_params_int_bytewise_and_rejection(fake):
    ap, link = fake
    link.wait_heartbeat(5.0)
    assert link.param_set("CTRL_TYPE", 2) == 2 and ap.params["CTRL_TYPE"] == 2
    assert link.param_get("CTRL_TYPE") == 2
    assert link.param_set("PAP_GAIN", 3.5) == pytest.approx(3.5)
    with pytest.raises(LinkError, match="rejected.*above 10"):
        link.param_set("PAP_GAIN", 50.0)
    assert ap.params["PAP_GAIN"] == pytest.approx(3.5)
    assert decode_param(encode_int_param(3), mavlink2.MAV_PARAM_TYPE_INT32) == 3


def test_upload_arrives_completely(fake):
    ap, link = fake
    link.wait_heartbeat(5.0)
    n = link.send_setpoints(link.setpoint_msg(1000 + i, (0, 0, -1)) for i in range(3000))
    assert n == 3000 and ap.setpoints == 3000  # flow control: nothing lost


def test_no_autopilot_fails_within_the_timeout():
    port = free_udp_ports(1)[0]
    with GcsLink.open(f"udpin:127.0.0.1:{port}") as link:
        t0 = time.monotonic()
        with pytest.raises(LinkError, match="no HEARTBEAT"):
            link.wait_heartbeat(0.5)
        assert time.monotonic() - t0 < 5.0
    with GcsLink.open(f"udpout:127.0.0.1:{port}") as link:
        with pytest.raises(LinkError, match="no COMMAND_ACK"):
            link.command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1,), timeout_s=0.1, retries=1)


def test_bad_url():
    with pytest.raises(LinkError, match="unknown link type"):
        GcsLink.open("carrier-pigeon:1")
    with pytest.raises(LinkError, match="expected a pymavlink URL"):
        GcsLink.open("nonsense")
