"""Commands to the autopilot's node and the simulator's link over loopback UDP: every command
addressed to them gets exactly one COMMAND_ACK, never an exception's text.

Criteria: for every command a handler exists for, a parameter of +-inf or 1e30 (int() of which
raises or overflows an int32) is DENIED with a reason naming the parameter, and the handler
never runs (the vehicle stays disarmed, the simulator unpaused, nothing scheduled); NaN stays
"unset". A handler that raises is answered FAILED, once, with a fixed text; its exception is
counted and printed to stderr, and no datagram sent carries its text.
"""

from __future__ import annotations

import math
import select
import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.core import Autopilot
from autopilot.mavlink.node import AutopilotNode
from autopilot.mavlink.transport import Link
from autopilot.param_table import make_param_store
from simulator.mavlink.link import SimLink
from simulator.session import create_session
from sitl_common.sim_commands import MAV_CMD_DO_PAUSE_CONTINUE, MAV_CMD_SCHEDULE_SIM_CHANGE
from sitl_common.vehicle_config import load_vehicle

VEHICLE = load_vehicle()
NAN = math.nan
BAD = [math.inf, -math.inf, 1e30, -3.0e38]
SECRET = "secret-exception-text-4711"


class Ground:
    """A ground station socket: sends frames, collects what comes back."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.01)  # the node answers before poll_gcs() returns: all is queued
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.raw: list[bytes] = []

    @property
    def address(self):
        return self.sock.getsockname()

    def frame(self, msg) -> bytes:
        return msg.pack(self.mav)

    def collect(self) -> list:
        out = []
        while True:
            try:
                data, _ = self.sock.recvfrom(65536)
            except TimeoutError:
                return out
            self.raw.append(data)
            out += self.parser.parse_buffer(data) or []

    def close(self):
        self.sock.close()


class ApRig:
    def __init__(self):
        self.ground = Ground()
        self.simsock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.simsock.bind(("127.0.0.1", 0))
        self.ap = Autopilot(VEHICLE, make_param_store(), rate_hz=250.0, warm_up=False)
        sim = Link("sim", ("127.0.0.1", 0), self.simsock.getsockname(), gcs_side=False)
        self.gcs = Link("gcs", ("127.0.0.1", 0), self.ground.address, gcs_side=True)
        self.node = AutopilotNode(self.ap, sim, [self.gcs], lambda: 0, lambda: 0.0)

    def exchange(self, msg) -> list:
        """Send ``msg`` to the GCS link, let the node handle it, return the answers."""
        self.ground.sock.sendto(self.ground.frame(msg), self.gcs.address)
        select.select([self.gcs.sock], [], [], 1.0)
        self.node.poll_gcs()
        return self.ground.collect()

    def close(self):
        self.node.close()
        self.simsock.close()
        self.ground.close()


@pytest.fixture
def aprig():
    r = ApRig()
    yield r
    r.close()


def acks(msgs, command):
    return [m for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == command]


def texts(msgs):
    return [m.text for m in msgs if m.get_type() == "STATUSTEXT"]


def command_long(g: Ground, command, params, target=(1, 1)):
    return g.mav.command_long_encode(*target, command, 0, *params)


@pytest.mark.parametrize("bad", BAD)
def test_every_autopilot_command_with_a_non_finite_or_huge_parameter_is_denied_once(aprig, bad):
    table = sorted(aprig.node.commands.table)
    assert len(table) >= 8
    for command in table:
        for i in range(7):
            params = [NAN] * 7
            params[0] = 1.0  # e.g. arm: would arm (were the simulator up) if the check let it through
            params[i] = bad
            msgs = aprig.exchange(command_long(aprig.ground, command, params))
            (ack,) = acks(msgs, command)
            assert ack.result == mavlink2.MAV_RESULT_DENIED, (command, i, ack)
            assert (ack.target_system, ack.target_component) == (255, 190)
            assert any(f"param{i + 1}=" in t and "out of range" in t for t in texts(msgs)), (command, i, texts(msgs))
    assert not aprig.ap.commander.armed and aprig.node.stats["handler_errors"] == 0
    # COMMAND_INT: z (param7) is a float too
    msg = aprig.ground.mav.command_int_encode(
        1, 1, 1, mavlink2.MAV_CMD_NAV_TAKEOFF, 0, 0, NAN, NAN, NAN, NAN, 0, 0, bad
    )
    (ack,) = acks(aprig.exchange(msg), mavlink2.MAV_CMD_NAV_TAKEOFF)
    assert ack.result == mavlink2.MAV_RESULT_DENIED


def test_nan_stays_unset_and_an_unknown_command_is_unsupported(aprig):
    g = aprig.ground
    (ack,) = acks(aprig.exchange(command_long(g, 400, [1.0] + [NAN] * 6)), 400)
    assert ack.result == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED  # arming: no simulator yet, not a bad param
    (ack,) = acks(aprig.exchange(command_long(g, 31000, [math.inf] * 7)), 31000)
    assert ack.result == mavlink2.MAV_RESULT_UNSUPPORTED  # no handler: nothing to protect


def test_a_raising_command_handler_is_answered_failed_once_with_a_fixed_text(aprig, capsys):
    def broken(_params):
        raise RuntimeError(SECRET)

    aprig.node.commands.table[mavlink2.MAV_CMD_NAV_LAND] = broken
    for k in range(3):
        msgs = aprig.exchange(command_long(aprig.ground, mavlink2.MAV_CMD_NAV_LAND, [NAN] * 7))
        (ack,) = acks(msgs, mavlink2.MAV_CMD_NAV_LAND)
        assert ack.result == mavlink2.MAV_RESULT_FAILED
        if k == 0:
            assert texts(msgs) == [f"command {mavlink2.MAV_CMD_NAV_LAND} failed: internal error"]
    assert aprig.node.stats["handler_errors"] == 3
    assert not any(SECRET.encode() in d for d in aprig.ground.raw)
    err = capsys.readouterr().err
    assert SECRET in err and "Traceback" in err and err.count(SECRET) == 1  # once per 10 s per kind


def test_a_raising_message_handler_says_a_fixed_text(aprig, capsys):
    def broken(msg, link):
        raise ValueError(SECRET)

    aprig.node._handlers[mavlink2.MAVLINK_MSG_ID_PARAM_SET] = broken
    msg = aprig.ground.mav.param_set_encode(1, 1, b"PAP_KV", 1.0, mavlink2.MAV_PARAM_TYPE_REAL32)
    assert texts(aprig.exchange(msg)) == ["internal error on PARAM_SET"]
    assert aprig.node.stats["handler_errors"] == 1
    assert not any(SECRET.encode() in d for d in aprig.ground.raw)
    assert SECRET in capsys.readouterr().err


# --------------------------------------------------------------------------- simulator
class SimRig:
    def __init__(self, session=None):
        self.ground = Ground()
        self.session = session or create_session(VEHICLE)
        self.link = SimLink.bind("127.0.0.1", 0, self.session)

    def exchange(self, msg) -> list:
        self.ground.sock.sendto(self.ground.frame(msg), self.link.address)
        self.link.receive(1.0, 0.0)
        return self.ground.collect()

    def close(self):
        self.link.close()
        self.ground.close()


@pytest.fixture
def simrig():
    r = SimRig()
    yield r
    r.close()


@pytest.mark.parametrize("bad", BAD)
def test_simulator_commands_with_a_non_finite_or_huge_parameter_are_denied_once(simrig, bad):
    g = simrig.ground
    for command, good in ((MAV_CMD_DO_PAUSE_CONTINUE, [0.0]), (MAV_CMD_SCHEDULE_SIM_CHANGE, [0.0, 5.0, 1.0])):
        for i in range(7):
            params = good + [NAN] * (7 - len(good))
            params[i] = bad
            msgs = simrig.exchange(command_long(g, command, params, target=(1, 25)))
            (ack,) = acks(msgs, command)
            assert ack.result == mavlink2.MAV_RESULT_DENIED, (command, i)
            assert any(f"param{i + 1}=" in t for t in texts(msgs)), texts(msgs)
    assert not simrig.session.paused and not simrig.session._schedule  # nothing happened
    assert simrig.link.stats["handler_errors"] == 0
    (ack,) = acks(simrig.exchange(command_long(g, MAV_CMD_DO_PAUSE_CONTINUE, [0.0] + [NAN] * 6, (1, 25))), 193)
    assert ack.result == mavlink2.MAV_RESULT_ACCEPTED and simrig.session.paused  # NaN = unset


class _BrokenSession:
    """A session whose every call raises (a handler bug stands for any)."""

    t_s = 0.0

    @property
    def params(self):
        raise RuntimeError(SECRET)

    def set_paused(self, paused):
        raise RuntimeError(SECRET)

    def schedule(self, *args):
        raise RuntimeError(SECRET)


def test_a_raising_simulator_handler_is_answered_failed_with_a_fixed_text(capsys):
    rig = SimRig(_BrokenSession())
    try:
        g = rig.ground
        for command, params in ((MAV_CMD_DO_PAUSE_CONTINUE, [1.0]), (MAV_CMD_SCHEDULE_SIM_CHANGE, [0.0, 5.0, 1.0])):
            msgs = rig.exchange(command_long(g, command, params + [NAN] * (7 - len(params)), (1, 25)))
            (ack,) = acks(msgs, command)
            assert ack.result == mavlink2.MAV_RESULT_FAILED
            assert texts(msgs) == [f"command {command} failed: internal error"]
        msgs = rig.exchange(g.mav.param_request_list_encode(1, 25))
        assert texts(msgs) == ["internal error on PARAM_REQUEST_LIST"]
        assert rig.link.stats["handler_errors"] == 3
        assert not any(SECRET.encode() in d for d in g.raw)
        assert SECRET in capsys.readouterr().err
    finally:
        rig.close()
