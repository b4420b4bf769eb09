"""MANUAL_CONTROL (a ground station's joystick: QGroundControl's virtual or USB joystick,
MAVSDK's manual_control plugin) to the commander's Position mode
(:mod:`autopilot.vehicle.manual`). Taken only from a ground link and only when addressed to
our system; an out-of-range axis is ignored with a STATUSTEXT (throttled: a joystick repeats at
its rate) and counted by reason (the commander's ``sticks.rejected``)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.service_port import HandlerLink, NodePort
from autopilot.ports import CommandPort


class ManualControl:
    """Args: ``host`` (:class:`~autopilot.ports.CommandPort`), ``node`` (:class:`NodePort`)."""

    def __init__(self, host: CommandPort, node: NodePort):
        self.host = host
        self.node = node

    def handlers(self) -> dict:
        return {mavlink2.MAVLINK_MSG_ID_MANUAL_CONTROL: self.on_manual_control}

    def on_manual_control(self, msg, link: HandlerLink) -> None:
        if msg.target != self.node.system_id or not link.gcs_side:
            return
        d = self.host.on_manual_control(int(msg.x), int(msg.y), int(msg.z), int(msg.r), self.node.wall_s())
        if d.reason:
            self.node.statustext(d.reason, link=link)
