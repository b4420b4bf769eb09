"""The autopilot's relay of MAV_CMD_INJECT_FAILURE (autopilot/mavlink/failure_relay.py), with a
recording node: what the requester and the simulator get, in order. A valid request: IN_PROGRESS
to the requester, one COMMAND_LONG 420 to (1, 25) on the simulator link, then the simulator's
result and detail relayed; an ACK from anyone but the simulator link completes nothing; silence
is FAILED after the timeout; too many waiting is TEMPORARILY_REJECTED; SYS_FAILURE_EN = 0 and
garbage are DENIED without a word to the simulator."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.failure_relay import FailureRelay
from autopilot.vehicle.failure_injection import MAX_PENDING, RELAY_TIMEOUT_S
from sitl_common import failures as F

pytestmark = pytest.mark.unit


class Node:
    def __init__(self):
        self.mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.sim, self.gcs = object(), object()
        self.system_id = 1
        self.now = 0.0
        self.sent: list = []  # (link, msg)
        self.texts: list = []

    def wall_s(self):
        return self.now

    def send_msg(self, msg, link=None):
        self.sent.append((link, msg))

    def statustext(self, text, severity=4, link=None, throttle=True):
        self.texts.append(text)


class Host:
    """The relay's FailurePort: the parameters, and the announcements it was given."""

    def __init__(self, enabled=1):
        self.params = {"SYS_FAILURE_EN": enabled}
        self.announced: list[tuple[int, int, int]] = []

    def announce_failure(self, unit, ftype, instance):
        self.announced.append((unit, ftype, instance))


def _cmd(p1, p2, p3):
    msg = mavlink2.MAVLink_command_long_message(1, 1, F.MAV_CMD_INJECT_FAILURE, 0, p1, p2, p3, 0, 0, 0, 0)
    msg._header = mavlink2.MAVLink_header(msg.id, srcSystem=255, srcComponent=190)
    return msg


def _ack(result, detail=0):
    return mavlink2.MAVLink_command_ack_message(F.MAV_CMD_INJECT_FAILURE, result, 0, detail, 1, 1)


def acks(node, link):
    return [(m.result, m.result_param2) for lk, m in node.sent if lk is link and m.get_type() == "COMMAND_ACK"]


def test_relay_in_progress_then_the_simulators_answer():
    node = Node()
    relay = FailureRelay(Host(), node)
    relay.on_command(_cmd(101, 1, 1), node.gcs)
    assert acks(node, node.gcs) == [(F.RESULT_IN_PROGRESS, 0)]
    ((link, cmd),) = [(lk, m) for lk, m in node.sent if m.get_type() == "COMMAND_LONG"]
    assert link is node.sim and (cmd.target_system, cmd.target_component) == (1, 25)
    assert (cmd.command, cmd.param1, cmd.param2, cmd.param3) == (420, 101, 1, 1)
    relay.on_ack(_ack(F.RESULT_ACCEPTED), node.gcs)  # a ground station's ACK: not the simulator's
    assert len(acks(node, node.gcs)) == 1
    relay.on_ack(_ack(F.RESULT_UNSUPPORTED, F.DETAIL_TYPE_UNSUPPORTED), node.sim)
    assert acks(node, node.gcs)[-1] == (F.RESULT_UNSUPPORTED, F.DETAIL_TYPE_UNSUPPORTED)
    relay.on_ack(_ack(F.RESULT_ACCEPTED), node.sim)  # nobody waits: ignored
    assert len(acks(node, node.gcs)) == 2


def test_silence_is_failed_and_a_queue_has_a_bound():
    node = Node()
    relay = FailureRelay(Host(), node)
    for _ in range(MAX_PENDING + 1):
        relay.on_command(_cmd(101, 1, 0), node.gcs)
    got = acks(node, node.gcs)
    assert got[:MAX_PENDING] == [(F.RESULT_IN_PROGRESS, 0)] * MAX_PENDING
    assert got[-1] == (mavlink2.MAV_RESULT_TEMPORARILY_REJECTED, F.DETAIL_BUSY)
    node.now = RELAY_TIMEOUT_S - 0.01
    relay.expire()
    assert len(acks(node, node.gcs)) == MAX_PENDING + 1
    node.now = RELAY_TIMEOUT_S
    relay.expire()
    assert acks(node, node.gcs)[-MAX_PENDING:] == [(F.RESULT_FAILED, F.DETAIL_TIMEOUT)] * MAX_PENDING
    assert "did not answer" in node.texts[-1]


