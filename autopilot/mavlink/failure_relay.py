"""MAV_CMD_INJECT_FAILURE (420) from the ground links, relayed to the simulator.

The autopilot answers the requester; the simulator (component 25), where the parts are,
decides. Sequence: the request is checked here (parameters finite and integer, PX4's ranges,
``SYS_FAILURE_EN``; a refusal is DENIED with a STATUSTEXT and goes no further), then the
requester gets COMMAND_ACK IN_PROGRESS and the simulator a COMMAND_LONG 420 addressed to (S,
25) on the simulator link; the simulator's COMMAND_ACK (ACCEPTED, DENIED or UNSUPPORTED, with a
``sitl_common.failures.DETAIL_*`` code in result_param2) is relayed as the final ACK, result
and result_param2 unchanged. The simulator's STATUSTEXTs (the reason of a refusal, "failure
injected: motor 1 off") reach the ground links as all its texts do. No answer within
``RELAY_TIMEOUT_S`` of wall time: FAILED (DETAIL_TIMEOUT) with a STATUSTEXT; more than
``MAX_PENDING`` waiting: TEMPORARILY_REJECTED (DETAIL_BUSY). A sensor failure accepted while
``EST_TYPE`` is 0 gets a WARNING STATUSTEXT that it has no effect on the flight
(:func:`autopilot.vehicle.failure_injection.no_effect_reason`).
"""

from __future__ import annotations

from typing import Any, cast

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.service_port import HandlerLink, NodePort
from autopilot.ports import ParameterPort
from autopilot.vehicle.failure_injection import Pending, RelayBook, no_effect_reason
from sitl_common import failures as F
from sitl_common.command_params import command_params, param_problem
from sitl_common.hil import SIM_COMPONENT_ID


def _sender_and_link(pending: Pending) -> tuple[Any, Any]:
    """The (sender, link) this relay stored as the book's opaque ``requester``."""
    return cast(tuple[Any, Any], pending.requester)


class FailureRelay:
    """Args: ``host`` (``params``), ``node`` (``mav``, ``sim``, ``send_msg``, ``statustext``,
    ``wall_s``, ``system_id``)."""

    def __init__(self, host: ParameterPort, node: NodePort):
        self.host = host
        self.node = node
        self.book = RelayBook()
        self.relayed = 0

    def _ack(self, msg_or_src, result: int, detail: int, link) -> None:
        src_sys, src_comp = msg_or_src
        node = self.node
        node.send_msg(node.mav.command_ack_encode(F.MAV_CMD_INJECT_FAILURE, result, 0, detail, src_sys, src_comp), link)

    def on_command(self, msg, link: HandlerLink) -> None:
        """A COMMAND_LONG / COMMAND_INT 420 for us from a ground link."""
        node = self.node
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        params = command_params(msg, msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_COMMAND_INT)
        refusal = param_problem(params)
        if refusal is None:
            try:
                unit, ftype, instance = F.parse_request(params[0], params[1], params[2])
            except F.FailureRequestError as exc:
                refusal = str(exc)
        if refusal is not None:
            self._ack(src, F.RESULT_DENIED, F.DETAIL_BAD_PARAMS, link)
            node.statustext(f"inject failure denied: {refusal}", link=link)
            return
        what = F.describe(unit, ftype, instance)
        if int(self.host.params["SYS_FAILURE_EN"]) == 0:
            self._ack(src, F.RESULT_DENIED, F.DETAIL_DISABLED, link)
            node.statustext(f"inject failure denied: SYS_FAILURE_EN is 0 ({what})", link=link)
            return
        if self.book.full:
            self._ack(src, mavlink2.MAV_RESULT_TEMPORARILY_REJECTED, F.DETAIL_BUSY, link)
            node.statustext(f"inject failure {what}: others still waiting for the simulator", link=link)
            return
        self.book.add((src, link), what, node.wall_s(), unit if ftype != F.TYPE_OK else -1)  # -1: a clearing
        self._ack(src, F.RESULT_IN_PROGRESS, F.DETAIL_NONE, link)
        cmd = node.mav.command_long_encode(
            node.system_id, SIM_COMPONENT_ID, F.MAV_CMD_INJECT_FAILURE, 0, unit, ftype, instance, 0, 0, 0, 0
        )
        node.send_msg(cmd, node.sim)
        self.relayed += 1

    def on_ack(self, msg, link: HandlerLink) -> None:
        """A COMMAND_ACK: the simulator's answer to a relayed injection (others are not ours)."""
        if link is not self.node.sim or msg.command != F.MAV_CMD_INJECT_FAILURE:
            return
        pending = self.book.answered()
        if pending is None:
            return
        src, requester = _sender_and_link(pending)
        result = int(msg.result)
        if result not in (F.RESULT_ACCEPTED, F.RESULT_DENIED, F.RESULT_UNSUPPORTED, F.RESULT_FAILED):
            result = F.RESULT_FAILED  # the simulator answers final results only
        if result == F.RESULT_ACCEPTED:
            text = no_effect_reason(pending.unit, int(self.host.params.get("EST_TYPE", 0)), pending.what)
            if text:
                self.node.statustext(text, severity=mavlink2.MAV_SEVERITY_WARNING, link=requester)
        self._ack(src, result, int(msg.result_param2) & 0x7FFFFFFF, requester)

    def expire(self) -> None:
        """Wall-clock duty: FAILED for requests the simulator left unanswered."""
        for p in self.book.expired(self.node.wall_s()):
            src, requester = _sender_and_link(p)
            self._ack(src, F.RESULT_FAILED, F.DETAIL_TIMEOUT, requester)
            self.node.statustext(f"inject failure {p.what} failed: the simulator did not answer", link=requester)