@pytest.mark.parametrize(
    "params, enabled, detail",
    [
        ((101, 1, 1), 0, F.DETAIL_DISABLED),
        ((math.nan, 1, 1), 1, F.DETAIL_BAD_PARAMS),
        ((101, math.inf, 1), 1, F.DETAIL_BAD_PARAMS),
        ((101, 1, -1), 1, F.DETAIL_BAD_PARAMS),
        ((101.5, 1, 1), 1, F.DETAIL_BAD_PARAMS),
        ((3e9, 1, 1), 1, F.DETAIL_BAD_PARAMS),
    ],
)
def test_refused_here_never_reaches_the_simulator(params, enabled, detail):
    node = Node()
    FailureRelay(Host(enabled), node).on_command(_cmd(*params), node.gcs)
    assert acks(node, node.gcs) == [(F.RESULT_DENIED, detail)]
    assert not [m for lk, m in node.sent if lk is node.sim] and node.texts


def test_sitl_gcs_failure_arguments(capsys):
    from gcs_tools.cli import build_parser
    from gcs_tools.commands._common import UsageError

    args = build_parser().parse_args(["failure", "motor", "wrong", "-n", "2"])
    assert (args.unit, args.type, args.part, args.sim) == ("motor", "wrong", 2, False)
    for bad in (["failure", "motor", "off", "-n", "256"], ["failure", "wing", "off"], ["failure", "gps", "broken"]):
        with pytest.raises((SystemExit, UsageError)):
            build_parser().parse_args(bad)
    capsys.readouterr()


def test_sitl_gcs_failure_goes_to_the_vehicle_found():
    from gcs_tools.cli import build_parser
    from gcs_tools.commands import failure

    class Link:  # a link that found system 3 by its heartbeat
        autopilot, simulator = (3, 1), (3, 25)

        def command_long(self, command, params, target, check):
            self.sent = (command, tuple(params), target)
            return 0

    for argv, target in (
        (["failure", "motor", "off", "-n", "1"], (3, 1)),
        (["failure", "gps", "off", "--sim"], (3, 25)),
    ):
        link = Link()
        label, _ = failure.send(link, build_parser().parse_args(argv), print)
        assert link.sent[0] == F.MAV_CMD_INJECT_FAILURE and link.sent[2] == target, link.sent
        assert label.startswith("failure ")


@pytest.mark.parametrize(("est_type", "unit", "ftype", "said"), [
    (0, 0, 3, True),  # gyro garbage on the truth: said to have no effect (issue 26 row 6)
    (0, 4, 1, True),  # gps off
    (1, 0, 3, False),  # on the EKF it acts
    (0, 101, 1, False),  # a motor acts on the physics whatever the estimator
    (0, 0, 0, False),  # clearing a sensor failure
])  # fmt: skip
def test_a_sensor_failure_on_the_truth_is_accepted_with_the_reason_it_cannot_act(est_type, unit, ftype, said):
    node, host = Node(), Host()
    host.params["EST_TYPE"] = est_type
    relay = FailureRelay(host, node)
    relay.on_command(_cmd(unit, ftype, 0), node.gcs)
    relay.on_ack(_ack(mavlink2.MAV_RESULT_ACCEPTED), node.sim)
    assert acks(node, node.gcs)[-1] == (mavlink2.MAV_RESULT_ACCEPTED, 0)
    no_effect = [t for t in node.texts if "no effect on the flight" in t]
    assert bool(no_effect) is said
    if said:
        assert "EST_TYPE 0 flies on the simulator's truth" in no_effect[0]


def test_an_accepted_motor_off_is_told_to_the_autopilot_a_refused_one_is_not():
    """Issue 20: the rotor-loss override switches on the announcement, only once the simulator
    accepted it (a refused or unanswered one says nothing about the rotors)."""
    node = Node()
    host = Host()
    told = []
    host.announce_failure = lambda unit, ftype, instance: told.append((unit, ftype, instance))
    relay = FailureRelay(host, node)
    relay.on_command(_cmd(101, 1, 3), node.gcs)
    relay.on_ack(_ack(F.RESULT_DENIED, F.DETAIL_BAD_PARAMS), node.sim)
    assert told == []
    relay.on_command(_cmd(101, 1, 3), node.gcs)
    relay.on_ack(_ack(F.RESULT_ACCEPTED), node.sim)
    assert told == [(101, 1, 3)]
